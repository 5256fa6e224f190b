"""Fault sweeps: how the HJB controller degrades as each injected fault
(``scenario.faults``) grows, on a few seeded scenarios of
the packaged scenarios.yaml on the kinematic plant.

    python benchmarks/faults.py [--seeds 2] [--duration 5] [--out docs/results]

Run by hand; writes docs/results/faults.md and faults.csv. Each fault is
swept alone from zero (the baseline); random faults (encoder noise, jitter,
dropout) are run with each seed in ``--seeds`` and averaged.
"""

from __future__ import annotations

import argparse
import csv
import gc
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import load_scenario, validate_scenario
from hjb_drake.resources import EPISODE_SCENARIOS
from hjb_drake.versions import provenance_line

SCENARIOS = ("regulation", "regulation_obstacle_clear_goal", "tracking_circle")
# Fault, its unit, the sizes swept, how a size sets the scenario's faults,
# and whether it is random.
SWEEPS = [
    (
        "command_latency_steps",
        "periods of 8 ms",
        [0, 1, 2, 4, 8],
        lambda f, x: setattr(f, "command_latency_steps", int(x)),
        False,
    ),
    (
        "controller_jitter_std",
        "ms",
        [0, 1, 2, 4, 8],
        lambda f, x: setattr(f, "controller_jitter_std", x * 1e-3),
        True,
    ),
    (
        "command_dropout_probability",
        "",
        [0, 0.1, 0.3, 0.5, 0.8],
        lambda f, x: setattr(f, "command_dropout_probability", x),
        True,
    ),
    (
        "encoder_noise_std",
        "mrad",
        [0, 0.1, 0.3, 1, 3],
        lambda f, x: setattr(f, "encoder_noise_std", x * 1e-3),
        True,
    ),
    (
        "target_freeze_duration",
        "s, from t = 0.5 s, timeout 0.1 s",
        [0, 0.05, 0.2, 0.5, 1.0],
        lambda f, x: (
            setattr(f, "target_freeze_time", 0.5 if x > 0 else None),
            setattr(f, "target_freeze_duration", x),
        ),
        False,
    ),
    (
        "target_jump",
        "m along x, at t = 2 s",
        [0, 0.01, 0.05, 0.1, 0.2],
        lambda f, x: (
            setattr(f, "target_jump_time", 2.0 if x > 0 else None),
            setattr(f, "target_jump", [x, 0.0, 0.0]),
        ),
        False,
    ),
]


def run_one(name: str, apply, size: float, seed: int, duration: float) -> dict:
    scenario = load_scenario(EPISODE_SCENARIOS, name)
    scenario.plant.mode = "kinematic"
    scenario.duration = duration
    scenario.random_seed = seed
    apply(scenario.faults, size)
    validate_scenario(scenario)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = run_scenario(scenario)
    return {
        "converged": float(result.converged),
        "convergence_time": result.convergence_time,
        "antc": result.antc,
        "final_rms_error": result.final_rms_error,
        "min_clearance": result.min_clearance,
        "collided": float(result.collided),
    }


def degradation(rows: list[dict]) -> str:
    """The smallest size at which any scenario stops converging or its ANTC
    doubles over the fault-free run, as a sentence."""
    base = {r["scenario"]: r for r in rows if r["size"] == 0}
    for row in rows:
        if row["size"] == 0:
            continue
        b = base[row["scenario"]]
        if row["converged"] < b["converged"]:
            return f"convergence is lost first at {row['size']:g} ({row['scenario']})"
        if row["antc"] > 2 * b["antc"]:
            return f"ANTC doubles first at {row['size']:g} ({row['scenario']})"
    return "no degradation (convergence kept, ANTC within 2x) over the sweep"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=2, help="seeds of random faults")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated s")
    parser.add_argument("--out", type=Path, default=Path("docs/results"))
    args = parser.parse_args(argv)

    start = time.process_time()
    rows, runs = [], 0
    for fault, unit, sizes, apply, random in SWEEPS:
        for size in sizes:
            for name in SCENARIOS:
                seeds = range(args.seeds) if (random and size > 0) else [0]
                results = [run_one(name, apply, size, s, args.duration) for s in seeds]
                runs += len(results)
                gc.collect()
                row = {"fault": fault, "unit": unit, "size": size, "scenario": name}
                for key in results[0]:
                    row[key] = float(np.nanmean([r[key] for r in results]))
                rows.append(row)
                print(
                    f"{fault}={size:g} {name}: converged {row['converged']:.2f} "
                    f"ANTC {row['antc']:.4g}",
                    file=sys.stderr,
                    flush=True,
                )
    cpu = time.process_time() - start

    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "faults.csv", "w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    lines = [
        "# Fault sweeps",
        "",
        provenance_line(),
        "",
        (
            "Generated by `python benchmarks/faults.py "
            f"--seeds {args.seeds} --duration {args.duration:g}`: the HJB "
            "controller (paper law, default gains, 125 Hz) on the kinematic "
            f"plant, {len(SCENARIOS)} packaged scenarios "
            f"({', '.join(SCENARIOS)}), {args.duration:g} s each, each fault "
            f"swept alone; random faults averaged over {args.seeds} seeds. "
            f"{runs} runs, {cpu:.0f} s of CPU."
        ),
        "",
        (
            "Columns: the fraction of runs converged (RMS pose error below the "
            "threshold to the end), ANTC (paper V-D: regulation counts steps up "
            "to convergence, tracking all steps), the final RMS error, and the "
            "whole-arm minimum clearance (obstacle scenario only; negative = in "
            "contact). A stale target stops the arm 0.1 s into the freeze "
            "(MoveIt Servo's timeout) until the stream resumes; the regulation "
            "target is constant, so there the freeze only pauses the arm."
        ),
        "",
    ]
    for fault, unit, _, _, _ in SWEEPS:
        fault_rows = [r for r in rows if r["fault"] == fault]
        lines += [
            f"## {fault}" + (f" ({unit})" if unit else ""),
            "",
            f"Where it degrades: {degradation(fault_rows)}.",
            "",
            (
                "| size | scenario | converged | conv. time (s) | ANTC | final RMS "
                "| min clearance (cm) |"
            ),
            "|---:|---|---:|---:|---:|---:|---:|",
        ]
        for r in fault_rows:
            clearance = (
                f"{100 * r['min_clearance']:.2f}"
                if np.isfinite(r["min_clearance"])
                else "–"
            )
            lines.append(
                f"| {r['size']:g} | {r['scenario']} | {r['converged']:.2f} | "
                f"{r['convergence_time']:.2f} | {r['antc']:.4g} | "
                f"{r['final_rms_error']:.2e} | {clearance} |"
            )
        lines.append("")
    (args.out / "faults.md").write_text("\n".join(lines))
    print(f"wrote {args.out / 'faults.md'} ({runs} runs, {cpu:.0f} s CPU)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
