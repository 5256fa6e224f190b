"""``hjb_reach``: the obstacle-aware HJB law with a joint-space goal from
closed-form IK, so that it reaches every pose the arm can reach. Pure numpy.

Why: the paper's law and ``hjb_avoid`` descend P = ½eᵀQe (+ C) in joint
space through the Jacobian, so (measured on the benchmark's tasks) they
crawl along near-singular directions, where the speed falls with the
singular value and the sampled-data guard caps the gain by the fastest
direction, and they stop at kinematic local minima (Jᵀe = 0 with e ≠ 0,
near the stretched elbow). A joint-space goal has neither: ½e_qᵀQ_q e_q
is a convex quadratic in q with one minimum, at a joint solution of the
target.

The law (``reach_velocity``): with q* a closed-form IK solution of the
target pose (``hjb_drake.model.analytic_ik``) and e_q = q − q*,

    P = ½eᵀQe + ½e_qᵀQ_q e_q + C(q)
    u = −R^{-1/2} Φ · sqrt(eᵀQe + e_qᵀQ_q e_q + C) + u_ff + J⁺Ẋ_r,
    Φ = R^{-1/2}∇P / ‖R^{-1/2}∇P‖,  ∇P = JᵀQe + Q_q e_q + ∇C,

i.e. ``hjb_avoid`` (its obstacle and joint-limit cost, guard, approach
limit, moving-obstacle feed-forward and escape) with the joint goal added to
P, plus the target's feed-forward for moving targets. The paper's HJB
identity holds with the joint term in the state cost: uᵀRu = eᵀQe +
e_qᵀQ_q e_q + C for the feedback before the guard and the saturation (the
law claims it for that running cost, not for the paper's eᵀQe + C_o).

Which solution (``choose_goal``, a supervisor that stays closed-form: at
most eight candidates per tick, no optimization): the joint solution
nearest the previous goal while the target moves continuously (so a moving
target is followed on one branch), nearest the arm when the target jumps
(the first tick, a new pick). With no joint solution (a pose out of reach,
or only reachable outside the joint limits) the joint term is off and the
law is ``hjb_avoid``: it gets as close as the task-space gradient takes it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hjb_drake.control.avoid import AvoidCommand, EscapeMemory, hjb_avoid_velocity
from hjb_drake.control.avoid.config import AvoidanceConfig
from hjb_drake.control.avoid.law import JointGoal
from hjb_drake.control.laws import damped_pseudoinverse
from hjb_drake.model.analytic_ik import Branch, UrArmIk

# A target that moves less than this per tick (m, and rad of rotation)
# moves continuously: its goal follows the previous goal's branch.
CONTINUOUS_TARGET_STEP = (0.05, 0.2)

# Why there is no joint goal.
GOAL_FOUND = 0
GOAL_UNREACHABLE = 1


class GoalMemory(NamedTuple):
    """The supervisor's memory: the target it solved and the goal chosen."""

    # The target pose the goal solves (7,), or None before the first tick.
    target: np.ndarray | None = None
    # The joint goal q* (n,), or None when the target has no solution.
    q: np.ndarray | None = None
    # The goal's IK branch (None without a goal).
    branch: Branch | None = None
    # Ticks at which the goal was re-chosen from the arm's configuration.
    reselections: int = 0


class ReachMemory(NamedTuple):
    """``hjb_reach``'s memory: the escape logic's and the supervisor's."""

    escape: EscapeMemory = EscapeMemory()
    goal: GoalMemory = GoalMemory()


def _target_step(X_a, X_b) -> tuple[float, float]:
    """Position (m) and rotation (rad) between two poses (7,)."""
    position = math.sqrt(float(np.sum((X_a[:3] - X_b[:3]) ** 2)))
    dot = abs(float(X_a[3:] @ X_b[3:]))
    return position, 2.0 * math.acos(min(1.0, dot))


def choose_goal(
    ik: UrArmIk, X_r, q, memory: GoalMemory, weights=None
) -> GoalMemory:
    """Returns the supervisor's memory after this tick: the joint goal of
    target `X_r` (7,) for the arm at `q`.

    The goal is the solution nearest the previous goal when the target
    moved less than ``CONTINUOUS_TARGET_STEP`` since the previous tick
    (continuity), else nearest `q` (weighted by `weights`, e.g. R). A
    target that has not moved keeps its goal without solving again."""
    X_r = np.asarray(X_r, dtype=float)
    q = np.asarray(q, dtype=float)
    previous = memory.target
    if previous is not None and np.array_equal(previous, X_r):
        return memory
    continuous = False
    if previous is not None and memory.q is not None:
        step = _target_step(previous, X_r)
        continuous = (
            step[0] < CONTINUOUS_TARGET_STEP[0] and step[1] < CONTINUOUS_TARGET_STEP[1]
        )
    if continuous:
        q_goal = ik.solve(X_r, memory.branch, memory.q)
        if q_goal is not None:
            return GoalMemory(X_r.copy(), q_goal, memory.branch, memory.reselections)
        # The branch lost the target (a singularity crossed): re-choose
        # nearest the previous goal, on any branch.
        candidate = ik.nearest(X_r, memory.q, weights)
    else:
        candidate = ik.nearest(X_r, q, weights)
    if candidate is None:
        return GoalMemory(X_r.copy(), None, None, memory.reselections + 1)
    return GoalMemory(
        X_r.copy(), candidate.q, candidate.branch, memory.reselections + 1
    )


def reach_velocity(
    J,
    e,
    Q,
    R,
    *,
    q,
    spheres,
    obstacles,
    joint_weights,
    goal: GoalMemory,
    pose_weight: float = 1.0,
    position_limits=None,
    config: AvoidanceConfig,
    period: float | None = None,
    t: float = 0.0,
    escape: EscapeMemory | None = None,
    twist=None,
    singular_value_threshold: float = 0.05,
    max_damping: float = 0.05,
) -> tuple[AvoidCommand, np.ndarray]:
    """Returns one tick of ``hjb_reach``: the ``hjb_avoid`` command with the
    joint goal of `goal` (diag Q_q = `joint_weights`) in P, and the target
    feed-forward J⁺Ẋ_r (zeros without a `twist`). The velocity to send,
    unsaturated, is ``command.velocity + feedforward``."""
    joint_goal = (
        None
        if goal.q is None
        else JointGoal(goal.q, np.asarray(joint_weights), pose_weight)
    )
    command = hjb_avoid_velocity(
        J,
        e,
        Q,
        R,
        q=q,
        spheres=spheres,
        obstacles=obstacles,
        position_limits=position_limits,
        config=config,
        period=period,
        t=t,
        memory=escape,
        joint_goal=joint_goal,
    )
    if twist is not None and twist.any():
        feedforward = (
            damped_pseudoinverse(
                J,
                singular_value_threshold=singular_value_threshold,
                max_damping=max_damping,
            )
            @ twist
        )
    else:
        feedforward = np.zeros(J.shape[1])
    return command, feedforward
