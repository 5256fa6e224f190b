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
from hjb_drake.control.avoid.feedforward import smoothstep
from hjb_drake.control.avoid.law import JointGoal
from hjb_drake.control.laws import damped_pseudoinverse, saturate_velocity
from hjb_drake.model.analytic_ik import Branch, UrArmIk

# A target that moves less than this per tick (m, and rad of rotation)
# moves continuously: its goal follows the previous goal's branch.
CONTINUOUS_TARGET_STEP = (0.05, 0.2)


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
    # Branches given up for this target: the arm stalled at an obstacle on
    # the way to their solution.
    excluded: tuple[Branch, ...] = ()
    # Times the goal moved to another branch after a stall.
    switches: int = 0
    # The goal before the last switch (n,) and the switch's time, s: the
    # goal the law pulls to moves from there to `q` over the switch ramp.
    origin: np.ndarray | None = None
    switched_at: float = -math.inf

    def pull(self, t: float, ramp_time: float) -> np.ndarray | None:
        """The joint goal the law pulls to at time `t`: `q`, or on the way
        to it from `origin` within `ramp_time` of a switch (a smoothstep,
        so the command stays continuous through a switch)."""
        if self.q is None or self.origin is None or ramp_time <= 0.0:
            return self.q
        x = (t - self.switched_at) / ramp_time
        if x >= 1.0:
            return self.q
        return self.origin + float(smoothstep(x)) * (self.q - self.origin)


class ReachMemory(NamedTuple):
    """``hjb_reach``'s memory: the escape logic's and the supervisor's."""

    escape: EscapeMemory = EscapeMemory()
    goal: GoalMemory = GoalMemory()
    # Whether a moving obstacle was inside the cost's reach at the last
    # tick: a stall then is the obstacle in the way for a while, not a
    # local minimum of the static scene, and no branch is given up for it
    # (measured: a switch taken then sent the arm 5 rad round, into the
    # crossing sphere).
    moving_nearby: bool = False
    # The hybrid's global-planner supervisor (``control.hybrid.PlanMemory``;
    # None for the law alone).
    plan: object = None

    def stalled_at_static_obstacle(self) -> bool:
        return self.escape.stalled and not self.moving_nearby


def _target_step(X_a, X_b) -> tuple[float, float]:
    """Position (m) and rotation (rad) between two poses (7,)."""
    position = math.sqrt(float(np.sum((X_a[:3] - X_b[:3]) ** 2)))
    dot = abs(float(X_a[3:] @ X_b[3:]))
    return position, 2.0 * math.acos(min(1.0, dot))


def _preferred(candidates, q, weights, clearance, clear_distance):
    """The candidate to take: nearest `q` (weighted squared distance) among
    those whose configuration keeps `clear_distance` from every obstacle
    (outside the cost's reach, so the arm can rest there); else nearest
    among those clear of contact; else the clearest."""
    if not candidates:
        return None
    w = np.ones(q.size) if weights is None else np.asarray(weights, dtype=float)

    def distance(c):
        return float(w @ (c.q - q) ** 2)

    if clearance is None:
        return min(candidates, key=distance)
    clearances = [clearance(c.q) for c in candidates]
    for threshold in (clear_distance, 0.0):
        tier = [c for c, d in zip(candidates, clearances) if d >= threshold]
        if tier:
            return min(tier, key=distance)
    return candidates[int(np.argmax(clearances))]


def choose_goal(
    ik: UrArmIk,
    X_r,
    q,
    memory: GoalMemory,
    weights=None,
    *,
    stalled: bool = False,
    t: float = 0.0,
    clearance=None,
    clear_distance: float = 0.0,
) -> GoalMemory:
    """Returns the supervisor's memory after this tick: the joint goal of
    target `X_r` (7,) for the arm at `q`.

    The goal is the solution nearest the previous goal when the target
    moved less than ``CONTINUOUS_TARGET_STEP`` since the previous tick
    (continuity), else nearest `q` (weighted by `weights`, e.g. R). A
    target that has not moved keeps its goal without solving again. When
    the law has `stalled` at an obstacle on the way to the goal, the goal's
    branch is given up for this target and the nearest solution on another
    branch taken (a different posture, a different way round); with every
    branch given up, the goal stays. With `clearance` (a function of a
    configuration: its minimum clearance to the obstacles, m), the
    solutions that keep `clear_distance` are preferred, then those not in
    contact (``_preferred``)."""
    X_r = np.asarray(X_r, dtype=float)
    q = np.asarray(q, dtype=float)
    previous = memory.target
    if previous is not None and np.array_equal(previous, X_r):
        if stalled and memory.q is not None:
            return _switch_branch(
                ik, X_r, q, memory, weights, t, clearance, clear_distance
            )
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
        candidate = _preferred(
            ik.candidates(X_r, memory.q), memory.q, weights, clearance, clear_distance
        )
    else:
        candidate = _preferred(
            ik.candidates(X_r, q), q, weights, clearance, clear_distance
        )
    if candidate is None:
        return GoalMemory(X_r.copy(), None, None, memory.reselections + 1)
    return GoalMemory(
        X_r.copy(), candidate.q, candidate.branch, memory.reselections + 1
    )


def _switch_branch(
    ik: UrArmIk, X_r, q, memory: GoalMemory, weights, t, clearance, clear_distance
) -> GoalMemory:
    excluded = memory.excluded + (memory.branch,)
    found = [c for c in ik.candidates(X_r, q) if c.branch not in excluded]
    if not found:
        return memory
    candidate = _preferred(found, q, weights, clearance, clear_distance)
    return memory._replace(
        q=candidate.q,
        branch=candidate.branch,
        excluded=excluded,
        switches=memory.switches + 1,
        origin=memory.q,
        switched_at=t,
    )


def fresh_escape(memory: EscapeMemory) -> EscapeMemory:
    """The escape memory for a new goal: the stall state machine reset, its
    counts and first times kept."""
    return EscapeMemory(
        escape_onsets=memory.escape_onsets,
        escape_ticks=memory.escape_ticks,
        stall_ticks=memory.stall_ticks,
        first_escape_time=memory.first_escape_time,
        first_stall_time=memory.first_stall_time,
        approach_scale=memory.approach_scale,
    )


class Braking(NamedTuple):
    """What the braking caps behind a command stage read (one tick)."""

    # q − q*: the joint error to the goal pulled to (n,).
    joint_error: np.ndarray
    # The stage's acceleration limit (rad/s², its smallest joint's).
    acceleration: float
    # diag(R) (n,), the metric of the retreats the caps leave alone
    # (``retreat``; the clearance and the gradients are the hjb_avoid
    # command's).
    R: np.ndarray


class ReachCommand(NamedTuple):
    """One tick of ``hjb_reach``, before the joint-velocity saturation."""

    # The hjb_avoid command with the joint goal (feedback, obstacle
    # feed-forward, diagnostics, next escape memory).
    avoid: AvoidCommand
    # The target's feed-forward J⁺Ẋ_r (n,).
    target_feedforward: np.ndarray
    # The proximity slow-down, in (0, 1] (``proximity_scale``), and the
    # feedback it leaves (``slowed_feedback``; the feedback itself at 1).
    proximity: float
    slowed_feedback: np.ndarray
    # Behind a command stage, what the braking caps read
    # (``braked_feedback``, ``obstacle_braked_feedback``); None without a
    # stage or a goal.
    braking: Braking | None = None

    def sent_feedback(self, scale: float) -> np.ndarray:
        """The feedback part of the command sent, at the saturation's
        scale s: s times the slowed feedback, then capped by the braking
        (an absolute speed: after the saturation, not scaled by it). The
        obstacle cap leaves the retreat from every obstacle alone, the
        goal's cap the retreat from moving ones (``retreat``): capping them
        held the arm at 0.17 rad/s in a crossing sphere's way (measured: 6
        cm inside it)."""
        feedback = scale * self.slowed_feedback
        braking = self.braking
        if braking is None:
            return feedback
        avoid = self.avoid
        away = retreat(feedback, avoid.obstacle_cost_gradient, braking.R)
        feedback = away + obstacle_braked_feedback(
            feedback - away, avoid.min_clearance, braking.acceleration
        )
        fleeing = retreat(feedback, avoid.moving_cost_gradient, braking.R)
        return fleeing + braked_feedback(
            feedback - fleeing, braking.joint_error, braking.acceleration
        )

    def velocity(self, velocity_limits) -> tuple[np.ndarray, float, np.ndarray]:
        """The command to send, the saturation's scale s and the feedback
        part of the command (``sent_feedback(s)``): the sum u_fb + u_ff +
        J⁺Ẋ_r scaled to the limits, with its feedback part then slowed and
        braked (after the saturation, so the slow-down is felt even when
        the feedback asks for more than the limits; the slow-down is linear
        in the feedback, so it commutes with the scale; the braking cap is
        a speed, so it comes last)."""
        avoid = self.avoid
        total = avoid.velocity + self.target_feedforward
        velocity, scale = saturate_velocity(total, velocity_limits)
        sent = self.sent_feedback(scale)
        if self.braking is not None:
            velocity = velocity - scale * avoid.feedback + sent
        elif self.slowed_feedback is not avoid.feedback:
            velocity = velocity - scale * (avoid.feedback - self.slowed_feedback)
        return velocity, scale, sent


def retreat(feedback, cost_gradient, R) -> np.ndarray:
    """The part of `feedback` that retreats from the obstacles of
    `cost_gradient` (their ∇C), in proportion to how hard they push: with
    z = R^{1/2}u and g = R^{-1/2}∇C, R^{-1/2}·min(z·g, 0)·g/(‖g‖² + g₀²)
    (g₀ = ``RETREAT_GRADIENT_SCALE``): the projection of z on −ĝ times
    w = ‖g‖²/(‖g‖² + g₀²). The weight keeps it continuous in g: on the
    unit ĝ alone it jumped wherever the gradient passed near zero and
    turned (a crossing sphere passing a link), up to 2 rad/s in one tick.
    Zero where the feedback does not retreat."""
    sqrt_R = np.sqrt(R)
    g = cost_gradient / sqrt_R
    along = float((sqrt_R * feedback) @ g)
    if not along < 0.0:
        return np.zeros_like(feedback)
    return (along / (float(g @ g) + RETREAT_GRADIENT_SCALE**2)) * g / sqrt_R


def slowed_feedback(feedback, cost_gradient, R, proximity: float) -> np.ndarray:
    """The feedback slowed by `proximity` except its retreat from moving
    obstacles (``retreat`` of `cost_gradient`, the moving obstacles' part
    of ∇C), ``u' = s·u + (1 − s)·retreat(u)``. Slowing that retreat would
    hold the arm in the way of an obstacle that comes at it (measured: a
    crossing sphere then came within 0.8 cm); a static obstacle does not
    chase, so skirting it is slowed whole.
    """
    if proximity >= 1.0:
        return feedback
    return proximity * feedback + (1.0 - proximity) * retreat(
        feedback, cost_gradient, R
    )


# ‖R^{-1/2}∇C‖ at which half a retreat is kept whole (``retreat``). Chosen
# on the avoidance benchmark's crossing sphere (seed 2024, no stage, the
# slow-down's retreat): the mean ANTC 49.4 with the unit projection; 43.8,
# 43.1 and 42.7 with 1, 3 and 10; converged and the closest clearance
# (2.0 cm) unchanged.
RETREAT_GRADIENT_SCALE = 3.0


# The braking cap keeps this fraction of the speed from which the
# acceleration limit stops the arm at the goal (room for the sampling and
# for the goal's own motion).
BRAKING_MARGIN = 0.7


def braked_feedback(feedback, joint_error, acceleration: float) -> np.ndarray:
    """The feedback capped at the speed from which `acceleration` (rad/s²,
    the command stage's smallest joint limit) stops the arm at the joint
    goal: ‖u_fb‖ <= m·sqrt(2·a·‖e_q‖), m = ``BRAKING_MARGIN`` (the
    direction kept). Behind a command stage, a velocity command that
    outruns this overshoots, the stage's ramp lags, and the loop
    oscillates (measured: the packaged circle on the dynamic plant at
    1.4 rad/s² swung to 0.5 m of error and never converged). Without a
    stage, no cap."""
    cap = BRAKING_MARGIN * math.sqrt(
        2.0 * acceleration * math.sqrt(float(joint_error @ joint_error))
    )
    return _at_most(feedback, cap)


def _at_most(feedback, cap: float) -> np.ndarray:
    """`feedback` scaled down to the speed `cap` (‖·‖, rad/s) when it is
    faster; `feedback` itself otherwise."""
    speed = math.sqrt(float(feedback @ feedback))
    if speed <= cap:
        return feedback
    return feedback * (cap / speed)


# The lever, m/rad, that turns the feedback's joint speed into the speed at
# which the arm can close on an obstacle, for the obstacle braking cap.
OBSTACLE_BRAKING_LEVER = 0.5
# The clearance, m, below which the cap stays that of this clearance (0.17
# rad/s at 1.4 rad/s²): from it the arm stops within 5 mm.
OBSTACLE_BRAKING_FLOOR = 0.01


def obstacle_braked_feedback(feedback, clearance: float, acceleration: float):
    """The feedback capped at m·sqrt(2·a·d / L) (the direction kept): the
    joint speed from which braking at `acceleration` (rad/s², the command
    stage's) stops an arm point moving at L = ``OBSTACLE_BRAKING_LEVER``
    m/rad times it within the `clearance` d (m) it has; m =
    ``BRAKING_MARGIN``. Behind a stage the arm keeps its speed while the law
    turns away from an obstacle; without this cap it ran up to 8.6 cm into
    Table I's midway sphere (46 of its 375 episodes with the stage; with
    the cap none, the closest 1.4 cm, and 82 % against 94 % converged
    within 10 s on trial 0: L = 0.3 m/rad gave 87 % but 0.2 cm). No
    obstacle (d infinite): no cap."""
    if not math.isfinite(clearance):
        return feedback
    # (Never below the speed of OBSTACLE_BRAKING_FLOOR: an arm in contact
    # must still be able to leave it; the approach-speed damper keeps its
    # approach at a creep there.)
    cap = BRAKING_MARGIN * math.sqrt(
        2.0
        * acceleration
        * max(clearance, OBSTACLE_BRAKING_FLOOR)
        / OBSTACLE_BRAKING_LEVER
    )
    return _at_most(feedback, cap)


def proximity_scale(
    min_clearance: float, influence_distance: float, margin: float, floor: float
) -> float:
    """Returns the speed scale near obstacles, in [floor, 1]: 1 outside the
    influence zone, falling smoothly (a smoothstep in the clearance, so
    the command has no jump) to `floor` at the inflated surface. Skirting
    an obstacle at full speed turns the command fast (the u̇ term of
    ANTC, and the jerk a real arm feels); this slows the feedback where
    the arm is close to something (floor = 1: off)."""
    if floor >= 1.0 or not min_clearance < influence_distance:
        return 1.0
    span = influence_distance - margin
    x = (min_clearance - margin) / span if span > 0.0 else 0.0
    return floor + (1.0 - floor) * float(smoothstep(x))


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
    switch_ramp_time: float = 0.0,
    proximity_floor: float = 1.0,
    proximity_distance: float = 0.2,
    braking_acceleration: float | None = None,
    position_limits=None,
    config: AvoidanceConfig,
    period: float | None = None,
    t: float = 0.0,
    escape: EscapeMemory | None = None,
    twist=None,
    singular_value_threshold: float = 0.05,
    max_damping: float = 0.05,
    joint_feedforward=None,
) -> ReachCommand:
    """Returns one tick of ``hjb_reach`` (``ReachCommand``): the
    ``hjb_avoid`` command with the joint goal of `goal` (diag Q_q =
    `joint_weights`) in P, the target feed-forward J⁺Ẋ_r (zeros without a
    `twist`) plus `joint_feedforward` (n,) when given (the velocity of a
    moving joint goal: a planned path's), and the proximity slow-down."""
    pull = goal.pull(t, switch_ramp_time)
    joint_goal = (
        None
        if pull is None
        else JointGoal(pull, np.asarray(joint_weights), pose_weight)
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
    slow = proximity_scale(
        command.min_clearance,
        proximity_distance,
        config.clearance_margin,
        proximity_floor,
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
    if joint_feedforward is not None:
        feedforward = feedforward + joint_feedforward
    slowed = slowed_feedback(command.feedback, command.moving_cost_gradient, R, slow)
    braking = None
    if braking_acceleration is not None and pull is not None:
        braking = Braking(q - pull, braking_acceleration, R)
    return ReachCommand(command, feedforward, slow, slowed, braking)
