"""Obstacle-aware HJB regulation (``hjb_avoid``), as pure functions.

The paper's law (16) keeps the direction Jᵀe and lets the collision cost C_o
change only the speed, so an obstacle on the way is approached faster, not
avoided. ``hjb_avoid`` keeps the paper's closed-form magnitude and takes the
direction from a potential instead::

    P(q) = ½ eᵀQe + C(q),       C = C_obs + C_lim
    ∇P   = JᵀQe + ∇C
    Φ    = R^{-1/2}∇P / ‖R^{-1/2}∇P‖                       (unit)
    u    = −R^{-1/2} Φ · sqrt(eᵀQe + C)

e is the pose error (6,) [m ; rotation vector, rad], J the geometric
Jacobian J_WE (6, n), Q (6,) and R (n,) diagonal weights, and
``ĝ = R^{-1/2} g`` for a joint-space gradient g, so that
``uᵀRu = ‖R^{1/2}u‖²``.

The rooms:

* ``cost``: C. *C_obs*, the whole-arm cost, is the paper's exponential on
  the clearance d of every (arm sphere b, obstacle o) pair, with a compact
  support of width d_inf (the influence distance)::

      φ(d) = w·exp(−k d)·(1 − d/d_inf)²    for 0 < d < d_inf
      φ(d) = 0                             for d ≥ d_inf
      φ(d) = w + φ'(0)·d                   for d ≤ 0 (finite, still pushing)

  φ is C¹, decreasing and convex; ``C_obs = Σ φ(d_bo)`` and
  ``∇C_obs = Σ φ'(d_bo) J_bᵀ n_bo`` (n_bo the obstacle's unit normal at the
  sphere centre, J_b the centre's translational Jacobian). *C_lim* is the
  same form on each joint's distance to its limits (width: the joint-limit
  margin). ∇(½eᵀQe) is taken as ``JᵀQe`` (exact for the translational part,
  first order for the rotation vector). The distances are
  ``hjb_drake.geometry.shapes``'.
* ``filters``: the sampled-data guard and the approach-speed limit.
* ``feedforward``: the moving-obstacle feed-forward.
* ``escape``: local minima (detection, the escape side, the status).
* ``config``: ``AvoidanceConfig``, the parameters.
* ``law``: ``hjb_avoid_velocity``, one tick of the law, in named steps.

The two invariants (before the guard and the saturation):

* HJB magnitude: ``uᵀRu = (eᵀQe + C)·‖Φ‖² = eᵀQe + C`` exactly, Φ being a
  unit vector: the paper's HJB equation (10) holds with the whole-arm cost
  in place of C_o.
* Descent: ``dP/dt = ∇Pᵀu = −sqrt(eᵀQe + C)·‖R^{-1/2}∇P‖ ≤ 0``, with
  equality only where ∇P = 0 or eᵀQe + C = 0 (static obstacles; the ½eᵀQe
  part to first order, as its gradient is).

What is added around it:

* Sampled-data guard (``filters.guard_mode_scales``). The loop gain
  ``c = sqrt(eᵀQe + C)/‖R^{-1/2}∇P‖`` grows without bound where ∇P → 0 (the
  goal, a local minimum). With Ĥ = R^{-1/2} H R^{-1/2}, H the Gauss-Newton
  Hessian of P (``JᵀQJ + Σ φ''(d) ∇d∇dᵀ`` plus the joint-limit terms), one
  period T of the held command maps ``ĝ ↦ (I − T c Ĥ)ĝ``; each eigenmode i
  of Ĥ is scaled by ``min(1, f/(T c λ'_i))``, f = ``step_fraction``,
  ``λ'_i = max(λ_i, guard_floor·λ_max)``, so no mode of P is overshot in one
  period. ``guard_floor = 1`` is one scale for all modes (the idea of
  ``laws.sampled_data_scale`` for this law); the default 0.1 lets the arm
  slide along an obstacle (a soft mode) faster than it moves into it (the
  stiff φ'' mode), with a margin for the curvature the Gauss-Newton model
  leaves out. The filter is symmetric positive semi-definite, so
  dP/dt = −c ĝᵀSĝ ≤ 0 still; near a minimum of P it becomes a short
  gradient step and the arm comes to rest smoothly (no 0/0, no chatter).
* Moving obstacles (``feedforward``): an obstacle may carry a constant
  ``velocity`` v, its centre at c(t) = c0 + v·t, so ``∂d/∂t = −nᵀv``. Where
  the obstacle's own motion closes a pair (a = −∂d/∂t > 0), a feed-forward
  u_ff (like the tracking law's J⁺Ẋ_r) is added: the R-weighted least-norm,
  damped solution of ``∂d_b/∂q · u_ff = α_b a_b``, α_b rising smoothly from
  0 to 1 as the pair comes within ``d_inf + τ·a`` to ``d_inf/2 + τ·a``
  (τ = ``feedforward_lookahead``): the law does not wait for the obstacle
  to enter the influence zone. Then ``dP/dt = ∇Pᵀu_fb + (∇Cᵀu_ff +
  ∂C/∂t)``, the bracket vanishing to first order for the pairs fully
  compensated. Limitation: it cancels the approach, it does not plan a way
  out: an obstacle coming head-on, fast, makes the arm back away along its
  path until the velocity limits let it catch up (then the feedback, which
  also steers sideways, is what avoids it).
* Local minima (``escape``): where ĝ_V = R^{-1/2}JᵀQe and ĝ_C = R^{-1/2}∇C
  cancel (an obstacle squarely between start and goal), ∇P vanishes with
  e ≠ 0. Indicators: the opposition cosine
  ``κ = −ĝ_V·ĝ_C/(‖ĝ_V‖‖ĝ_C‖)`` (1: the goal pulls straight into the
  obstacle) and the stall ratio ``ρ = ‖ĝ_P‖/‖ĝ_V‖`` (0 at a stationary
  point). A stall is declared inside the influence zone (C > 0), with
  ‖e‖ > ``escape_min_error``, when κ > cos(escape_on_angle) and either
  ρ < ``stall_ratio`` or P fell by less than ``progress_fraction`` over the
  last ``progress_window`` ticks, for ``stall_persistence`` ticks in a row.
  It is released (hysteresis) when κ < cos(escape_off_angle) or the arm
  leaves the zone. While escaping, a tangential term is added::

      G = ĝ_P − β‖ĝ_V‖·σ,   Φ = G/‖G‖,   u = −R^{-1/2}Φ·sqrt(eᵀQe + C)

  σ unit and orthogonal to ĝ_C: ``σ = −t/‖t‖``, ``t = ĝ_V − (ĝ_V·n)n``,
  ``n = ĝ_C/‖ĝ_C‖`` (motion along σ lowers ½eᵀQe at constant C to first
  order). Where t vanishes or turns against the side already chosen, the
  previous σ, re-projected, is kept: the side is chosen once per visit of
  the influence zone and does not flip-flop. uᵀRu = eᵀQe + C still holds
  exactly; before the guard, dP/dt ≤ 0 holds while σ is the projected goal
  gradient (ĝ_Pᵀσ = ĝ_Vᵀσ = −‖t‖), and P may rise while σ is held against
  it (leaving a true local minimum needs that). An escape that lets P
  exceed ``(1 + escape_max_rise)`` times its value at the stall is given
  up, and after ``escape_max_attempts`` escapes that got nowhere (the
  stall found again, P no lower) the next stall in the same visit of the
  zone is reported and not escaped.
  ``EscapeMemory.status`` (the controller's ``avoidance_status[0]``) is 0
  (free), 1 (escaping) or 2 (stalled: a local minimum detected and not
  being escaped, because escape is off or was given up). The escape term
  fades in and out over ``escape_ramp_time`` and its side follows the
  projected goal gradient only gradually (``escape_side_follow_rate``):
  switched at once, or re-chosen each tick, either made the command jump
  between the velocity limits (measured: a period-2 reversal at the stall,
  ANTC 26 505 on one task).
* A clearance margin (``clearance_margin``, default 1 cm): the cost sees
  every obstacle inflated by it (φ(d − margin)); the clearances reported
  stay the true ones.
* A goal fade (``goal_fade_radius`` r, default 3 cm; ``law.goal_fade``):
  with ``s = V/(V + ε²)``, V = eᵀQe, ε² = r²·Q_position, the static
  obstacles' cost A becomes ``s·A + (1 − s)·Ψ``, Ψ = Σ κ·min(d − margin, 0)²,
  zero unless a sphere is inside an inflated obstacle
  (``cost.penetration_stiffness``). s = 1 far from the goal and 0 at it, so
  P's minimum is the goal itself even within d_inf of an obstacle (the
  gradient gains (A − Ψ)·(ds/dV)·2JᵀQe along the goal pull), while Ψ still
  pushes the arm out of an inflated obstacle at the goal. A moving obstacle
  keeps its whole cost (it may come to the arm at rest), and so does the
  joint-limit cost (a goal inside a limit's margin is not reached exactly).
  Both invariants hold with this C.
* An approach-speed limit (``approach_speed_limit`` ξ, default 1 m/s;
  ``filters.approach_speed_scale``): a velocity damper scales the feedback,
  never its direction, so that no arm sphere closes its (inflated) gap
  faster than ξ·d/d_inf. The scale falls at once and rises back at most at
  1/``approach_release_time`` per second: the arm slows down before an
  obstacle, turns, and speeds up again smoothly. On the benchmark's
  midway-obstacle tasks (docs/results/avoidance.md) the ANTC, which a sharp
  turn at full speed inflates, is about twice the obstacle-free value
  without the limit and within 16 % of it with it. uᵀRu ≤ eᵀQe + C and
  dP/dt ≤ 0 hold with the scale.

What it cannot do: the rest point is the minimum of P. Without the goal
fade, a goal whose configuration lies within d_inf of an obstacle is not
reached exactly; with it, such a goal is reached when its configuration
keeps the margin. A goal closer than the margin to an obstacle (or in
contact, as the ``regulation_obstacle`` scenario's, in every IK branch), or
within a joint limit's margin, is not: the arm stops short, at rest, and
(in contact) reports a stall. A true local minimum (the arm wrapped against
an obstacle the goal is behind) may still hold the arm: the escape is
tried, and given up with status 2 if P rises too far or the same stall
keeps coming back.
"""

from hjb_drake.control.avoid.config import AvoidanceConfig
from hjb_drake.control.avoid.escape import (
    STATUS_ESCAPING,
    STATUS_FREE,
    STATUS_STALLED,
    EscapeMemory,
)
from hjb_drake.control.avoid.law import AvoidCommand, hjb_avoid_velocity

__all__ = [
    "STATUS_ESCAPING",
    "STATUS_FREE",
    "STATUS_STALLED",
    "AvoidCommand",
    "AvoidanceConfig",
    "EscapeMemory",
    "hjb_avoid_velocity",
]
