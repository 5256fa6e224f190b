"""Fault sweeps: how the HJB controller degrades as each injected fault
(``scenario.faults``) grows, on a few seeded scenarios of the packaged
scenarios.yaml, on the kinematic plant (no command stage: the Table I
protocol) and on the dynamic plant (the command stage on, its default),
and for the command latency also on the kinematic plant with the stage.

    python benchmarks/faults.py [--seeds 2] [--duration 5] [--out docs/results]
        [--plants kinematic,kinematic_stage,dynamic] [--law hjb_reach|hjb]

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
from hjb_drake.benchmark.methods import make_method, method_error, methods_line
from hjb_drake.benchmark.options import at_least_one, positive_number
from hjb_drake.control.configs import HjbConfig, HjbReachConfig
from hjb_drake.output_files import OUTPUTS
from hjb_drake.resources import EPISODE_SCENARIOS
from hjb_drake.versions import provenance_line

SCENARIOS = ("regulation", "regulation_obstacle_clear_goal", "tracking_circle")
# The laws a sweep can run, by name: hjb_reach is the packaged scenarios'
# (the product's default), hjb the paper's law as written.
LAWS = {
    "hjb_reach": ("hjb_reach (the packaged scenarios' law)", HjbReachConfig),
    "hjb": ("the paper's law", HjbConfig),
}


def law_label(name: str) -> str:
    """How the page names the swept controller: LAWS's words for ours, else
    its display name, tag and origin."""
    if name in LAWS:
        return LAWS[name][0]
    return methods_line([make_method(name)]).removeprefix("Methods: ").rstrip(".")


# The plant configurations swept: the plant mode and whether the command
# stage is on (null: its default, on with the dynamic plant only), and
# whether every fault is swept or the command latency alone.
PLANTS = {
    "kinematic": ("kinematic", None, True),
    "kinematic_stage": ("kinematic", True, False),
    "dynamic": ("dynamic", None, True),
}
# Fault, its unit, the sizes swept, how a size sets the scenario's faults,
# and whether it is random.
SWEEPS = [
    (
        "command_latency_steps",
        "periods of 8 ms",
        [0, 1, 2, 3, 4, 8],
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


def run_one(
    name: str, apply, size: float, seed: int, duration: float, plant: str, law: str
) -> dict:
    scenario = load_scenario(EPISODE_SCENARIOS, name)
    scenario.controller = make_method(law).config
    mode, stage, _ = PLANTS[plant]
    scenario.plant.mode = mode
    scenario.command_stage.enabled = stage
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
        "final_sign_flips": float(result.final_sign_flips),
        "peak_velocity_ratio": result.peak_velocity_ratio,
    }


def degradation(rows: list[dict]) -> str:
    """The smallest size at which any scenario stops converging or its ANTC
    doubles over the fault-free run, as a sentence (`rows` of one plant)."""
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
    parser.add_argument(
        "--seeds", type=at_least_one, default=2, help="seeds of random faults"
    )
    parser.add_argument(
        "--duration", type=positive_number, default=5.0, help="simulated s"
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=OUTPUTS / "faults",
        help="default: outputs/faults (the committed page: docs/results)",
    )
    parser.add_argument(
        "--plants",
        default=",".join(PLANTS),
        help=f"comma-separated, of {', '.join(PLANTS)}",
    )
    parser.add_argument(
        "--law",
        "--methods",
        dest="law",
        default="hjb_reach",
        help="the controller swept, default gains (default: hjb_reach; any "
        "registered controller, see hjb-drake list-controllers, or "
        "module:attribute naming a ControllerSpec)",
    )
    args = parser.parse_args(argv)
    error = method_error([args.law], "--law")
    if error:
        parser.error(error)
    plants = args.plants.split(",")
    unknown = [p for p in plants if p not in PLANTS]
    if unknown:
        parser.error(f"--plants: unknown {unknown} (known: {', '.join(PLANTS)})")

    start = time.process_time()
    rows, runs = [], 0
    for plant in plants:
        every_fault = PLANTS[plant][2]
        for fault, unit, sizes, apply, random in SWEEPS:
            if not every_fault and fault != "command_latency_steps":
                continue
            for size in sizes:
                for name in SCENARIOS:
                    seeds = range(args.seeds) if (random and size > 0) else [0]
                    results = [
                        run_one(name, apply, size, s, args.duration, plant, args.law)
                        for s in seeds
                    ]
                    runs += len(results)
                    gc.collect()
                    row = {
                        "plant": plant,
                        "fault": fault,
                        "unit": unit,
                        "size": size,
                        "scenario": name,
                    }
                    for key in results[0]:
                        row[key] = float(np.nanmean([r[key] for r in results]))
                    rows.append(row)
                    print(
                        f"{plant} {fault}={size:g} {name}: converged "
                        f"{row['converged']:.2f} ANTC {row['antc']:.4g}",
                        file=sys.stderr,
                        flush=True,
                    )
    cpu = time.process_time() - start

    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "faults.csv", "w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    flags = f"--seeds {args.seeds} --duration {args.duration:g}"
    if plants != list(PLANTS):
        flags += f" --plants {','.join(plants)}"
    if args.law != "hjb_reach":
        flags += f" --law {args.law}"
    if args.out != OUTPUTS / "faults":
        flags += f" --out {args.out}"
    lines = [
        "# Fault sweeps",
        "",
        provenance_line(),
        "",
        (
            f"Generated by `python benchmarks/faults.py {flags}`: "
            f"{law_label(args.law)} (default gains, 125 Hz), "
            f"{len(SCENARIOS)} packaged scenarios ({', '.join(SCENARIOS)}), "
            f"{args.duration:g} s each, each fault swept alone; random faults "
            f"averaged over {args.seeds} seeds. {runs} runs, {cpu:.0f} s of CPU."
        ),
        "",
        (
            "Plants: `kinematic` is the Table I protocol's (ideal velocity "
            "tracking, no command stage: the law's command as it is); "
            "`dynamic` the servo-driven MultibodyPlant with the command stage "
            "on, its default (acceleration-limited at 1.4 rad/s², position-"
            "limit braking, the command latency estimated and predicted "
            "across; see docs/real-ur10.md); "
            "`kinematic_stage` the kinematic plant with the stage on, swept "
            "for the command latency only."
        ),
        "",
        (
            "Columns: the fraction of runs converged (RMS pose error below the "
            "threshold to the end), ANTC (paper V-D: regulation counts steps up "
            "to convergence, tracking all steps), the final RMS error, sign "
            "flips of the command over the last second (chatter or "
            "oscillation; 0 when settled), and the whole-arm minimum clearance "
            "(obstacle scenario only; negative = in contact). A stale target "
            "stops the arm 0.1 s into the freeze (MoveIt Servo's timeout) "
            "until the stream resumes (with the stage as a ramp at the "
            "acceleration limit, without it a step to zero); the regulation "
            "target is constant, so there the freeze only pauses the arm."
        ),
        "",
    ]
    latency = [r for r in rows if r["fault"] == "command_latency_steps"]
    if latency:
        lines += [
            "## Command latency at a glance",
            "",
            (
                "ANTC at 1, 2 and 3 periods of command latency over ANTC "
                "without latency (same plant, same scenario), and whether "
                "every one of those runs converged with no more sign flips "
                "of the command over the last second than without latency "
                "(the circle's joint velocities cross zero by themselves: "
                "more flips than that is oscillation or chatter)."
            ),
            "",
            (
                "| plant | scenario | ANTC at 0 | x at 1 | x at 2 | x at 3 | "
                "converged, no extra flips (1-3) |"
            ),
            "|---|---|---:|---:|---:|---:|---|",
        ]
        for plant in plants:
            for name in SCENARIOS:
                by_size = {
                    r["size"]: r
                    for r in latency
                    if r["plant"] == plant and r["scenario"] == name
                }
                if 0 not in by_size:
                    continue
                base = by_size[0]["antc"]
                ratios = [
                    f"{by_size[k]['antc'] / base:.2f}" if k in by_size else "–"
                    for k in (1, 2, 3)
                ]
                clean = all(
                    by_size[k]["converged"] == 1.0
                    and by_size[k]["final_sign_flips"] <= by_size[0]["final_sign_flips"]
                    for k in (1, 2, 3)
                    if k in by_size
                )
                lines.append(
                    f"| {plant} | {name} | {base:.4g} | {' | '.join(ratios)} | "
                    f"{'yes' if clean else 'no'} |"
                )
        lines.append("")
    for fault, unit, _, _, _ in SWEEPS:
        for plant in plants:
            fault_rows = [
                r for r in rows if r["fault"] == fault and r["plant"] == plant
            ]
            if not fault_rows:
                continue
            lines += [
                f"## {fault}" + (f" ({unit})" if unit else "") + f", {plant}",
                "",
                f"Where it degrades: {degradation(fault_rows)}.",
                "",
                (
                    "| size | scenario | converged | conv. time (s) | ANTC | "
                    "final RMS | flips | min clearance (cm) |"
                ),
                "|---:|---|---:|---:|---:|---:|---:|---:|",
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
                    f"{r['final_rms_error']:.2e} | {r['final_sign_flips']:.0f} | "
                    f"{clearance} |"
                )
            lines.append("")
    (args.out / "faults.md").write_text("\n".join(lines))
    print(f"wrote {args.out / 'faults.md'} ({runs} runs, {cpu:.0f} s CPU)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
