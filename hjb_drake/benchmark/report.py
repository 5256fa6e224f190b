"""Tables and the chart of a protocol run, beside the paper's Table I."""

from __future__ import annotations

import csv
import gzip
import io
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import yaml

from hjb_drake.benchmark.calibration import CalibrationResult
from hjb_drake.benchmark.episodes import EpisodeSummary
from hjb_drake.benchmark.tasks import CASES
from hjb_drake.versions import provenance_line

PAPER_TABLE = Path(__file__).with_name("paper_table1.yaml")
# A C_i above this means the command chattered between the velocity limits
# (a sign flip at 2 rad/s every 8 ms alone adds (4/0.008)² = 2.5e5 per joint).
CHATTER_ANTC = 1e4
CASE_LABELS = {
    "regulation": "Case I, no obstacle",
    "regulation_obstacle": "Case I, obstacle",
    "tracking_slow": "Case II, ω < 1 rad/s",
    "tracking_fast": "Case II, ω > 1 rad/s",
}


def load_paper_table() -> dict:
    return yaml.safe_load(PAPER_TABLE.read_text())


@dataclass
class CellStats:
    method: str
    case: str
    episodes: int
    antc_mean: float
    antc_std: float
    # Median and 90th percentile of the episodes' C_i: the mean is carried
    # by the few episodes that chatter at the velocity limits.
    antc_median: float
    antc_p90: float
    # Episodes whose command flipped sign at the limits (C_i above 1e4).
    chatter_rate: float
    convergence_rate: float
    collision_rate: float
    end_effector_collision_rate: float
    min_clearance: float
    median_clearance: float
    median_convergence_time: float
    mean_compute_time_us: float
    first_compute_time_ms: float
    peak_velocity_ratio: float
    tracking_error_mm: float


def _nanmean(values) -> float:
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return float(np.mean(values)) if values.size else float("nan")


def cell_stats(
    summaries: list[EpisodeSummary], method: str, case: str
) -> CellStats | None:
    rows = [s for s in summaries if s.method == method and s.case == case]
    if not rows:
        return None
    trials = sorted({s.trial for s in rows})
    # ANTC of a trial = mean C_i over its tasks; the table gives the mean and
    # the standard deviation of that over the trials.
    per_trial = [np.mean([s.antc for s in rows if s.trial == t]) for t in trials]
    clearance = np.array([s.min_clearance for s in rows])
    finite_clearance = clearance[np.isfinite(clearance)]
    times = np.array([s.convergence_time for s in rows])
    return CellStats(
        method=method,
        case=case,
        episodes=len(rows),
        antc_mean=float(np.mean(per_trial)),
        antc_std=float(np.std(per_trial, ddof=1)) if len(per_trial) > 1 else 0.0,
        antc_median=float(np.median([s.antc for s in rows])),
        antc_p90=float(np.percentile([s.antc for s in rows], 90)),
        chatter_rate=float(np.mean([s.antc > CHATTER_ANTC for s in rows])),
        convergence_rate=float(np.mean([s.converged for s in rows])),
        collision_rate=float(np.mean([s.collided for s in rows])),
        end_effector_collision_rate=float(
            np.mean([s.end_effector_collided for s in rows])
        ),
        min_clearance=float(finite_clearance.min())
        if finite_clearance.size
        else float("inf"),
        median_clearance=float(np.median(finite_clearance))
        if finite_clearance.size
        else float("inf"),
        median_convergence_time=float(
            np.median(np.where(np.isfinite(times), times, np.inf))
        ),
        mean_compute_time_us=1e6 * _nanmean([s.mean_compute_time for s in rows]),
        first_compute_time_ms=1e3 * _nanmean([s.first_compute_time for s in rows]),
        peak_velocity_ratio=float(np.max([s.peak_velocity_ratio for s in rows])),
        tracking_error_mm=1e3 * _nanmean([s.tracking_error for s in rows])
        if case.startswith("tracking")
        else float("nan"),
    )


# The following error beyond which the arm is counted as held or pushed
# off its commands (a contact), rad: the dynamic plant's servo lags by a few
# mrad at full speed; the contacts measured hold it 0.3-9 rad off.
CONTACT_FOLLOWING_ERROR = 0.05


def bounds_note(summaries: list[EpisodeSummary], methods: list[str], plant: str) -> str:
    """One line on the commands' steps and the joint positions over every
    episode that records them, per method: the command stage's guarantees,
    checked (or, with the stage off, how far the commands are from them).
    The joint positions are counted apart where the arm was held off its
    commands (following error above CONTACT_FOLLOWING_ERROR): on the
    ``dynamic`` plant a contact held or pushed it (no command keeps a joint
    pushed by a contact inside its limits); on the ``kinematic`` plant,
    which has no contacts, the ideal arm held a joint at its position limit
    while the commands drove it on. Episodes run before these figures were
    recorded (nan) are named, not counted."""
    parts = []
    unrecorded = []
    recorded = 0
    pushed = []
    for method in methods:
        mine = [s for s in summaries if s.method == method]
        if not mine:
            continue
        steps = np.array([s.peak_acceleration_ratio for s in mine])
        excess = np.array([s.position_limit_excess for s in mine])
        following = np.array([s.peak_following_error for s in mine])
        if np.all(np.isnan(steps)):
            unrecorded.append(method)
            continue
        recorded += int(np.sum(~np.isnan(steps)))
        contact = following > CONTACT_FOLLOWING_ERROR
        followed_excess = np.where(contact, 0.0, excess)
        parts.append(
            f"{method} {np.nanmax(steps):.3g} / "
            f"{1e3 * np.nanmax(followed_excess):.3g} mrad"
        )
        if contact.any():
            outside = contact & (excess > 0.0)
            pushed.append(
                (
                    method,
                    int(contact.sum()),
                    int(outside.sum()),
                    float(np.max(excess[contact])),
                    float(np.max(following[contact])),
                )
            )
    if not parts:
        return "The episodes do not record the command steps and joint positions."
    text = (
        f"Bounds over the {recorded} episodes that record them, per method: the "
        "largest command step against the acceleration limit, max |Δu_i| / (T a_i) "
        "(from rest; a the stage's acceleration limits, 1.4 rad/s² by default; "
        "≤ 1 is within), and the "
        "farthest any joint went outside its position limits (but where the "
        "arm was held off its commands, counted next): " + ", ".join(parts) + "."
    )
    if pushed:
        held = (
            "The ideal arm held a joint at its position limit while the "
            "commands drove it on"
            if plant == "kinematic"
            else "A contact held or pushed the arm off its commands"
        )
        text += (
            f" {held} (following "
            f"error above {1e3 * CONTACT_FOLLOWING_ERROR:.0f} mrad, "
            "peak_following_error) in: "
            + ", ".join(
                f"{method} {count} episodes ({outside} outside a limit, by up "
                f"to {1e3 * worst:.3g} mrad; following error up to {error:.2g} rad)"
                for method, count, outside, worst, error in pushed
            )
            + "."
        )
    if unrecorded:
        text += (
            f" Not recorded for {', '.join(unrecorded)} (episodes run before "
            "these figures were)."
        )
    return text


def both_ways_lines(
    staged: list[EpisodeSummary],
    plain: list[EpisodeSummary],
    methods: list[str],
    cases: list[str],
) -> list[str]:
    """A markdown table of the same episodes (method, case, task, trial)
    without and with the command stage: ANTC (mean over trials), converged
    fraction and median convergence time, side by side. Only the episodes
    present in both are compared."""

    def key(s):
        return (s.method, s.case, s.task_id, s.trial)

    common = {key(s) for s in staged} & {key(s) for s in plain}
    staged = [s for s in staged if key(s) in common]
    plain = [s for s in plain if key(s) in common]
    lines = [
        (
            "| method | case | episodes | ANTC: no stage | ANTC: stage | "
            "converged: no stage | converged: stage | median conv. time (s): "
            "no stage | stage |"
        ),
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for method in methods:
        for case in cases:
            without = cell_stats(plain, method, case)
            with_stage = cell_stats(staged, method, case)
            if without is None or with_stage is None:
                continue
            lines.append(
                f"| {method} | {case} | {without.episodes} | "
                f"{_fmt(without.antc_mean)} | {_fmt(with_stage.antc_mean)} | "
                f"{100 * without.convergence_rate:.0f} % | "
                f"{100 * with_stage.convergence_rate:.0f} % | "
                f"{without.median_convergence_time:.2f} | "
                f"{with_stage.median_convergence_time:.2f} |"
            )
    return lines


def _fmt(x: float, digits: int = 3) -> str:
    if not np.isfinite(x):
        return "–" if np.isnan(x) else "∞"
    return f"{x:.{digits}g}"


def write_report(
    summaries: list[EpisodeSummary],
    methods: list[str],
    calibration: list[CalibrationResult],
    output_dir,
    *,
    title: str,
    notes: list[str],
    appendix: list[str] = (),
) -> dict[str, Path]:
    """Writes table1.md (`appendix` lines at its end), table1.csv,
    episodes.csv.gz and table1.png."""
    output_dir = Path(output_dir)
    output_dir.mkdir(parents=True, exist_ok=True)
    paper = load_paper_table()
    stats = {(m, c): cell_stats(summaries, m, c) for m in methods for c in CASES}
    stats = {k: v for k, v in stats.items() if v is not None}
    cases = [c for c in CASES if any(k[1] == c for k in stats)]

    lines = [f"# {title}", "", provenance_line(), ""]
    lines += notes + [""]
    lines.append("## ANTC (ours, mean ± std over trials) beside the paper's Table I")
    lines.append("")
    header = (
        "| method | "
        + " | ".join(f"{CASE_LABELS[c]}: ours | paper" for c in cases)
        + " |"
    )
    lines.append(header)
    lines.append("|---|" + "---|---|" * len(cases))
    for m in methods:
        cells = []
        for c in cases:
            s = stats.get((m, c))
            ours = f"{_fmt(s.antc_mean, 4)} ± {_fmt(s.antc_std, 2)}" if s else "–"
            entry = paper["methods"].get(m)
            if entry:
                i = paper["cases"].index(c)
                theirs = f"{entry['mean'][i]:g} ± {entry['spread'][i]:g}"
            else:
                theirs = "(not in the paper)"
            cells += [ours, theirs]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("## Per method and case")
    lines.append("")
    lines.append(
        "| method | case | episodes | ANTC median / p90 | chatter | converged |"
        " collisions (arm / EE) | min clearance (cm) | median clearance (cm) |"
        " median conv. time (s) | compute / step (µs) | first tick (ms) |"
        " peak |u|/limit | tracking err. (mm) |"
    )
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for m in methods:
        for c in cases:
            s = stats.get((m, c))
            if s is None:
                continue
            lines.append(
                f"| {m} | {c} | {s.episodes} | {_fmt(s.antc_median)} / {_fmt(s.antc_p90)} | "
                f"{100 * s.chatter_rate:.0f} % | {100 * s.convergence_rate:.0f} % | "
                f"{100 * s.collision_rate:.0f} % / {100 * s.end_effector_collision_rate:.0f} % | "
                f"{_fmt(100 * s.min_clearance)} | {_fmt(100 * s.median_clearance)} | "
                f"{_fmt(s.median_convergence_time)} | {_fmt(s.mean_compute_time_us)} | "
                f"{_fmt(s.first_compute_time_ms)} | {s.peak_velocity_ratio:.2f} | "
                f"{_fmt(s.tracking_error_mm)} |"
            )
    lines.append("")
    lines.append("## Calibrated gains")
    lines.append("")
    lines.append(
        "| method | gain | median conv. time (s) | target (s) | converged (calibration set) |"
    )
    lines.append("|---|---|---|---|---|")
    for r in calibration:
        lines.append(
            f"| {r.method} | {r.gain:.4g} | {_fmt(r.median_time)} | {r.target_time:.3g} | "
            f"{100 * r.converged_fraction:.0f} % |"
        )
    if appendix:
        lines += ["", *appendix]
    md = output_dir / "table1.md"
    md.write_text("\n".join(lines) + "\n")

    csv_path = output_dir / "table1.csv"
    with csv_path.open("w", newline="") as f:
        fields = list(CellStats.__dataclass_fields__) + [
            "paper_antc_mean",
            "paper_antc_spread",
        ]
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        for (m, c), s in stats.items():
            row = asdict(s)
            entry = paper["methods"].get(m)
            i = paper["cases"].index(c)
            row["paper_antc_mean"] = entry["mean"][i] if entry else ""
            row["paper_antc_spread"] = entry["spread"][i] if entry else ""
            writer.writerow(row)
    episodes_path = write_episodes_csv(summaries, output_dir / EPISODES_FILE)
    png = output_dir / "table1.png"
    _bar_chart(stats, methods, cases, paper, png)
    return {"md": md, "csv": csv_path, "episodes": episodes_path, "png": png}


# The per-episode table of a Table I run, gzipped (19 250 rows are 3.3 MB
# of CSV, 0.9 MB compressed).
EPISODES_FILE = "episodes.csv.gz"


def _open_text(path: Path, mode: str):
    """Opens a CSV for text reading or writing, gzipped when it ends in .gz."""
    if path.suffix == ".gz":
        # mtime 0: the same episodes give the same bytes.
        binary = gzip.GzipFile(path, mode + "b", mtime=0)
        return io.TextIOWrapper(binary, encoding="utf-8", newline="")
    return path.open(mode, newline="")


def write_episodes_csv(summaries, path) -> Path:
    """Writes one row per episode (what ``load_summaries`` reads back);
    gzipped when `path` ends in .gz."""
    path = Path(path)
    with _open_text(path, "w") as f:
        writer = csv.DictWriter(f, fieldnames=list(EpisodeSummary.__dataclass_fields__))
        writer.writeheader()
        for s in summaries:
            writer.writerow(asdict(s))
    return path


def load_summaries(path) -> list[EpisodeSummary]:
    """Reads the episodes CSV a run wrote (gzipped when it ends in .gz)."""
    types = {
        name: field.type for name, field in EpisodeSummary.__dataclass_fields__.items()
    }
    summaries = []
    with _open_text(Path(path), "r") as f:
        for row in csv.DictReader(f):
            values = {}
            for name, text in row.items():
                kind = types[name]
                if kind in ("bool", bool):
                    values[name] = text == "True"
                elif kind in ("int", int):
                    values[name] = int(text)
                elif kind in ("float", float):
                    values[name] = float(text)
                else:
                    values[name] = text
            summaries.append(EpisodeSummary(**values))
    return summaries


def _bar_chart(stats, methods, cases, paper, path: Path) -> None:
    from matplotlib.figure import Figure

    figure = Figure(figsize=(4.2 * len(cases), 4.6), dpi=110)
    for k, case in enumerate(cases):
        axes = figure.add_subplot(1, len(cases), k + 1)
        x = np.arange(len(methods))
        ours = [
            stats[(m, case)].antc_mean if (m, case) in stats else np.nan
            for m in methods
        ]
        ours_std = [
            stats[(m, case)].antc_std if (m, case) in stats else 0 for m in methods
        ]
        i = paper["cases"].index(case)
        theirs = [
            paper["methods"][m]["mean"][i] if m in paper["methods"] else np.nan
            for m in methods
        ]
        theirs_std = [
            paper["methods"][m]["spread"][i] if m in paper["methods"] else 0
            for m in methods
        ]
        axes.bar(
            x - 0.2, ours, 0.4, yerr=ours_std, capsize=3, label="ours", color="tab:blue"
        )
        axes.bar(
            x + 0.2,
            theirs,
            0.4,
            yerr=theirs_std,
            capsize=3,
            label="paper",
            color="tab:gray",
        )
        axes.set_xticks(x)
        axes.set_xticklabels(methods, rotation=45, ha="right")
        axes.set_yscale("log")
        axes.set_title(CASE_LABELS[case])
        axes.set_ylabel("ANTC")
        axes.grid(True, axis="y", alpha=0.3)
        if k == 0:
            axes.legend()
    figure.tight_layout()
    figure.savefig(path)
