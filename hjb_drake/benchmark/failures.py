"""Why an episode did not converge, and which IK branches a task set asks
for: the explanations the benchmark pages list for ``hjb_reach``.

``explain_failure`` runs the episode again (deterministic: same seeds) and
reads the controller's own account of how it ended with the trajectory;
``branch_counts`` solves every regulation target in closed form
(``hjb_drake.model.analytic_ik``) from its start.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from hjb_drake.benchmark.episodes import Method, Protocol, run_episode_scenario
from hjb_drake.benchmark.tasks import TaskSet
from hjb_drake.model.analytic_ik import UrArmIk
from hjb_drake.model.kinematics import ArmKinematics

# A joint this close to a limit at the end (rad) is held by it.
_AT_LIMIT = 0.02
# The RMS error over the last second fell by more than this fraction: the
# arm was still closing when the episode ended.
_STILL_CLOSING = 0.05


def explain_failure(
    method: Method,
    case: str,
    task,
    task_index: int,
    trial: int,
    protocol: Protocol,
    limits: tuple[np.ndarray, np.ndarray],
) -> str:
    """One line on why episode (method, case, task, trial) did not converge:
    the target out of reach, a joint held at its limit, a stall at an
    obstacle (a local minimum the law could not leave), or too slow (still
    closing at the end), with the final RMS error. `limits`: the joint
    position limits (lower, upper)."""
    result = run_episode_scenario(method, case, task, task_index, trial, protocol)
    rms = result.rms_error
    end = f"final RMS {float(rms[-1]):.3g}"
    status = result.controller_status or ""
    if result.converged:
        return f"converges when run alone ({end})"
    if "no joint solution" in status:
        return f"target out of reach of every IK branch within the joint limits ({end})"
    lower, upper = limits
    q_end = result.q[-1]
    held = np.flatnonzero((q_end - lower < _AT_LIMIT) | (upper - q_end < _AT_LIMIT))
    if held.size:
        joints = ", ".join(str(int(j) + 1) for j in held)
        return f"joint-limit blocked: joint {joints} held at its limit ({end})"
    if "stalled" in status:
        switches = re.search(r"after (\d+) branch switch", status)
        tried = f" after {switches.group(1)} branch switch(es)" if switches else ""
        return f"obstacle local minimum: stalled{tried} ({end})"
    last_second = rms[result.times >= result.times[-1] - 1.0]
    if (
        last_second.size > 1
        and last_second[-1] < (1.0 - _STILL_CLOSING) * last_second[0]
    ):
        return f"too slow: still closing at {result.times[-1]:.0f} s ({end})"
    return f"stopped short ({end})" + (f"; {status}" if status else "")


@dataclass(frozen=True)
class BranchCounts:
    """IK branches of a task set's regulation tasks (closed form)."""

    tasks: int
    # Targets with no solution on the start's own branch within the limits.
    off_start_branch: int
    # Targets whose nearest solution (the one hjb_reach takes without
    # obstacles) is on another branch than the start's.
    nearest_on_other_branch: int
    # Targets with no solution at all within the limits.
    unreachable: int


def branch_counts(kinematics: ArmKinematics, task_set: TaskSet) -> BranchCounts:
    """How many regulation tasks need an IK branch change."""
    ik = UrArmIk.from_kinematics(kinematics)
    off, other, unreachable = 0, 0, 0
    for task in task_set.regulation:
        q0 = np.asarray(task.start_q)
        X = np.asarray(task.target_pose)
        start_branch = ik.branch(q0)
        if ik.solve(X, start_branch, q0) is None:
            off += 1
        nearest = ik.nearest(X, q0)
        if nearest is None:
            unreachable += 1
        elif nearest.branch != start_branch:
            other += 1
    return BranchCounts(len(task_set.regulation), off, other, unreachable)
