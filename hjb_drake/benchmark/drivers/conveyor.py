"""The conveyor's operating envelope: pick success and cycle time as the
belt speed, the camera's latency and its noise grow
(``conveyor_pick``, kinematic plant, 10 items a run).

    python benchmarks/conveyor.py [--items 10] [--seeds 1] [--workers 2]

Run by hand; writes docs/results/conveyor.md, conveyor.csv and conveyor.png.
Sweeps, each from the default (0.2 m/s, 30 Hz camera 50 ms late, 2 mm
noise):
    speed        belt speed 0.05 .. 1.0 m/s, default camera;
    speed_truth  the same with perfect perception (no camera);
    speed_fast_descent  0.6 .. 1.2 m/s with the descent 3× faster (0.3 m/s);
    latency      camera latency 0 .. 0.5 s at 0.2 and at 0.4 m/s;
    noise        camera noise 1 .. 50 mm at 0.2 m/s (the filter told the
                 same noise).
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from hjb_drake.benchmark.options import at_least_one
from hjb_drake.output_files import OUTPUTS
from hjb_drake.resources import WAREHOUSE_SCENARIOS
from hjb_drake.versions import provenance_line

SCENARIO = WAREHOUSE_SCENARIOS
SPEEDS = [0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0]
LATENCIES = [0.0, 0.05, 0.1, 0.2, 0.3, 0.5]
# Fast belts again with a 3× faster final descent (0.3 m/s).
FAST_SPEEDS = [0.6, 0.8, 1.0, 1.2]
NOISES = [0.001, 0.002, 0.005, 0.01, 0.02, 0.05]
# Every case's pose-noise camera, unless its sweep changes it: 30 Hz, 2 mm
# per axis (and the default 50 ms latency).
BASE_RATE_HZ = 30.0
BASE_NOISE = 0.002


def cases() -> list[dict]:
    """Every run of the envelope (before seeds), as a dict of settings."""
    out = []
    for speed in SPEEDS:
        out.append({"sweep": "speed", "speed": speed})
        out.append({"sweep": "speed_truth", "speed": speed, "camera": False})
    for speed in FAST_SPEEDS:
        out.append(
            {"sweep": "speed_fast_descent", "speed": speed, "descend_speed": 0.3}
        )
    for speed in (0.2, 0.4):
        for latency in LATENCIES:
            out.append({"sweep": "latency", "speed": speed, "latency": latency})
    for noise in NOISES:
        out.append({"sweep": "noise", "speed": 0.2, "noise": noise})
    return out


def run_case(case: dict) -> dict:
    """Runs one case (in a worker process); returns its row."""
    from hjb_drake.apps.warehouse.run import run_warehouse
    from hjb_drake.apps.warehouse.scenario import (
        load_warehouse_scenario,
        validate_warehouse_scenario,
    )

    scenario = load_warehouse_scenario(SCENARIO, "conveyor_pick")
    scenario.conveyor.speed = case["speed"]
    scenario.conveyor.max_items = case["items"]
    scenario.use_camera = case.get("camera", True)
    # The envelope is the pose-noise camera's, from this page's own base
    # settings (not the camera's defaults, which follow the rendered one).
    scenario.camera_kind = "pose_noise"
    scenario.camera.rate_hz = BASE_RATE_HZ
    scenario.camera.position_noise_std = BASE_NOISE
    scenario.camera.random_seed = case["seed"]
    if "latency" in case:
        scenario.camera.latency = case["latency"]
    if "noise" in case:
        scenario.camera.position_noise_std = case["noise"]
        scenario.estimator.measurement_noise_std = case["noise"]
        # A new item is a jump well beyond the noise (3-D: ~1.6 σ typical).
        scenario.estimator.reset_distance = max(0.1, 6.0 * case["noise"])
    if "descend_speed" in case:
        scenario.supervisor.descend_speed = case["descend_speed"]
    # Long enough for every item to pass the window's far end.
    window_end = scenario.conveyor.reach_window[1]
    last_spawn = (case["items"] - 1) / scenario.conveyor.item_rate
    scenario.duration = last_spawn + window_end / case["speed"] + 10.0
    validate_warehouse_scenario(scenario)
    result = run_warehouse(scenario)
    cycle = result.cycle_times
    descend = [
        float(np.max(e[t > 1.0])) if np.any(t > 1.0) else np.nan
        for _, t, e in result.approach_errors()
    ]
    reasons = Counter(r.reason for r in result.skipped)
    return {
        **{
            k: case.get(k, "")
            for k in ("sweep", "speed", "latency", "noise", "descend_speed", "seed")
        },
        "camera": case.get("camera", True),
        "items": result.num_items,
        "picked": len(result.picked),
        "placed": len(result.placed),
        "skipped": len(result.skipped),
        "success_rate": len(result.placed) / result.num_items,
        "cycle_time_mean": float(cycle.mean()) if cycle.size else np.nan,
        "cycle_time_max": float(cycle.max()) if cycle.size else np.nan,
        "tracking_error_max_mm": 1000.0 * float(np.nanmax(descend))
        if descend and np.isfinite(descend).any()
        else np.nan,
        "min_clearance_cm": 100.0 * result.min_clearance,
        "peak_velocity_ratio": result.peak_velocity_ratio,
        "skip_reasons": "; ".join(f"{n}× {r}" for r, n in reasons.items()),
        "wall_time": result.wall_time,
        "sim_time": float(result.times[-1]),
    }


def _aggregate(rows: list[dict]) -> list[dict]:
    """Means over seeds per case."""
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        key = (row["sweep"], row["speed"], row["latency"], row["noise"], row["camera"])
        key += (row["descend_speed"],)
        groups.setdefault(key, []).append(row)
    out = []
    for key, group in groups.items():
        merged = dict(group[0])
        for name in (
            "success_rate",
            "picked",
            "placed",
            "skipped",
            "cycle_time_mean",
            "cycle_time_max",
            "tracking_error_max_mm",
            "min_clearance_cm",
            "peak_velocity_ratio",
        ):
            values = np.array([r[name] for r in group], dtype=float)
            merged[name] = (
                float(np.nanmean(values)) if np.isfinite(values).any() else np.nan
            )
        merged["min_clearance_cm"] = min(r["min_clearance_cm"] for r in group)
        merged["seeds"] = len(group)
        reasons = Counter()
        for r in group:
            for part in filter(None, r["skip_reasons"].split("; ")):
                count, reason = part.split("× ", 1)
                reasons[reason] += int(count)
        merged["skip_reasons"] = "; ".join(f"{n}× {r}" for r, n in reasons.items())
        out.append(merged)
    return out


def _fmt(value, digits=2) -> str:
    if isinstance(value, float) and not np.isfinite(value):
        return "–"
    return f"{value:.{digits}f}" if isinstance(value, float) else str(value)


def write_report(rows: list[dict], out_dir: Path, wall: float, argv: str) -> None:
    table = _aggregate(rows)
    out_dir.mkdir(parents=True, exist_ok=True)
    with open(out_dir / "conveyor.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    lines = [
        "# Conveyor envelope: pick success and cycle time",
        "",
        provenance_line(),
        "",
        (
            f"Generated by `{argv}` in {wall / 60:.1f} min "
            f"({len(rows)} runs, {rows[0]['items']} items each, kinematic plant, "
            "HJB tracking law with the default gains, 125 Hz). "
            "Success = items placed / items. Cycle time: from starting on an item "
            "to placing it. Tracking error: the largest ‖e_p‖ more than 1 s into "
            "an approach (after the blend onto the item), over the run's items. "
            "Clearance: the arm's and gripper's smallest distance to the scene."
        ),
        "",
    ]
    titles = {
        "speed": "Belt speed, default camera (30 Hz, 50 ms, 2 mm)",
        "speed_truth": "Belt speed, perfect perception (no camera)",
        "speed_fast_descent": "Fast belts, default camera, descent at 0.3 m/s",
        "latency": "Camera latency (s)",
        "noise": "Camera noise (m per axis) at 0.2 m/s",
    }
    for sweep, title in titles.items():
        lines += [f"## {title}", ""]
        lines.append(
            "| speed (m/s) | latency (s) | noise (m) | success | cycle mean / max (s) "
            "| tracking max (mm) | min clearance (cm) | peak \\|u\\|/limit | skipped because |"
        )
        lines.append("|---|---|---|---|---|---|---|---|---|")
        for row in (r for r in table if r["sweep"] == sweep):
            lines.append(
                f"| {row['speed']} | {row['latency'] if row['latency'] != '' else 0.05} "
                f"| {row['noise'] if row['noise'] != '' else 0.002} "
                f"| {100 * row['success_rate']:.0f} % "
                f"| {_fmt(row['cycle_time_mean'])} / {_fmt(row['cycle_time_max'])} "
                f"| {_fmt(row['tracking_error_max_mm'], 1)} "
                f"| {_fmt(row['min_clearance_cm'], 1)} "
                f"| {_fmt(row['peak_velocity_ratio'])} | {row['skip_reasons'] or '–'} |"
            )
        lines.append("")
    (out_dir / "conveyor.md").write_text("\n".join(lines))
    _plot(table, out_dir / "conveyor.png")


def _plot(table: list[dict], path: Path) -> None:
    from matplotlib.figure import Figure

    figure = Figure(figsize=(13, 4.2), layout="constrained")
    axes = figure.subplots(1, 3)
    for sweep, label in (
        ("speed", "camera"),
        ("speed_truth", "perfect perception"),
        ("speed_fast_descent", "camera, descent 0.3 m/s"),
    ):
        rows = [r for r in table if r["sweep"] == sweep]
        speeds = [r["speed"] for r in rows]
        axes[0].plot(speeds, [100 * r["success_rate"] for r in rows], "o-", label=label)
        axes[1].plot(speeds, [r["cycle_time_mean"] for r in rows], "o-", label=label)
    axes[0].set_xlabel("belt speed (m/s)")
    axes[0].set_ylabel("items placed (%)")
    axes[0].set_ylim(-5, 105)
    axes[0].legend()
    axes[0].set_title("success vs belt speed")
    axes[1].set_xlabel("belt speed (m/s)")
    axes[1].set_ylabel("mean cycle time (s)")
    axes[1].set_title("cycle time vs belt speed")
    axes[1].legend()
    for speed in (0.2, 0.4):
        rows = [r for r in table if r["sweep"] == "latency" and r["speed"] == speed]
        axes[2].plot(
            [r["latency"] for r in rows],
            [100 * r["success_rate"] for r in rows],
            "o-",
            label=f"{speed} m/s",
        )
    rows = [r for r in table if r["sweep"] == "noise"]
    twin = axes[2].twiny()
    twin.plot(
        [1000 * r["noise"] for r in rows],
        [100 * r["success_rate"] for r in rows],
        "s--",
        color="C3",
        label="noise (top axis, mm), 0.2 m/s",
    )
    twin.set_xlabel("camera noise (mm)")
    axes[2].set_xlabel("camera latency (s)")
    axes[2].set_ylabel("items placed (%)")
    axes[2].set_ylim(-5, 105)
    axes[2].set_title("success vs camera latency / noise", pad=28)
    handles = axes[2].get_legend_handles_labels()
    more = twin.get_legend_handles_labels()
    axes[2].legend(handles[0] + more[0], handles[1] + more[1], fontsize=8)
    figure.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--items", type=at_least_one, default=10)
    parser.add_argument("--seeds", type=at_least_one, default=1)
    parser.add_argument("--workers", type=at_least_one, default=os.cpu_count() or 1)
    parser.add_argument(
        "--out",
        type=Path,
        default=OUTPUTS / "conveyor",
        help="default: outputs/conveyor (the committed page: docs/results)",
    )
    args = parser.parse_args(argv)
    jobs = [
        {**case, "items": args.items, "seed": seed}
        for case in cases()
        for seed in range(args.seeds)
    ]
    start = time.perf_counter()
    rows = []
    with ProcessPoolExecutor(args.workers) as pool:
        for i, row in enumerate(pool.map(run_case, jobs), 1):
            rows.append(row)
            print(
                f"[{i}/{len(jobs)}] {row['sweep']} v={row['speed']} "
                f"lat={row['latency']} noise={row['noise']}: "
                f"{row['placed']}/{row['items']} placed, "
                f"cycle {row['cycle_time_mean']:.2f} s ({row['wall_time']:.0f} s wall)",
                flush=True,
            )
    wall = time.perf_counter() - start
    command = (
        "python benchmarks/conveyor.py"
        + (" " + " ".join(argv if argv is not None else sys.argv[1:])).rstrip()
    )
    write_report(rows, args.out, wall, command.strip())
    print(f"wrote {args.out / 'conveyor.md'} ({wall / 60:.1f} min)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
