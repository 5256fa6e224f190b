"""The obstacle-aware HJB law for one tick (``hjb_avoid_velocity``).

The command and its diagnostics (``AvoidCommand``), the goal fade
(``goal_fade``), and the law as named steps: the potential P and its
derivatives, the direction (with the escape term), the HJB feedback and
its guard, the moving-obstacle feed-forward and the approach-speed limit.
See ``hjb_drake.control.avoid`` for the design. Pure functions: numpy,
and the compiled kernels of ``cost_kernel`` and ``filters``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from hjb_drake.control.avoid.config import AvoidanceConfig
from hjb_drake.control.avoid.cost import ClearanceTerms, clearance_cost_and_gradient
from hjb_drake.control.avoid.cost_kernel import (
    goal_fade_terms,
    joint_limit_terms,
    potential,
)
from hjb_drake.control.avoid.escape import (
    EscapeMemory,
    escape_direction,
    escape_weight,
    local_minimum_indicators,
    next_memory,
)
from hjb_drake.control.avoid.feedforward import obstacle_feedforward
from hjb_drake.control.avoid.filters import approach_speed_scale, guarded_feedback

# The default parameters of hjb_avoid_velocity.
DEFAULT_CONFIG = AvoidanceConfig()
_FRESH_MEMORY = EscapeMemory()
# The guard is skipped only where T·c·‖Ĥ‖_F <= step_fraction·(1 − 1e-9).
_GUARD_BOUND_MARGIN = 1.0 - 1e-9


def _norm(v) -> float:
    """‖v‖ of a 1-D array, as ``np.linalg.norm`` computes it (sqrt(v·v))."""
    return math.sqrt(float(v.dot(v)))


class AvoidCommand(NamedTuple):
    """One step of ``hjb_avoid``: the command (before the joint-velocity
    saturation) and why (a named tuple: one is built at every tick)."""

    # u_fb + u_ff (n,): what to send, unsaturated.
    velocity: np.ndarray
    # The HJB feedback before the guard, uᵀRu = eᵀQe + C (n,).
    feedback_unguarded: np.ndarray
    # The feedback after the guard (n,), and its speed relative to the
    # unguarded one, sqrt(uᵀRu / (eᵀQe + C)), in [0, 1] (1: guard inactive).
    feedback: np.ndarray
    guard_scale: float
    # The factor the approach-speed limit put on the guarded feedback, in
    # [0, 1] (1: no pair approached too fast); included in `feedback`.
    approach_scale: float
    # The moving-obstacle feed-forward (n,).
    feedforward: np.ndarray
    # eᵀQe + C: the HJB right-hand side (uᵀRu of the unguarded feedback).
    magnitude_squared: float
    # P = ½eᵀQe + C, C = C_obs + C_lim, and the parts.
    value: float
    cost: float
    collision_cost: float
    joint_limit_cost: float
    # ∇P (n,), its pose part JᵀQe and its cost part ∇C.
    gradient: np.ndarray
    goal_gradient: np.ndarray
    cost_gradient: np.ndarray
    # Relative HJB residual of the feedback sent: (uᵀRu − (eᵀQe + C))/(eᵀQe + C).
    residual: float
    # Minimum arm-sphere clearance to the obstacles, m (inf: none).
    min_clearance: float
    # The moving obstacles' part of ∇C (n,), included in cost_gradient.
    moving_cost_gradient: np.ndarray
    # ∇ of the obstacles' cost without the goal fade (n,): the direction
    # of retreat from all of them.
    obstacle_cost_gradient: np.ndarray
    # The local-minimum logic's memory for the next tick (status inside).
    memory: EscapeMemory = EscapeMemory()

    @property
    def status(self) -> int:
        return self.memory.status


class GoalFade(NamedTuple):
    """The goal fade's scale s and its slope ds/dV at one pose error."""

    scale: float
    slope: float


def goal_fade(goal_error: float, Q, radius: float) -> GoalFade:
    """Returns the goal fade of the cost at ``V = eᵀQe``.

    ``s = V/(V + ε²)``, ``ds/dV = ε²/(V + ε²)²``, with ε² = radius²·mean of
    Q's position weights (so `radius` is the position error, m, at which
    s = ½). The law uses ``s·A + (1 − s)·Ψ`` for the static cost A (see
    ``hjb_drake.control.avoid``): far from the goal (V ≫ ε²) it is A; at the
    goal it is Ψ, zero unless the arm is inside an inflated obstacle, so P
    has its minimum exactly at a clear goal (∇(s·A) = O(‖e‖) there) and the arm
    comes to rest at a goal inside the influence zone of a static obstacle,
    instead of stopping short where the pull of ½eᵀQe balances ∇A. The
    price: within about `radius` of the goal the obstacles push less, so
    such a goal is approached with less warning. radius = 0 gives s = 1 (no
    fade).
    """
    return GoalFade(
        *goal_fade_terms(float(goal_error), np.asarray(Q, dtype=float), float(radius))
    )


class JointGoal(NamedTuple):
    """A joint-space goal in P (``hjb_reach``): ½e_qᵀQ_q e_q, e_q = q − q_goal,
    with q_goal a joint solution of the target pose, and the pose part of P
    weighted by `pose_weight`: P = ½β·eᵀQe + ½e_qᵀQ_q e_q + C."""

    # The joint configuration to reach (n,).
    q: np.ndarray
    # diag(Q_q) (n,), positive.
    weights: np.ndarray
    # β in [0, 1]: 1 keeps ½eᵀQe in P beside the joint goal, 0 leaves the
    # joint goal alone to steer (½eᵀQe then sets only the speed).
    pose_weight: float = 1.0


# ---------------------------------------------------------------------------
# The law's steps.


class PotentialTerms(NamedTuple):
    """P = ½eᵀQe + C at one tick, with the goal fade applied: its value,
    parts, gradient parts and the Hessian of C."""

    # eᵀQe.
    goal_error: float
    # P, C (obstacles + joint limits), the obstacles' part (faded) and the
    # joint limits' part.
    value: float
    cost: float
    collision_cost: float
    joint_limit_cost: float
    # ∇P's pose part JᵀQe (with the fade's pull) and cost part ∇C (n,).
    goal_gradient: np.ndarray
    cost_gradient: np.ndarray
    # The Gauss-Newton Hessian of C (n, n), for the guard.
    cost_hessian: np.ndarray
    # The clearance terms (rows for the feed-forward and the approach limit).
    clearance: ClearanceTerms


def potential_terms(
    J,
    e,
    Q,
    *,
    q,
    spheres,
    obstacles: Sequence,
    position_limits,
    config: AvoidanceConfig,
    t: float,
    joint_goal: JointGoal | None = None,
) -> PotentialTerms:
    """Returns P and its derivatives: C = s·A + (1 − s)·Ψ + C_moving + C_lim,
    with A the static obstacles' cost, Ψ their penetration term, s the goal
    fade (``goal_fade``); arguments as ``hjb_avoid_velocity``'s (arrays).
    With a `joint_goal`, P = ½β·eᵀQe + ½e_qᵀQ_q e_q + C: the pose part's
    gradient and Hessian are weighted by β, ½e_qᵀQ_q e_q's (Q_q e_q, Q_q)
    added, and ``goal_error`` (the HJB magnitude's state cost) is
    eᵀQe + e_qᵀQ_q e_q whatever β; the goal fade stays on eᵀQe alone."""
    terms = _potential_terms(
        J,
        e,
        Q,
        q=q,
        spheres=spheres,
        obstacles=obstacles,
        position_limits=position_limits,
        config=config,
        t=t,
    )
    if joint_goal is None:
        return terms
    e_q = np.asarray(q, dtype=float) - joint_goal.q
    weighted = joint_goal.weights * e_q
    joint_error = float(e_q @ weighted)
    goal_gradient = terms.goal_gradient + weighted
    cost_hessian = terms.cost_hessian + np.diag(joint_goal.weights)
    value = terms.value + 0.5 * joint_error
    released = 1.0 - joint_goal.pose_weight
    if released != 0.0:
        Qe = Q * e
        goal_gradient = goal_gradient - released * (J.T @ Qe)
        cost_hessian = cost_hessian - released * ((J.T * Q) @ J)
        value = value - 0.5 * released * float(e @ Qe)
    return terms._replace(
        goal_error=terms.goal_error + joint_error,
        value=value,
        goal_gradient=goal_gradient,
        cost_hessian=cost_hessian,
    )


def _potential_terms(
    J, e, Q, *, q, spheres, obstacles, position_limits, config, t
) -> PotentialTerms:
    n = J.shape[1]
    clearance = clearance_cost_and_gradient(
        # Both asked for only when needed (ArmSpheres.at defers them): the
        # centres if there is an obstacle, the Jacobians of the watched
        # spheres alone if some pair is watched.
        lambda: spheres.centers,
        spheres.radii,
        spheres.jacobians_of,
        obstacles,
        w=config.w,
        k=config.k,
        influence_distance=config.influence_distance,
        t=t,
        lookahead=config.feedforward_lookahead if config.obstacle_feedforward else 0.0,
        margin=config.clearance_margin,
        num_joints=n,
    )
    if position_limits is not None:
        limit_cost, limit_gradient, limit_hessian_diagonal = joint_limit_terms(
            np.asarray(q, dtype=float),
            np.asarray(position_limits[0], dtype=float),
            np.asarray(position_limits[1], dtype=float),
            float(config.joint_limit_w),
            float(config.joint_limit_k),
            float(config.joint_limit_margin),
        )
    else:
        limit_cost, limit_gradient, limit_hessian_diagonal = (
            0.0,
            np.zeros(n),
            np.zeros(n),
        )
    # The fade takes the static obstacles' cost A to their penetration term
    # Ψ: C = s·A + (1 − s)·Ψ + C_moving + C_lim. A moving obstacle keeps its
    # whole cost (it may come to the arm at rest at its goal), Ψ keeps a
    # sphere inside an inflated static obstacle from staying there, and the
    # joint limits keep theirs (a joint backs off a limit at the goal too).
    (
        goal_error,
        value,
        cost,
        collision_cost,
        goal_gradient,
        cost_gradient,
        cost_hessian,
    ) = potential(
        J,
        e,
        Q,
        float(config.goal_fade_radius),
        float(clearance.cost),
        clearance.gradient,
        clearance.hessian,
        float(clearance.moving_cost),
        clearance.moving_gradient,
        clearance.moving_hessian,
        float(clearance.penetration_cost),
        clearance.penetration_gradient,
        clearance.penetration_hessian,
        float(limit_cost),
        limit_gradient,
        limit_hessian_diagonal,
    )
    return PotentialTerms(
        goal_error=goal_error,
        value=value,
        cost=cost,
        collision_cost=collision_cost,
        joint_limit_cost=limit_cost,
        goal_gradient=goal_gradient,
        cost_gradient=cost_gradient,
        cost_hessian=cost_hessian,
        clearance=clearance,
    )


def steer(
    g_goal,
    g_cost,
    memory: EscapeMemory,
    config: AvoidanceConfig,
    *,
    value: float,
    in_zone: bool,
    error_norm: float,
    period: float | None,
    t: float,
) -> tuple[np.ndarray, EscapeMemory, np.ndarray | None, float]:
    """Returns the direction G of the feedback (in the R^{1/2}-scaled joint
    space), the memory after this tick's status update, and the escape side
    σ and weight w for the next memory (``side``, ``escape_weight``; set by
    the caller with the tick's other fields, in one update): from ĝ_V =
    `g_goal` and ĝ_C = `g_cost`, ``G = ĝ_P − w·β‖ĝ_V‖·σ`` with ĝ_P = ĝ_V +
    ĝ_C, σ the escape side and w the escape term's weight (0 unless
    escaping or fading out of an escape)."""
    g_total = g_goal + g_cost
    kappa, rho = local_minimum_indicators(g_goal, g_cost, config.feedback_threshold)
    memory = next_memory(
        memory,
        config,
        t=t,
        value=value,
        kappa=kappa,
        rho=rho,
        in_zone=in_zone,
        error_norm=error_norm,
    )
    weight = escape_weight(memory, period, config.escape_ramp_time)
    direction = g_total
    side = memory.side
    if weight > 0.0 and _norm(g_cost) > 0.0:
        side = escape_direction(
            g_goal,
            g_cost,
            memory.side,
            follow_rate=config.escape_side_follow_rate,
        )
        direction = g_total - weight * config.escape_gain * _norm(g_goal) * side
    return direction, memory, side, weight


def hjb_feedback(
    direction,
    magnitude: float,
    J,
    Q,
    R,
    cost_hessian,
    config: AvoidanceConfig,
    period: float | None,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Returns the HJB feedback ``u = −R^{-1/2}·G/‖G‖·sqrt(eᵀQe + C)``
    before and after the sampled-data guard (``guard_mode_scales``, on when
    `period` and ``config.step_fraction`` are set), and the guard's speed
    ratio; zero where ‖G‖ or the magnitude vanishes (no 0/0)."""
    guarded = period is not None and config.step_fraction is not None
    return guarded_feedback(
        np.asarray(direction, dtype=float),
        float(magnitude),
        J,
        Q,
        R,
        np.ascontiguousarray(cost_hessian, dtype=float),
        float(config.feedback_threshold),
        guarded,
        float(period) if guarded else 0.0,
        float(config.step_fraction) if guarded else 0.0,
        float(config.guard_floor),
        _GUARD_BOUND_MARGIN,
    )


def feedforward_term(
    clearance: ClearanceTerms, R, config: AvoidanceConfig
) -> np.ndarray:
    """Returns the moving-obstacle feed-forward u_ff (``obstacle_feedforward``;
    zero when off or with no watched pair)."""
    if (
        config.obstacle_feedforward
        and clearance.rows.shape[0]
        and (clearance.row_rates < 0.0).any()
    ):
        return obstacle_feedforward(
            clearance.rows,
            clearance.row_clearances,
            clearance.row_rates,
            R,
            config.influence_distance,
            config.feedforward_damping,
            config.feedforward_lookahead,
        )
    return np.zeros(R.size)


def limited_approach_scale(
    clearance: ClearanceTerms,
    feedback,
    u_ff,
    config: AvoidanceConfig,
    previous: float,
    period: float | None,
) -> float:
    """Returns the approach-speed limit's scale on the feedback
    (``approach_speed_scale``), rising from the `previous` tick's at most at
    1/``approach_release_time`` per second; 1 when the limit is off."""
    scale = 1.0
    if config.approach_speed_limit is not None and clearance.rows.shape[0]:
        scale = approach_speed_scale(
            clearance.rows,
            clearance.row_clearances,
            clearance.row_rates,
            feedback,
            u_ff,
            config.approach_speed_limit,
            config.influence_distance,
        )
    if (
        config.approach_speed_limit is not None
        and period is not None
        and config.approach_release_time > 0.0
    ):
        # Falls at once (safety), rises at most 1/release_time per second.
        scale = min(scale, previous + period / config.approach_release_time)
    return scale


# ---------------------------------------------------------------------------
# The law.


def hjb_avoid_velocity(
    J,
    e,
    Q,
    R,
    *,
    q,
    spheres,
    obstacles: Sequence,
    position_limits=None,
    config: AvoidanceConfig = DEFAULT_CONFIG,
    period: float | None = None,
    t: float = 0.0,
    memory: EscapeMemory | None = None,
    joint_goal: JointGoal | None = None,
) -> AvoidCommand:
    """Returns the obstacle-aware HJB command for one tick (no saturation).

    ``u_fb = −R^{-1/2}Φ·sqrt(eᵀQe + C)`` with Φ the unit direction of
    R^{-1/2}∇P (plus the escape term while escaping), scaled by the
    sampled-data guard when `period` is given; ``u = u_fb + u_ff`` (see
    ``hjb_drake.control.avoid``). At the goal with C = 0 (or wherever the
    direction vanishes) the feedback is zero: no 0/0.

    Args:
        J: end-effector Jacobian J_WE (6, n).
        e: pose error (6,).
        Q: diag(Q) (6,).
        R: diag(R) (n,).
        q: joint positions (n,), for the joint-limit cost.
        spheres: the arm spheres at q (``ArmSpheres.at(q)``, a ``SphereSet``:
            centers, radii and their Jacobians).
        obstacles: see ``cost.clearance_cost_and_gradient``.
        position_limits: (lower, upper) joint limits; None for no limit cost.
        config: the law's parameters.
        period: control period T, s; None turns the guard off.
        t: time, s (moving obstacles; the memory's times).
        memory: the local-minimum memory of the previous tick (None: fresh).
        joint_goal: a joint-space goal added to P (``potential_terms``):
            the ``hjb_reach`` law; None: ``hjb_avoid``.

    Returns:
        The command and its diagnostics, with the next tick's memory.
    """
    J = np.asarray(J, dtype=float)
    e = np.asarray(e, dtype=float)
    Q = np.asarray(Q, dtype=float)
    R = np.asarray(R, dtype=float)
    memory = _FRESH_MEMORY if memory is None else memory
    P = potential_terms(
        J,
        e,
        Q,
        q=q,
        spheres=spheres,
        obstacles=obstacles,
        position_limits=position_limits,
        config=config,
        t=t,
        joint_goal=joint_goal,
    )
    clearance = P.clearance
    magnitude_squared = max(P.goal_error + P.cost, 0.0)
    magnitude = math.sqrt(magnitude_squared)

    inverse_sqrt_R = 1.0 / np.sqrt(R)
    direction, memory, side, weight = steer(
        inverse_sqrt_R * P.goal_gradient,
        inverse_sqrt_R * P.cost_gradient,
        memory,
        config,
        value=P.value,
        in_zone=P.cost > 0.0,
        error_norm=_norm(e),
        period=period,
        t=t,
    )
    min_clearance = clearance.min_clearance
    feedback_unguarded, feedback, guard_scale = hjb_feedback(
        direction, magnitude, J, Q, R, P.cost_hessian, config, period
    )
    u_ff = feedforward_term(clearance, R, config)
    scale = limited_approach_scale(
        clearance, feedback, u_ff, config, memory.approach_scale, period
    )
    memory = memory._replace(
        side=side,
        escape_weight=weight,
        cost=P.cost,
        min_clearance=min_clearance,
        approach_scale=scale,
    )
    feedback = scale * feedback
    achieved = float(feedback @ (R * feedback))
    residual = (
        (achieved - magnitude_squared) / magnitude_squared
        if magnitude_squared > 0
        else 0.0
    )
    return AvoidCommand(
        velocity=feedback + u_ff,
        feedback_unguarded=feedback_unguarded,
        feedback=feedback,
        guard_scale=guard_scale,
        approach_scale=scale,
        feedforward=u_ff,
        magnitude_squared=magnitude_squared,
        value=P.value,
        cost=P.cost,
        collision_cost=P.collision_cost,
        joint_limit_cost=P.joint_limit_cost,
        gradient=P.goal_gradient + P.cost_gradient,
        goal_gradient=P.goal_gradient,
        cost_gradient=P.cost_gradient,
        residual=residual,
        min_clearance=min_clearance,
        moving_cost_gradient=clearance.moving_gradient,
        obstacle_cost_gradient=clearance.gradient,
        memory=memory,
    )
