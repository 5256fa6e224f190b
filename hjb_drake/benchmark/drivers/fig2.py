"""The paper's Fig. 2: its three experiments (pose regulation without and
with the obstacle, tracking of an ellipse) for the paper's law, hjb_reach
and ADP, each in the paper's five panels, as one figure and a page.

    hjb-drake benchmark fig2 --output-dir docs/results

(``python benchmarks/fig2.py`` runs the same.) Writes ``fig2.png`` and
``fig2.md`` under ``outputs/`` unless told where; the committed page is
``docs/results``. Each experiment has the paper's start and target poses,
obstacle and diag(Q), diag(R); the paper tuned ADP "to obtain similar time
domain performance", and so does this: hjb_reach's and ADP's speed scale
(``gain``) is picked from a grid as the one whose convergence time is
closest to the paper law's in the same experiment. Every run is measured
here; nothing on the page is typed in.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hjb_drake.apps.episode.metrics import command_rate
from hjb_drake.apps.episode.plots import end_effector_positions, obstacle_surfaces
from hjb_drake.apps.episode.run import EpisodeResult, run_scenario
from hjb_drake.apps.episode.scenario import Scenario, load_scenario
from hjb_drake.benchmark.options import invocation
from hjb_drake.control.baselines.configs import AdpConfig
from hjb_drake.control.configs import HjbConfig, HjbReachConfig
from hjb_drake.output_files import OUTPUTS, write_atomically, write_text_atomically
from hjb_drake.sim.configs import PLANT_MODES
from hjb_drake.versions import provenance_line

# The paper's diag(Q), every experiment (V-B1, V-B2, V-C).
PAPER_Q = [1e6] * 3 + [1e5] * 3
# ADP's cost weights at gain 1 are the paper's Q scaled by 1e-4 (the same
# position/orientation ratio): its critic runs gain times faster, and is
# clean at 125 Hz only up to about gain 3 (see AdpConfig), far below the
# paper's own Q (gain 100).
ADP_Q_SCALE = 1e-4

# Tracking error is measured after this time, s (the transient is over).
STEADY_AFTER = 3.0


@dataclass(frozen=True)
class Experiment:
    key: str
    # The paper's panels for it.
    panels: str
    title: str
    # The packaged scenario it starts from ("FILE:NAME").
    scenario: str
    # The paper's diag(R) for it.
    r_diag: tuple[float, ...]
    # What the paper says of it, and where this run departs from it.
    paper: str
    here: str


EXPERIMENTS = (
    Experiment(
        key="regulation",
        panels="a-e",
        title="Case I, no obstacle",
        scenario="scenarios.yaml:regulation",
        r_diag=(0.5,) * 3 + (1.0,) * 3,
        paper=(
            "Start [-0.7, 0.3, 0.65] m, target [-0.5, 0.5, 0.2] m, both with "
            "the quaternion (x, y, z, w) [-0.500, 0.512, 0.500, 0.487]; "
            "diag(Q) = [1e6 ×3, 1e5 ×3], diag(R) = [0.5 ×3, 1 ×3]."
        ),
        here="The paper's poses and gains exactly.",
    ),
    Experiment(
        key="obstacle",
        panels="f-j",
        title="Case I, with the obstacle",
        scenario="scenarios.yaml:regulation_obstacle_clear_goal",
        r_diag=(0.25,) * 3 + (0.5,) * 3,
        paper=(
            "Start [-0.25, -0.25, 0.1] m, target [0, 0.1, 0.4] m, both with "
            "the quaternion [-0.053, 0.034, 0.704, 0.707]; a spherical "
            "obstacle at [-0.125, -0.175, 0.25] m, w = 5, k = 50; diag(Q) as "
            "before, diag(R) = [0.25 ×3, 0.5 ×3]."
        ),
        here=(
            "The paper's target is out of the UR10's reach (best IK residual "
            "0.075: it lies in the unreachable cylinder around the base "
            "axis). The packaged substitute closest to putting the obstacle "
            "midway, [-0.05, -0.2, 0.4] m (scenarios.yaml, "
            "regulation_obstacle), leaves the wrist inside or within 3.5 mm "
            "of the sphere on every IK branch of the goal, so a law that "
            "keeps the arm clear cannot converge there. The paper requires "
            'the obstacle to be "farther than a minimum of 10 cm from the '
            'goal point"; this run takes the packaged goal clear of it, '
            "[0, -0.3, 0.45] m with the same orientation "
            "(regulation_obstacle_clear_goal, 12 cm from the other). The "
            "paper gives no radius; the sphere is 5 cm. The paper's start "
            "already has the upper arm 0.5 mm inside it, so a clearance of "
            "-0.1 cm at the start is the geometry's, not a controller's."
        ),
    ),
    Experiment(
        key="ellipse",
        panels="k-o",
        title="Case II, the ellipse",
        scenario="targets.yaml:tracking_ellipse",
        r_diag=(0.25,) * 3 + (0.5,) * 3,
        paper=(
            '"A time varying elliptical trajectory" (the caption) whose '
            "parameters are not given; the text's example is a circle of "
            "radius 0.2 m centred at [-0.8, 0, 0.5] m at 1.5 rad/s, from a "
            "sampled start; diag(Q) as before, diag(R) = [0.25 ×3, 0.5 ×3]."
        ),
        here=(
            "An ellipse with the circle's centre and speed (1.5 rad/s, the "
            "paper's ω > 1 rad/s range, where it reports ADP oscillating), "
            "semi-axes 0.2 m and 0.12 m, horizontal, the tool pointing "
            "straight down (with the Case I orientation the path passes "
            "near a singularity, see scenarios.yaml); the arm starts at the "
            "centre, 0.2 m from the target."
        ),
    ),
)

# (key, label, scenario tag): the methods, in the figure's order.
METHODS = (
    ("paper", "paper's law", "!HjbConfig"),
    ("hjb_reach", "hjb_reach", "!HjbReachConfig"),
    ("adp", "ADP", "!AdpConfig"),
)
COLORS = {"paper": "tab:blue", "hjb_reach": "tab:green", "adp": "tab:red"}

# The speed scales tried for the methods whose gain is calibrated.
GAIN_GRID = {
    # (Its Q is the paper's: gain 0.01 is the "default" preset's Q.)
    "hjb_reach": (0.005, 0.007, 0.01, 0.014, 0.02, 0.03, 0.05, 0.1),
    "adp": (0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0),
}
# With --no-calibration: the middle of each grid.
FIXED_GAINS = {"hjb_reach": 0.014, "adp": 1.5}


def controller(method: str, experiment: Experiment, gain: float):
    """The controller config of a method in an experiment (the paper's Q
    and the experiment's R; `gain` scales the speed of the calibrated
    methods)."""
    r_diag = list(experiment.r_diag)
    if method == "paper":
        return HjbConfig(q_diag=list(PAPER_Q), r_diag=r_diag)
    if method == "hjb_reach":
        return HjbReachConfig(q_diag=list(PAPER_Q), r_diag=r_diag, gain=gain)
    return AdpConfig(
        q_diag=[ADP_Q_SCALE * q for q in PAPER_Q], r_diag=r_diag, gain=gain
    )


def experiment_scenario(
    experiment: Experiment, mode: str, duration: float | None
) -> Scenario:
    scenario = load_scenario(experiment.scenario)
    scenario.name = f"fig2_{experiment.key}"
    scenario.plant.mode = mode
    if duration is not None:
        scenario.duration = duration
    return scenario


def _run(scenario: Scenario, config) -> EpisodeResult:
    scenario.controller = config
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return run_scenario(scenario)


@dataclass
class MethodRun:
    """One method in one experiment: the run shown, its gain, and every
    calibration candidate as (gain, convergence time or nan, ANTC)."""

    result: EpisodeResult
    gain: float | None
    candidates: list[tuple[float, float, float]] = field(default_factory=list)


def _closest(candidates, reference: float) -> int:
    """The candidate converging closest (in ratio) to `reference`; when
    none converges, the one with the smallest final RMS error."""
    converged = [i for i, (_, t, _, _) in enumerate(candidates) if np.isfinite(t)]
    if converged and np.isfinite(reference):
        return min(converged, key=lambda i: abs(np.log(candidates[i][1] / reference)))
    return min(range(len(candidates)), key=lambda i: candidates[i][3].final_rms_error)


def run_experiment(
    experiment: Experiment, mode: str, duration: float | None, calibrate: bool
) -> dict[str, MethodRun]:
    """The three methods in one experiment (see the module docstring)."""
    runs = {}
    paper = _run(
        experiment_scenario(experiment, mode, duration),
        controller("paper", experiment, 1.0),
    )
    runs["paper"] = MethodRun(paper, None)
    for method in ("hjb_reach", "adp"):
        grid = GAIN_GRID[method] if calibrate else (FIXED_GAINS[method],)
        candidates = []
        for gain in grid:
            result = _run(
                experiment_scenario(experiment, mode, duration),
                controller(method, experiment, gain),
            )
            candidates.append((gain, result.convergence_time, result.antc, result))
        best = _closest(candidates, paper.convergence_time)
        runs[method] = MethodRun(
            candidates[best][3],
            candidates[best][0],
            [(g, t, a) for g, t, a, _ in candidates],
        )
    return runs


# ---------------------------------------------------------------------------
# Measures.


def steady_tracking_error(result: EpisodeResult) -> float:
    """Max position error after STEADY_AFTER, m (nan for a shorter run)."""
    after = result.times >= STEADY_AFTER
    if not np.any(after):
        return float("nan")
    return float(np.max(np.linalg.norm(result.e[after, :3], axis=1)))


def running_cost(result: EpisodeResult) -> np.ndarray:
    """The ANTC's per-step cost eᵀe + uᵀu + u̇ᵀu̇ (its mean over the counted
    steps is the episode's ANTC)."""
    period = result.scenario.control_period
    udot = command_rate(result.u, period)
    return (
        np.sum(result.e**2, axis=1)
        + np.sum(result.u**2, axis=1)
        + np.sum(udot**2, axis=1)
    )


# ---------------------------------------------------------------------------
# The figure.

PANEL_TITLES = (
    "end-effector path",
    "RMS pose error",
    "ADP joint velocities",
    "paper's law joint velocities",
    "hjb_reach joint velocities",
    "running cost eᵀe + uᵀu + u̇ᵀu̇",
)


def _panel_letters(experiment: Experiment) -> list[str]:
    first = experiment.panels[0]
    letters = [chr(ord(first) + i) for i in range(5)]
    # hjb_reach's velocities are an extra panel beside the paper's HJB one.
    return letters[:4] + [letters[3] + "′"] + letters[4:]


def _plot_path(ax, runs: dict[str, MethodRun]) -> None:
    first = runs["paper"].result
    for obstacle in first.scenario.obstacles:
        for x, y, z in obstacle_surfaces(obstacle):
            ax.plot_surface(x, y, z, color="0.6", alpha=0.35, linewidth=0)
    target = first.desired_pose[:, :3]
    if np.ptp(target, axis=0).max() < 1e-9:
        ax.scatter(*target[0], marker="*", s=140, color="k", label="target")
    else:
        ax.plot(*target.T, color="k", linestyle="--", linewidth=1.0, label="target")
    for key, label, _ in METHODS:
        positions = end_effector_positions(runs[key].result)
        ax.plot(*positions.T, color=COLORS[key], linewidth=1.4, label=label)
    ax.scatter(*end_effector_positions(first)[0], color="k", s=20, label="start")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(fontsize=7, loc="upper left")


def _plot_velocities(ax, result: EpisodeResult) -> None:
    for joint in range(result.u.shape[1]):
        ax.plot(result.times, result.u[:, joint], linewidth=1.0, label=f"u{joint + 1}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("rad/s")
    ax.legend(fontsize=6, ncol=3)


def make_figure(all_runs: dict[str, dict[str, MethodRun]], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = len(all_runs)
    fig = plt.figure(figsize=(26, 4.3 * rows))
    for row, experiment in enumerate(e for e in EXPERIMENTS if e.key in all_runs):
        runs = all_runs[experiment.key]
        letters = _panel_letters(experiment)
        axes = []
        for column in range(6):
            projection = "3d" if column == 0 else None
            axes.append(
                fig.add_subplot(rows, 6, 6 * row + column + 1, projection=projection)
            )
            axes[-1].set_title(
                f"({letters[column]}) {experiment.title}: {PANEL_TITLES[column]}",
                fontsize=9,
            )
        _plot_path(axes[0], runs)
        threshold = runs["paper"].result.scenario.convergence_threshold
        for key, label, _ in METHODS:
            result = runs[key].result
            axes[1].semilogy(
                result.times,
                np.maximum(result.rms_error, 1e-9),
                color=COLORS[key],
                label=label,
            )
            axes[5].semilogy(
                result.times,
                np.maximum(running_cost(result), 1e-9),
                color=COLORS[key],
                label=f"{label}: ANTC {result.antc:.3g}",
            )
        axes[1].axhline(
            threshold, color="k", linestyle=":", linewidth=0.8, label="threshold"
        )
        axes[1].set_xlabel("t (s)")
        axes[1].legend(fontsize=7)
        axes[5].set_xlabel("t (s)")
        axes[5].legend(fontsize=7)
        _plot_velocities(axes[2], runs["adp"].result)
        _plot_velocities(axes[3], runs["paper"].result)
        _plot_velocities(axes[4], runs["hjb_reach"].result)
        # One velocity scale for the three, so they compare at a glance.
        top = max(np.max(np.abs(runs[k].result.u)) for k in runs) * 1.05 or 1.0
        for ax in axes[2:5]:
            ax.set_ylim(-top, top)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomically(
        path, lambda temporary: fig.savefig(temporary, dpi=70, format="png")
    )
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------
# The page.


def _seconds(value: float) -> str:
    return f"{value:.2f}" if np.isfinite(value) else "no"


def _mm(value: float) -> str:
    return f"{1000 * value:.3g}" if np.isfinite(value) else "–"


def _clearance(result: EpisodeResult) -> str:
    return (
        f"{100 * result.min_clearance:.1f}"
        if np.isfinite(result.min_clearance)
        else "–"
    )


def results_table(all_runs) -> list[str]:
    lines = [
        (
            "| experiment | method | gain | converged (s) | final RMS | ANTC | "
            "max error after 3 s (mm) | arm clearance (cm) | saturated | flips (last s) |"
        ),
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for experiment in EXPERIMENTS:
        if experiment.key not in all_runs:
            continue
        for key, label, tag in METHODS:
            run = all_runs[experiment.key][key]
            r = run.result
            gain = "1" if run.gain is None else f"{run.gain:g}"
            error = (
                _mm(steady_tracking_error(r)) if experiment.key == "ellipse" else "–"
            )
            lines.append(
                f"| {experiment.title} | {label} (`{tag}`) | {gain} | "
                f"{_seconds(r.convergence_time)} | {r.final_rms_error:.2e} | "
                f"{r.antc:.4g} | {error} | {_clearance(r)} | "
                f"{np.mean(r.saturated):.2f} | {r.final_sign_flips} |"
            )
    return lines


def calibration_lines(all_runs) -> list[str]:
    lines = [
        "| experiment | method | gain: convergence time (s), ANTC |",
        "|---|---|---|",
    ]
    for experiment in EXPERIMENTS:
        if experiment.key not in all_runs:
            continue
        reference = all_runs[experiment.key]["paper"].result.convergence_time
        for key in ("hjb_reach", "adp"):
            run = all_runs[experiment.key][key]
            cells = ", ".join(
                f"{'**' if g == run.gain else ''}{g:g}: {_seconds(t)}, {a:.3g}"
                f"{'**' if g == run.gain else ''}"
                for g, t, a in run.candidates
            )
            lines.append(
                f"| {experiment.title} (paper's law: {_seconds(reference)} s) | "
                f"{key} | {cells} |"
            )
    return lines


PANELS_TEXT = """\
The paper's caption names five panels per experiment and the text says
which show which method: "(a,b,d,e)" for the HJB law, "(a,b,c,e)" for ADP
(and (f,g,i,j) / (f,g,h,j), (k)/(k,l,m,o) likewise). So (a), (b) and (e)
are shared and (c) is ADP's own, (d) the HJB law's own; what each panel
plots is not said. This page reads them as: (a) the end-effector path in
3-D with the target (and obstacle), (b) the RMS pose error, (c) ADP's joint
velocities, (d) the HJB law's joint velocities, (e) the cost the ANTC
averages. With a third method, hjb_reach's joint velocities are one more
panel, (d′), beside the paper law's. All three velocity panels of a row
share one scale."""


def run_dynamic_check(all_runs, duration: float | None) -> dict:
    """Each method of each experiment again on the dynamic plant (the
    servo-driven arm with the command stage), with the gain picked on the
    kinematic one."""
    checks = {}
    for experiment in EXPERIMENTS:
        if experiment.key not in all_runs:
            continue
        checks[experiment.key] = {}
        for key, label, _ in METHODS:
            gain = all_runs[experiment.key][key].gain
            result = _run(
                experiment_scenario(experiment, "dynamic", duration),
                controller(key, experiment, 1.0 if gain is None else gain),
            )
            checks[experiment.key][key] = MethodRun(result, gain)
            print(
                f"{experiment.key} {label}, dynamic: {_line(experiment, result)}",
                flush=True,
            )
    return checks


def _line(experiment: Experiment, r: EpisodeResult) -> str:
    text = f"converged {_seconds(r.convergence_time)} s, ANTC {r.antc:.4g}"
    if experiment.key == "ellipse":
        text += (
            f", max error after {STEADY_AFTER:g} s {_mm(steady_tracking_error(r))} mm"
        )
    return text


DYNAMIC_TEXT = """\
The same runs on the dynamic plant: the MultibodyPlant with gravity and
effort limits, each joint's PD servo tracking the integral of the command
(as the UR10's speedj), and the command stage's acceleration and velocity
limits between controller and arm (on by default with this plant). The
gains are the ones picked on the kinematic plant. The figure is the
kinematic plant's: the paper's ANTC is a cost of the commanded velocities
as if the arm followed them, and the benchmark (table1) runs kinematic too.
A law that converges on the kinematic plant and not here meets the
servo's lag and the stage's acceleration limit with a loop gain set for
ideal velocity tracking (the paper's Q: about 1e3 1/s); that is the likely
cause, not one this page isolates. ANTC is lower here because the stage
bounds u̇ (the logged u is the staged command), the largest term otherwise."""


# What the paper's text says of each of the five panels (by position), and
# what this figure shows there (the sixth entry: the extra panel d′).
PANEL_PAPER = (
    "named for both methods",
    "named for both methods",
    "named for ADP only",
    "named for the HJB law only",
    "(not in the paper)",
    "named for both methods",
)
PANEL_HERE = (
    "end-effector path in 3-D, the target (its path when it moves) and the obstacle",
    "RMS of the 6-vector pose error e (m, rad), log scale, the 1e-3 threshold",
    "ADP's joint-velocity commands u",
    "the paper's law's joint-velocity commands u",
    "hjb_reach's joint-velocity commands u",
    "the per-step cost eᵀe + uᵀu + u̇ᵀu̇ whose mean is the ANTC (in the legend)",
)


def panel_table(all_runs) -> list[str]:
    experiments = [e for e in EXPERIMENTS if e.key in all_runs]
    lines = [
        "| panels | the paper's text | this figure |",
        "|---|---|---|",
    ]
    for column in range(6):
        letters = ", ".join(f"({_panel_letters(e)[column]})" for e in experiments)
        lines.append(f"| {letters} | {PANEL_PAPER[column]} | {PANEL_HERE[column]} |")
    return lines


def write_page(
    all_runs,
    path: Path,
    figure: Path,
    *,
    mode: str,
    calibrate: bool,
    command: str,
    wall: float,
    dynamic=None,
) -> Path:
    ellipse = all_runs.get("ellipse")
    lines = [
        "# The paper's Fig. 2, reproduced",
        "",
        provenance_line(),
        "",
        (
            f"Generated by `{command}` in {wall:.0f} s ({mode} plant, 125 Hz "
            "control). ANTC as in the README: e in m and rad, u in rad/s, u̇ in "
            "rad/s²; over the steps until the RMS error first falls below 1e-3 "
            "for regulation (all steps when it never does), over every step for "
            "tracking."
        ),
        "",
        f"![Fig. 2]({figure.name})",
        "",
        "## Results",
        "",
        *results_table(all_runs),
        "",
    ]
    if ellipse is not None:
        summary = ", ".join(
            f"{label} {_mm(steady_tracking_error(ellipse[key].result))} mm"
            for key, label, _ in METHODS
        )
        lines += [
            f"Ellipse, maximum position error after {STEADY_AFTER:g} s: {summary}.",
            "",
        ]
    lines += [
        "Gain: the speed scale of hjb_reach and ADP (Q = gain² × their Q), "
        + (
            "picked from a grid as the one converging closest to the paper "
            "law's time in the same experiment (the paper tuned ADP \"to obtain "
            'similar time domain performance"); in bold below.'
            if calibrate
            else "fixed (run with --no-calibration: the grid's middle)."
        ),
        "",
        *calibration_lines(all_runs),
        "",
    ]
    if dynamic:
        lines += [
            "## On the dynamic plant",
            "",
            DYNAMIC_TEXT,
            "",
            *results_table(dynamic),
            "",
        ]
    lines += [
        "## The panels",
        "",
        PANELS_TEXT,
        "",
        *panel_table(all_runs),
        "",
        "## The experiments beside the paper",
        "",
    ]
    for experiment in EXPERIMENTS:
        lines += [
            f"### ({experiment.panels}) {experiment.title}",
            "",
            f"- Paper: {experiment.paper}",
            f"- Here: {experiment.here}",
            "",
        ]
    lines += [
        "## The methods and what departs from the paper",
        "",
        (
            "- **The paper's law** (`!HjbConfig`, eq. 16/17) with the paper's Q "
            "and R as printed, and the project's sampled-data guard (the feedback "
            "scaled so one 8 ms period removes at most 90 % of an error mode): the "
            "paper's gains are continuous-time figures, and as written they "
            "chatter between the velocity limits at 125 Hz (docs/results/"
            'scenarios.md, "paper, as written"). Its collision cost changes only '
            "its speed, never its direction, so in (f-j) it passes through the "
            "obstacle wherever the straight line does."
        ),
        (
            "- **hjb_reach** (`!HjbReachConfig`, the project's default law) with "
            "the paper's Q and R, its speed calibrated as above; it steers around "
            "the obstacle's whole-arm cost."
        ),
        (
            f"- **ADP** (`!AdpConfig`, single-network adaptive critic; "
            f"hjb_drake/control/baselines/adp.py) with the paper's Q × {ADP_Q_SCALE:g} (the same "
            "position/orientation ratio) and the experiment's R, its speed "
            "calibrated as above. The paper reports ADP oscillating above 1 rad/s "
            "because its weights adapt too slowly; nothing here is tuned to hide "
            "or provoke that: the table's saturation and sign flips say what it "
            "does."
        ),
        (
            "- One run per method and experiment, in simulation (the paper's are "
            "one typical run each on the real UR10): the figure's ANTC are those "
            "runs', not Table I's averages over 25 tasks (hjb-drake benchmark "
            "table1)."
        ),
        "",
    ]
    return write_text_atomically(path, "\n".join(lines))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--output-dir",
        type=Path,
        default=OUTPUTS / "fig2",
        help="where fig2.md and fig2.png go; default: outputs/fig2 under the "
        "working directory (the committed page: docs/results)",
    )
    parser.add_argument(
        "--plant",
        choices=PLANT_MODES,
        default="kinematic",
        help="plant mode of every run (default: kinematic, ideal velocity "
        "tracking: the commands the paper plots, as the benchmark runs them)",
    )
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        help="override every experiment's simulated time, s (a quick check)",
    )
    parser.add_argument(
        "--no-calibration",
        action="store_true",
        help="one gain per method instead of the calibration grid",
    )
    parser.add_argument(
        "--no-dynamic-check",
        action="store_true",
        help="skip the kinematic runs' repeat on the dynamic plant",
    )
    parser.add_argument(
        "--experiments",
        nargs="+",
        choices=[e.key for e in EXPERIMENTS],
        default=[e.key for e in EXPERIMENTS],
        help="a subset (default: all three)",
    )
    args = parser.parse_args(argv)
    if args.duration is not None and not (args.duration > 0.0):
        parser.error(f"--duration: must be > 0, got {args.duration}")
    start = time.perf_counter()
    all_runs = {}
    for experiment in EXPERIMENTS:
        if experiment.key not in args.experiments:
            continue
        runs = run_experiment(
            experiment, args.plant, args.duration, not args.no_calibration
        )
        all_runs[experiment.key] = runs
        for key, label, _ in METHODS:
            print(
                f"{experiment.key} {label}: {_line(experiment, runs[key].result)}",
                flush=True,
            )
    dynamic = (
        run_dynamic_check(all_runs, args.duration)
        if args.plant == "kinematic" and not args.no_dynamic_check
        else None
    )
    figure = make_figure(all_runs, args.output_dir / "fig2.png")
    wall = time.perf_counter() - start
    command = invocation(list(sys.argv[1:] if argv is None else argv))
    page = write_page(
        all_runs,
        args.output_dir / "fig2.md",
        figure,
        mode=args.plant,
        calibrate=not args.no_calibration,
        command=command,
        wall=wall,
        dynamic=dynamic,
    )
    print(f"wrote {page} and {figure} ({wall:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
