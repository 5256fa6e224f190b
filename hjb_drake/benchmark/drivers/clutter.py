"""The clutter benchmark: reaching among obstacles on tasks sampled unlike
the paper's (``benchmark.clutter_tasks``), per method: converged, contacts
with obstacles and with the arm itself, the closest clearance, ANTC against
the same tasks without obstacles, and the hybrid's planner calls.

    python benchmarks/clutter.py --seed 11 --per-kind 10 --workers 2 \
        --methods hjb_reach hjb_hybrid --out docs/results/clutter_seed11
"""

from __future__ import annotations

import argparse
import concurrent.futures
import csv
import re
import sys
import time
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from hjb_drake.benchmark.clutter_tasks import (
    KINDS,
    ClutterSampling,
    ClutterTask,
    sample_clutter_tasks,
    save_tasks,
    task_scenario,
)

# Every this many control steps of an episode, the arm's clearance to
# itself is measured (Drake's geometry; 0.4 ms a query).
SELF_CONTACT_STRIDE = 3


def method_config(name: str):
    """The scenario controller of a method name."""
    from hjb_drake.control.configs import HjbReachConfig

    if name in ("hjb_reach", "hjb_reach_free"):
        return HjbReachConfig()
    if name == "hjb_hybrid":
        from hjb_drake.control.hybrid import GlobalPlannerConfig

        return HjbReachConfig(planner=GlobalPlannerConfig())
    raise ValueError(f"unknown method {name!r}")


@dataclass
class ClutterRow:
    method: str
    task_id: str
    kind: str
    converged: bool
    convergence_time: float
    antc: float
    min_clearance: float
    obstacle_contact: bool
    self_clearance: float
    self_contact: bool
    final_rms_error: float
    planner_calls: int
    planner_successes: int
    planning_time: float
    wall_time: float
    status: str


_PLANNER = re.compile(
    r"planner: (\d+) call\(s\), (\d+) path\(s\) found, ([0-9.]+) s planning"
)


def run_task(method: str, task: ClutterTask, duration: float) -> ClutterRow:
    from hjb_drake.apps.episode.preflight import Preflight
    from hjb_drake.apps.episode.run import run_scenario
    from hjb_drake.geometry.self_contact import self_contact_checker

    scenario = task_scenario(task, method_config(method), duration=duration)
    if method.endswith("_free"):
        scenario.obstacles = []
    preflight = Preflight(
        q0=np.asarray(task.start_q), start_ik=None, target_ik=None, reachable=True
    )
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = run_scenario(scenario, preflight=preflight, stop_when_settled=0.5)
    wall = time.perf_counter() - start
    checker = self_contact_checker()
    self_clearance = checker.path_clearance(result.q[::SELF_CONTACT_STRIDE])
    status = result.controller_status or ""
    match = _PLANNER.search(status)
    calls, found, planning = (
        (int(match[1]), int(match[2]), float(match[3])) if match else (0, 0, 0.0)
    )
    return ClutterRow(
        method=method,
        task_id=task.task_id,
        kind=task.kind,
        converged=bool(result.converged),
        convergence_time=float(result.convergence_time),
        antc=float(result.antc),
        min_clearance=float(result.min_clearance),
        obstacle_contact=bool(result.collided),
        self_clearance=self_clearance,
        self_contact=self_clearance < 0.0,
        final_rms_error=float(result.final_rms_error),
        planner_calls=calls,
        planner_successes=found,
        planning_time=planning,
        wall_time=wall,
        status=status,
    )


def _run(args) -> ClutterRow:
    return run_task(*args)


def summary_table(rows: list[ClutterRow]) -> list[str]:
    """Markdown: kind × method -> converged, contacts, clearance, ANTC ratio
    (to the same tasks' obstacle-free ANTC, over the tasks both converged),
    planner calls and time."""
    free = {r.task_id: r for r in rows if r.method == "hjb_reach_free"}
    lines = [
        (
            "| set | method | converged | obstacle contacts | self contacts "
            "| min clearance (cm) | min self clearance (cm) | ANTC / free ANTC "
            "| planner calls (found) | planning time (s) |"
        ),
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    methods = list(dict.fromkeys(r.method for r in rows))
    for kind in KINDS:
        for method in methods:
            group = [r for r in rows if r.kind == kind and r.method == method]
            if not group:
                continue
            ratios = [
                r.antc / free[r.task_id].antc
                for r in group
                if r.converged
                and r.task_id in free
                and free[r.task_id].converged
                and free[r.task_id].antc > 0
            ]
            clearance = min(r.min_clearance for r in group)
            lines.append(
                f"| {kind} | {method} | {sum(r.converged for r in group)}/{len(group)}"
                f" ({100 * np.mean([r.converged for r in group]):.0f} %)"
                f" | {sum(r.obstacle_contact for r in group)}"
                f" | {sum(r.self_contact for r in group)}"
                f" | {100 * clearance:.1f}"
                f" | {100 * min(r.self_clearance for r in group):.1f}"
                f" | {np.median(ratios) if ratios else float('nan'):.2f} (median of "
                f"{len(ratios)}; max {max(ratios) if ratios else float('nan'):.2f})"
                f" | {sum(r.planner_calls for r in group)}"
                f" ({sum(r.planner_successes for r in group)})"
                f" | {sum(r.planning_time for r in group):.2f} |"
            )
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=11)
    parser.add_argument("--per-kind", type=int, default=10)
    parser.add_argument("--kinds", nargs="+", default=list(KINDS))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument(
        "--methods", nargs="+", default=["hjb_reach_free", "hjb_reach", "hjb_hybrid"]
    )
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    counts = {kind: args.per_kind for kind in args.kinds}
    tasks = sample_clutter_tasks(ClutterSampling(seed=args.seed), counts)
    args.out.mkdir(parents=True, exist_ok=True)
    save_tasks(tasks, args.out / "tasks.json")
    jobs = [(m, t, args.duration) for m in args.methods for t in tasks]
    start = time.perf_counter()
    with concurrent.futures.ProcessPoolExecutor(max_workers=args.workers) as pool:
        rows = list(pool.map(_run, jobs))
    elapsed = time.perf_counter() - start
    with open(args.out / "episodes.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(asdict(rows[0])))
        writer.writeheader()
        for row in rows:
            writer.writerow(asdict(row))
    command = "python benchmarks/clutter.py " + " ".join(argv or sys.argv[1:])
    lines = [
        f"# Clutter benchmark, seed {args.seed}",
        "",
        (
            f"`{command}` ({len(jobs)} episodes, {elapsed:.0f} s on "
            f"{args.workers} worker(s))."
        ),
        "",
        *summary_table(rows),
        "",
        "Failures (not converged, or any contact):",
        "",
    ]
    for r in rows:
        if not r.converged or r.obstacle_contact or r.self_contact:
            lines.append(
                f"- {r.method} {r.task_id}: rms {r.final_rms_error:.3g}, "
                f"clearance {100 * r.min_clearance:.1f} cm, self "
                f"{100 * r.self_clearance:.1f} cm: {r.status}"
            )
    (args.out / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
