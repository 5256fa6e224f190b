"""Which OMPL planner the hybrid should call: each planner on the states
where hjb_reach first stalls on a clutter task set, with the hybrid's own
check, goal choice and budget; found, validity checks, wall time and the
timed path's duration.

    python -m hjb_drake.benchmark.drivers.clutter_planners \
        docs/results/clutter_seed11 --workers 2

The stall state is hjb_reach's configuration at its first stall (the
episode's "stalled first at t = ..."), the goal the target's IK solution
the hybrid would plan to from there (``HybridReachController.
_goal_candidates``, starting from the solution nearest the start: the
law's first goal).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import csv
import re
import types
import warnings
from pathlib import Path

import numpy as np

from hjb_drake.benchmark.clutter_tasks import load_tasks, task_scenario
from hjb_drake.control.hybrid import PLANNERS

_STALL = re.compile(r"stalled first at t = ([0-9.]+) s")


def _compare(args) -> list[dict]:
    from hjb_drake.apps.episode.preflight import Preflight
    from hjb_drake.apps.episode.run import run_scenario
    from hjb_drake.control.configs import HjbReachConfig
    from hjb_drake.control.hybrid import GlobalPlannerConfig, plan_to
    from hjb_drake.control.reach import GoalMemory
    from hjb_drake.control.registry import ControllerContext, make_controller
    from hjb_drake.geometry.arm_spheres import make_arm_spheres
    from hjb_drake.model.arm import make_arm_model
    from hjb_drake.sim.configs import CollisionCostConfig

    task, t_stall = args
    scenario = task_scenario(task, HjbReachConfig())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = run_scenario(
            scenario,
            preflight=Preflight(
                q0=np.asarray(task.start_q),
                start_ik=None,
                target_ik=None,
                reachable=True,
            ),
        )
    q = result.q[int(np.searchsorted(result.times, t_stall))]
    X = np.asarray(task.target_pose)
    rows = []
    for algorithm in PLANNERS:
        config = GlobalPlannerConfig(algorithm=algorithm)
        context = ControllerContext(
            make_arm_model().kinematics(),
            scenario.obstacles,
            CollisionCostConfig(),
            make_arm_spheres,
        )
        controller = make_controller(HjbReachConfig(planner=config), context)
        first = controller.ik.nearest(X, np.asarray(task.start_q))
        goal = GoalMemory(X, first.q, first.branch)
        step = types.SimpleNamespace(X_r=X, q=q)
        t_effect = t_stall + config.latency
        candidates = controller._goal_candidates(step, goal, t_effect)
        q_goal, _, check = candidates[0]
        lower, upper = controller._position_limits
        planned = plan_to(
            q,
            q_goal,
            check,
            lower,
            upper,
            config=config,
            velocity_limits=controller._velocity_limits,
            acceleration=config.acceleration,
            period=controller.period,
            t=t_stall,
            reason="stall",
        )
        rows.append(
            {
                "task_id": task.task_id,
                "algorithm": algorithm,
                "found": planned.call.found,
                "checks": planned.call.checks,
                "wall_time": planned.call.wall_time,
                "duration": planned.path.duration if planned.path else float("nan"),
                "status": planned.call.status,
            }
        )
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="a clutter benchmark's --out")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    tasks = {t.task_id: t for t in load_tasks(args.results / "tasks.json")}
    jobs = []
    with open(args.results / "episodes.csv") as f:
        for row in csv.DictReader(f):
            match = _STALL.search(row["status"])
            if row["method"] == "hjb_reach" and match:
                jobs.append((tasks[row["task_id"]], float(match[1])))
    with concurrent.futures.ProcessPoolExecutor(max_workers=args.workers) as pool:
        rows = [r for rs in pool.map(_compare, jobs) for r in rs]
    lines = [
        f"# Planners on the first stalls of {args.results.name} ({len(jobs)} states)",
        "",
        (
            "| planner | found | median checks | median wall time (s) "
            "| max wall time (s) | median path duration (s) |"
        ),
        "|---|---|---|---|---|---|",
    ]
    for algorithm in PLANNERS:
        group = [r for r in rows if r["algorithm"] == algorithm]
        found = [r for r in group if r["found"]]
        lines.append(
            f"| {algorithm} | {len(found)}/{len(group)} "
            f"| {np.median([r['checks'] for r in group]):.0f} "
            f"| {np.median([r['wall_time'] for r in group]):.2f} "
            f"| {max(r['wall_time'] for r in group):.2f} "
            f"| {np.median([r['duration'] for r in found]) if found else float('nan'):.2f} |"
        )
    text = "\n".join(lines) + "\n"
    (args.results / "planners.md").write_text(text)
    with open(args.results / "planners.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
