"""The behaviour reference: a fixed set of runs whose figures a refactoring
must reproduce.

    python benchmarks/reproduce.py record   # writes benchmarks/reference_set.json
    python benchmarks/reproduce.py check    # runs them again and compares

The set: the scenario table (the paper's three scenarios, both plant modes,
three gain settings: 18 runs); 60 Table I episodes (every method on every
case, default gains, the first two tasks of trial 0, and the HJB law's
trial 1); 20 avoidance episodes (hjb_avoid on the sphere, box, cylinder and
moving-sphere cases, first five tasks); both warehouse examples (items
placed, skipped and why, cycle times). ``check`` compares every float to a
relative tolerance (``--rtol``, 1e-9 by default) and every count and reason
exactly, and prints one line per difference; exit code 1 when any.

A figure that legitimately moves (a Python sum replaced by a Drake
primitive's) is re-recorded with ``record`` in the same change, with the
reason in its message; the check is there so that nothing moves unnoticed.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from hjb_drake.apps.episode import metrics
from hjb_drake.benchmark.cluster import Cluster, add_cluster_argument, run_with_cluster
from hjb_drake.benchmark.drivers.scenarios import (
    GAIN_CASES,
    TABLE_SCENARIOS,
    run_table_case,
)
from hjb_drake.benchmark.options import at_least_one
from hjb_drake.sim.configs import PLANT_MODES
from hjb_drake.versions import software_versions

DEFAULT_PATH = Path("benchmarks/reference_set.json")

# The scenario table's runs: (scenario, plant mode, gains preset, step fraction).
SCENARIO_RUNS = [
    (name, mode, preset, fraction)
    for name in TABLE_SCENARIOS
    for mode in PLANT_MODES
    for _, preset, fraction in GAIN_CASES
]
TABLE1_TASKS = 2
AVOIDANCE_CASES = (
    "regulation_obstacle",
    "regulation_obstacle_box",
    "regulation_obstacle_cylinder",
    "regulation_obstacle_moving",
)
AVOIDANCE_TASKS = 5
WAREHOUSE_RUNS = ("table_pick", "conveyor_pick")


def _scenario_records() -> dict:
    out = {}
    for name, mode, preset, fraction in SCENARIO_RUNS:
        result = run_table_case(name, mode, preset, fraction)
        label = "as_written" if fraction == 0.0 else "guarded"
        out[f"{name}/{mode}/{preset}/{label}"] = {
            "antc": result.antc,
            "converged": bool(result.converged),
            "convergence_time": result.convergence_time,
            "final_rms_error": float(metrics.rms_error(result.e[-1:])[0]),
            "steps": len(result.times),
        }
    return out


def _episode_records(methods, cases, tasks, trials, workers, cluster) -> dict:
    from hjb_drake.benchmark.episodes import Protocol
    from hjb_drake.benchmark.runner import make_jobs, run_jobs
    from hjb_drake.benchmark.tasks import SamplingConfig, generate_task_set
    from hjb_drake.geometry.arm_spheres import make_arm_spheres
    from hjb_drake.model.arm import make_kinematics_plant
    from hjb_drake.model.kinematics import ArmKinematics

    kinematics = ArmKinematics(make_kinematics_plant())
    task_set = generate_task_set(kinematics, make_arm_spheres(), SamplingConfig())
    protocol = Protocol(num_trials=max(max(t) for t in trials.values()) + 1)
    jobs = [
        job
        for job in make_jobs(methods, task_set, protocol, cases, max_tasks=tasks)
        if job.trial in trials.get(methods[job.method_index].name, (0,))
    ]
    summaries = run_jobs(
        methods,
        task_set,
        protocol,
        jobs,
        workers=workers,
        progress=False,
        cluster=cluster,
    )
    return {
        f"{s.method}/{s.case}/{s.task_id}/{s.trial}": {
            "antc": s.antc,
            "converged": bool(s.converged),
            "convergence_time": s.convergence_time,
            "final_rms_error": s.final_rms_error,
            "min_clearance": s.min_clearance,
            "collided": bool(s.collided),
        }
        for s in summaries
    }


def _table1_records(workers, cluster) -> dict:
    from hjb_drake.benchmark.methods import METHOD_NAMES, make_method
    from hjb_drake.benchmark.tasks import CASES

    methods = [make_method(name) for name in METHOD_NAMES]
    trials = {name: (0,) for name in METHOD_NAMES} | {"hjb": (0, 1)}
    return _episode_records(methods, CASES, TABLE1_TASKS, trials, workers, cluster)


def _avoidance_records(workers, cluster) -> dict:
    from hjb_drake.benchmark.episodes import Method
    from hjb_drake.control.configs import HjbAvoidConfig, HjbReachConfig

    methods = [
        Method("hjb_avoid", HjbAvoidConfig()),
        Method("hjb_reach", HjbReachConfig()),
    ]
    return _episode_records(
        methods,
        AVOIDANCE_CASES,
        AVOIDANCE_TASKS,
        {"hjb_avoid": (0,), "hjb_reach": (0,)},
        workers,
        cluster,
    )


def _warehouse_records() -> dict:
    from hjb_drake.apps.warehouse.run import run_warehouse
    from hjb_drake.apps.warehouse.scenario import load_warehouse_scenario
    from hjb_drake.resources import WAREHOUSE_SCENARIOS

    out = {}
    for name in WAREHOUSE_RUNS:
        result = run_warehouse(load_warehouse_scenario(WAREHOUSE_SCENARIOS, name))
        out[name] = {
            "placed": len(result.placed),
            "skipped": sorted(r.reason for r in result.skipped),
            "cycle_times": [float(t) for t in result.cycle_times],
            "min_clearance": result.min_clearance,
            "steps": len(result.times),
        }
    return out


def record_all(workers: int | None, cluster: Cluster | None = None) -> dict:
    """Runs the whole reference set (its episodes on `cluster` when given);
    returns it by group."""
    groups = {}
    for group, make in (
        ("scenarios", _scenario_records),
        ("table1", lambda: _table1_records(workers, cluster)),
        ("avoidance", lambda: _avoidance_records(workers, cluster)),
        ("warehouse", _warehouse_records),
    ):
        started = time.perf_counter()
        groups[group] = make()
        print(
            f"{group}: {len(groups[group])} runs in "
            f"{time.perf_counter() - started:.0f} s",
            flush=True,
        )
    return groups


def _same(a, b, rtol: float) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        a, b = float(a), float(b)
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        if math.isinf(a) or math.isinf(b):
            return a == b
        return abs(a - b) <= rtol * max(abs(a), abs(b)) or a == b
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y, rtol) for x, y in zip(a, b))
    return a == b


def differences(reference: dict, now: dict, rtol: float) -> list[str]:
    """One line per run or figure that differs."""
    lines = []
    for group, runs in reference.items():
        if group == "made_with":
            continue
        for key, figures in runs.items():
            current = now.get(group, {}).get(key)
            if current is None:
                lines.append(f"{group} {key}: missing")
                continue
            for field, value in figures.items():
                if not _same(value, current.get(field), rtol):
                    lines.append(
                        f"{group} {key} {field}: {value!r} -> {current.get(field)!r}"
                    )
        for key in sorted(set(now.get(group, {})) - set(runs)):
            lines.append(f"{group} {key}: not in the reference")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("action", choices=["record", "check"])
    parser.add_argument(
        "--reference",
        type=Path,
        default=DEFAULT_PATH,
        help=f"default {DEFAULT_PATH} (under the working directory)",
    )
    parser.add_argument("--rtol", type=float, default=1e-9)
    parser.add_argument(
        "--workers", type=at_least_one, help="default: the machine's cores"
    )
    add_cluster_argument(parser)
    args = parser.parse_args(argv)
    if args.action == "check" and not args.reference.is_file():
        print(f"error: {args.reference}: no reference (run `record` first)")
        return 2
    return run_with_cluster(args, lambda cluster: run(args, cluster))


def run(args, cluster: Cluster | None) -> int:
    """Records or checks the reference set (its episodes on `cluster`, None:
    the local process pool); returns the exit code."""
    now = record_all(args.workers, cluster)
    if args.action == "record":
        now["made_with"] = software_versions()
        args.reference.parent.mkdir(parents=True, exist_ok=True)
        temporary = args.reference.with_suffix(".partial")
        temporary.write_text(json.dumps(now, indent=1, sort_keys=True) + "\n")
        temporary.replace(args.reference)
        print(
            f"wrote {args.reference} ({sum(len(v) for v in now.values() if isinstance(v, dict))} runs)"
        )
        return 0
    reference = json.loads(args.reference.read_text())
    lines = differences(reference, now, args.rtol)
    print(
        f"reference made with {reference.get('made_with')}; now {software_versions()}"
    )
    for line in lines:
        print(line)
    total = sum(len(v) for k, v in reference.items() if k != "made_with")
    print(
        f"{total} reference runs: "
        + (
            f"{len(lines)} differences (rtol {args.rtol:g})"
            if lines
            else "all reproduced"
        )
    )
    return 1 if lines else 0


if __name__ == "__main__":
    sys.exit(main())
