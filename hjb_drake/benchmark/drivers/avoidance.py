"""The obstacle problem, measured: the paper's law, hjb_avoid, hjb_reach,
Drake's DiffIK and Drake's DiffIK with its collision constraint on the
benchmark's midway-obstacle regulation tasks (Table I's set),
beside the same tasks without the obstacle, with the sphere replaced by the
cube or the cylinder inscribed in it, and with the sphere moving across the
start-goal line.

    python benchmarks/avoidance.py [--trials 1] [--max-tasks N] [--cases ...]
        [--methods ...] [--seed S --output-dir DIR] [--cluster ADDRESS|local]

Run by hand; writes docs/results/avoidance.md, avoidance.png and
avoidance_episodes.csv (another task set: --seed, with its own
--output-dir). hjb_reach's failures are run again and explained, one line
each. The sampled starts and goals keep at least 2 cm
from the sphere (and so from the shapes inscribed in it), so every
collision counted in the static cases happens on the way.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from hjb_drake.benchmark.cluster import Cluster, add_cluster_argument, run_with_cluster
from hjb_drake.benchmark.episodes import Method, Protocol
from hjb_drake.benchmark.failures import branch_counts, explain_failure
from hjb_drake.benchmark.methods import make_method, method_error, methods_line
from hjb_drake.benchmark.options import at_least_one, seed_number
from hjb_drake.benchmark.report import (
    bounds_note,
    load_summaries,
    write_episodes_csv,
)
from hjb_drake.benchmark.runner import (
    comma_separated,
    make_jobs,
    names_error,
    rerun_error,
    run_jobs,
)
from hjb_drake.benchmark.tasks import (
    OBSTACLE_VARIANTS,
    SamplingConfig,
    generate_task_set,
)
from hjb_drake.control.configs import HjbAvoidConfig, HjbConfig, HjbReachConfig
from hjb_drake.geometry.arm_spheres import make_arm_spheres
from hjb_drake.model.arm import make_kinematics_plant
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.output_files import OUTPUTS
from hjb_drake.sim.configs import PLANT_MODES
from hjb_drake.versions import provenance_line

CASES = ("regulation", "regulation_obstacle", *OBSTACLE_VARIANTS)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=at_least_one, default=1)
    parser.add_argument("--max-tasks", type=at_least_one)
    parser.add_argument("--workers", type=at_least_one, default=os.cpu_count() or 1)
    parser.add_argument(
        "--output-dir",
        type=Path,
        default=OUTPUTS / "avoidance",
        help="default: outputs/avoidance (the committed page: docs/results)",
    )
    parser.add_argument("--cases", default=",".join(CASES))
    parser.add_argument(
        "--methods",
        default=",".join(METHODS),
        help=f"comma-separated, of: {', '.join(METHODS)}; or any registered "
        "controller (hjb-drake list-controllers) or module:attribute naming a "
        "ControllerSpec",
    )
    parser.add_argument(
        "--seed",
        type=seed_number,
        default=SamplingConfig().seed,
        help="task set seed (default: the benchmark's)",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="reuse the episodes of the output directory's avoidance_episodes.csv",
    )
    parser.add_argument(
        "--rerun",
        default="",
        help="with --resume, methods (comma-separated) whose episodes run again",
    )
    parser.add_argument(
        "--command-stage",
        action="store_true",
        help="put the command stage (acceleration limit, braking) on every "
        "method's command alike (default: off, as Table I's protocol)",
    )
    parser.add_argument(
        "--plant",
        choices=PLANT_MODES,
        default="kinematic",
        help="the plant every episode runs on (default: kinematic, as Table "
        "I's protocol; dynamic: the servo-driven MultibodyPlant, about 10x "
        "the cost, with the command stage on)",
    )
    add_cluster_argument(parser)
    args = parser.parse_args(argv)
    error = (
        method_error(comma_separated(args.methods), also=METHODS)
        or names_error("--cases", comma_separated(args.cases), CASES)
        or rerun_error(
            comma_separated(args.rerun), args.methods.split(","), args.resume
        )
    )
    if error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return run_with_cluster(args, lambda cluster: run(args, cluster))


def run(args, cluster: Cluster | None) -> int:
    """Runs the comparison the flags say, its episodes on `cluster` (None:
    the local process pool), and writes its page; returns the exit code."""
    start = time.perf_counter()
    kinematics = ArmKinematics(make_kinematics_plant())
    task_set = generate_task_set(
        kinematics, make_arm_spheres(), SamplingConfig(seed=args.seed)
    )
    # (The dynamic plant has the stage on, as every run on it does by
    # default.)
    stage = args.command_stage or args.plant == "dynamic"
    protocol = Protocol(num_trials=args.trials, command_stage=stage, plant=args.plant)
    names = comma_separated(args.methods)
    cases = comma_separated(args.cases)
    rerun = set(comma_separated(args.rerun))
    methods = [avoidance_method(name) for name in names]
    jobs = make_jobs(methods, task_set, protocol, cases, args.max_tasks)
    previous = []
    episodes_csv = args.output_dir / "avoidance_episodes.csv"
    if args.resume and episodes_csv.exists():
        previous = [s for s in load_summaries(episodes_csv) if s.method not in rerun]
    summaries = run_jobs(
        methods,
        task_set,
        protocol,
        jobs,
        workers=args.workers,
        previous=previous,
        cluster=cluster,
    )
    elapsed = time.perf_counter() - start
    reused = f", reusing {len(previous)} episodes of an earlier run" if previous else ""

    intro = (
        f"Generated by `python benchmarks/avoidance.py {' '.join(command_flags(args))}` "
        f"({len(jobs)} episodes, {args.plant} plant, 125 Hz; this invocation "
        f"{elapsed / 60:.1f} min{reused}): the "
        f"benchmark's regulation tasks (seed {args.seed}"
        f"{'' if args.seed == SamplingConfig().seed else ', not the tuning set'}) "
        "without an obstacle; with a 5 cm "
        "sphere midway on the start-goal line (`regulation_obstacle`); with the cube "
        "(`_box`) or the upright cylinder (`_cylinder`) inscribed in that sphere; and "
        f"with the sphere crossing the line at {protocol.crossing_speed} m/s, "
        f"through the midpoint at t = {protocol.crossing_time} s (`_moving`; "
        "from the side where it starts clear of the arm and misses the robot's "
        "base). "
        "Default gains, no calibration. Clearance is SceneGraph's: the signed "
        "distance between the arm's collision geometry and the obstacle. "
        f"`{BARE}` is hjb_avoid with `clearance_margin`, `goal_fade_radius` and "
        "`approach_speed_limit` set to 0: the law as the issue states it."
        + (
            " The command stage (acceleration limit 1.4 rad/s², position-limit "
            "braking, latency predictor) is on every method's command."
            if stage
            else ""
        )
    )
    header = (
        "| method | case | episodes | converged | arm inside the obstacle | "
        "end effector inside | min clearance (cm) | median min clearance (cm) | "
        "median conv. time (s) | ANTC |"
    )
    lines = [
        "# The obstacle problem, measured",
        "",
        provenance_line(),
        "",
        intro,
        "",
        methods_line(methods),
        "",
        header,
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    rows_of = {
        (m.name, c): [s for s in summaries if s.method == m.name and s.case == c]
        for m in methods
        for c in cases
    }
    for method in methods:
        for case in cases:
            rows = rows_of[method.name, case]
            if not rows:
                continue
            clearance = np.array([s.min_clearance for s in rows])
            finite = clearance[np.isfinite(clearance)]
            times = np.array([s.convergence_time for s in rows])
            lines.append(
                f"| {method.name} | {case} | {len(rows)} | "
                f"{100 * np.mean([s.converged for s in rows]):.0f} % | "
                f"{100 * np.mean([s.collided for s in rows]):.0f} % | "
                f"{100 * np.mean([s.end_effector_collided for s in rows]):.0f} % | "
                + (
                    f"{100 * finite.min():.1f} | {100 * np.median(finite):.1f}"
                    if finite.size
                    else "– | –"
                )
                + f" | {np.median(np.where(np.isfinite(times), times, np.inf)):.2f} | "
                f"{np.mean([s.antc for s in rows]):.4g} |"
            )
    lines += ["", bounds_note(summaries, [m.name for m in methods], protocol.plant)]
    for name in ("hjb_avoid", BARE, REACH):
        if any(rows_of.get((name, c)) for c in cases):
            lines += ["", *goal_lines(rows_of, cases, name)]
    if any(rows_of.get((REACH, c)) for c in cases):
        lines += ["", *branch_lines(kinematics, task_set)]
        lines += ["", *failure_lines(rows_of, cases, methods, task_set, protocol)]
    args.output_dir.mkdir(parents=True, exist_ok=True)
    path = args.output_dir / "avoidance.md"
    path.write_text("\n".join(lines) + "\n")
    write_episodes_csv(summaries, args.output_dir / "avoidance_episodes.csv")
    plot_clearances(rows_of, methods, cases, args.output_dir / "avoidance.png")
    print("\n".join(lines))
    print(f"wrote {path}")
    return 0


BARE = "hjb_avoid (bare)"
REACH = "hjb_reach"
# The methods of the page, by name (in its order).
METHODS = {
    "hjb (paper law)": lambda: Method("hjb (paper law)", HjbConfig()),
    "hjb_avoid": lambda: Method("hjb_avoid", HjbAvoidConfig()),
    BARE: lambda: Method(
        BARE,
        HjbAvoidConfig(
            clearance_margin=0.0, goal_fade_radius=0.0, approach_speed_limit=0.0
        ),
    ),
    REACH: lambda: Method(REACH, HjbReachConfig()),
    "drake_diffik": lambda: make_method("drake_diffik"),
    "drake_diffik_collision": lambda: make_method("drake_diffik_collision"),
}


def avoidance_method(name: str) -> Method:
    """The page's method `name` (one of METHODS, or any registered
    controller with its defaults: `make_method`)."""
    return METHODS[name]() if name in METHODS else make_method(name)


def command_flags(args) -> list[str]:
    """The flags that name this run's episodes (for the page's command)."""
    flags = [f"--trials {args.trials}"]
    if args.seed != SamplingConfig().seed:
        flags.append(f"--seed {args.seed}")
    if args.methods != ",".join(METHODS):
        flags.append(f"--methods '{args.methods}'")
    if args.cases != ",".join(CASES):
        flags.append(f"--cases {args.cases}")
    if args.max_tasks:
        flags.append(f"--max-tasks {args.max_tasks}")
    if args.command_stage:
        flags.append("--command-stage")
    if args.plant != "kinematic":
        flags.append(f"--plant {args.plant}")
    return flags


def branch_lines(kinematics, task_set) -> list[str]:
    """The task set's IK branches (closed-form IK from every start)."""
    counts = branch_counts(kinematics, task_set)
    text = (
        f"IK branches of the {counts.tasks} regulation tasks (closed-form IK of "
        "each target from its start): "
        f"{counts.off_start_branch} have no solution on the start's own branch "
        "within the joint limits (a local method that keeps the branch cannot "
        f"finish them); for {counts.nearest_on_other_branch} the nearest "
        "solution, the one hjb_reach takes when nothing is in the way, is on "
        f"another branch; {counts.unreachable} have no solution at all."
    )
    return [text]


def failure_lines(rows_of, cases, methods, task_set, protocol) -> list[str]:
    """Every hjb_reach episode that did not converge, with its reason
    (``failures.explain_failure``: the episode run again)."""
    method = next(m for m in methods if m.name == REACH)
    limits = ArmKinematics(make_kinematics_plant()).position_limits()
    lines = [f"{REACH}: every episode that did not converge, and why:", ""]
    count = 0
    for case in cases:
        tasks = task_set.case(case)
        index_of = {t.task_id: i for i, t in enumerate(tasks)}
        for s in rows_of.get((REACH, case), []):
            if s.converged:
                continue
            i = index_of[s.task_id]
            reason = explain_failure(
                method, case, tasks[i], i, s.trial, protocol, limits
            )
            lines.append(f"- {case} {s.task_id} (trial {s.trial}): {reason}")
            count += 1
    if not count:
        lines.append("- none")
    return lines


GOAL_CLEARANCE = 0.01
GOAL_CONVERGED = 0.95
GOAL_ANTC_RATIO = 1.25


def goal_lines(rows_of, cases, method: str = "hjb_avoid") -> list[str]:
    """The issue's measured goal for `method`, case by case: no collision,
    clearance >= 1 cm, >= 95 % converged, ANTC within 25 % of the
    obstacle-free case (the same tasks without the obstacle). Convergence is
    also given among the tasks the method solves without the obstacle (what
    the obstacle costs it)."""
    free = rows_of.get((method, "regulation"), [])
    free_antc = np.mean([s.antc for s in free]) if free else np.nan
    solved = {s.task_id for s in free if s.converged}
    header = (
        f"{method} against the goal (no collision, min clearance >= 1 cm, "
        ">= 95 % converged, ANTC <= 1.25 x its obstacle-free ANTC "
        f"{free_antc:.4g}; obstacle-free it converges on {len(solved)} of "
        f"{len(free)} tasks):"
    )
    lines = [header, ""]
    for case in cases:
        rows = rows_of.get((method, case), [])
        if case == "regulation" or not rows:
            continue
        clearance = min(s.min_clearance for s in rows)
        converged = np.mean([s.converged for s in rows])
        of_solved = [s.converged for s in rows if s.task_id in solved]
        ratio = np.mean([s.antc for s in rows]) / free_antc
        checks = [
            ("no collision", not any(s.collided for s in rows)),
            (f"min clearance {100 * clearance:.1f} cm", clearance >= GOAL_CLEARANCE),
            (f"{100 * converged:.0f} % converged", converged >= GOAL_CONVERGED),
            (f"ANTC ratio {ratio:.2f}", ratio <= GOAL_ANTC_RATIO),
        ]
        verdict = ", ".join(
            f"{label} ({'met' if ok else 'NOT met'})" for label, ok in checks
        )
        share = 100 * np.mean(of_solved) if of_solved else float("nan")
        lines.append(
            f"- {case}: {verdict}; {share:.0f} % converged of the tasks solved "
            "without the obstacle"
        )
    return lines


def plot_clearances(rows_of, methods, cases, path: Path) -> None:
    """Per case and method, the distribution of each episode's minimum
    whole-arm clearance (cm), with the 1 cm goal line."""
    from matplotlib.figure import Figure

    obstacle_cases = [c for c in cases if c != "regulation"]
    if not obstacle_cases:
        return
    figure = Figure(
        figsize=(2.6 * len(obstacle_cases) + 1.0, 3.6), layout="constrained"
    )
    axes = figure.subplots(1, len(obstacle_cases), sharey=True, squeeze=False)[0]
    for ax, case in zip(axes, obstacle_cases, strict=True):
        data = [
            100 * np.array([s.min_clearance for s in rows_of[m.name, case]])
            for m in methods
        ]
        ax.boxplot(data, whis=(0, 100))
        ax.set_xticks(
            range(1, len(methods) + 1),
            [m.name for m in methods],
            rotation=35,
            ha="right",
            fontsize=8,
        )
        ax.axhline(0.0, color="k", lw=0.8)
        ax.axhline(100 * GOAL_CLEARANCE, color="g", lw=0.8, ls="--")
        ax.set_title(case.replace("regulation_obstacle", "obstacle"), fontsize=9)
    axes[0].set_ylabel("min whole-arm clearance (cm)")
    figure.savefig(path, dpi=110)


if __name__ == "__main__":
    sys.exit(main())
