"""Obstacle-aware HJB regulation (``hjb_avoid``), as pure numpy functions.

The paper's law (16) keeps the direction Jᵀe and lets the collision cost C_o
change only the speed, so an obstacle on the way is approached faster, not
avoided. ``hjb_avoid`` keeps the paper's closed-form magnitude and takes the
direction from a potential instead::

    P(q) = ½ eᵀQe + C(q),       C = C_obs + C_lim
    ∇P   = JᵀQe + ∇C
    Φ    = R^{-1/2}∇P / ‖R^{-1/2}∇P‖                       (unit)
    u    = −R^{-1/2} Φ · sqrt(eᵀQe + C)

Notation: e the pose error (6,) [m ; rotation vector, rad]; J the geometric
Jacobian J_WE (6, n); Q (6,) and R (n,) diagonal weights; ``ĝ = R^{-1/2} g``
for a joint-space gradient g, so that ``uᵀRu = ‖R^{1/2}u‖²``.

*C_obs* is the whole-arm collision cost: the paper's exponential, applied to
the clearance d of every (arm sphere b, obstacle o) pair and given a compact
support of width d_inf (the influence distance)::

    φ(d) = w·exp(−k d)·(1 − d/d_inf)²    for 0 < d < d_inf
    φ(d) = 0                             for d ≥ d_inf
    φ(d) = w + φ'(0)·d                   for d ≤ 0 (a linear floor: finite,
                                         and still pushing out, inside)

φ is C¹ (φ(d_inf) = φ'(d_inf) = 0, and the floor continues φ with its slope
at 0), decreasing and convex. ``C_obs = Σ_b Σ_o φ(d_bo)`` and, with
``n_bo`` the unit normal of obstacle o at the point of arm sphere b nearest
to it (the gradient of d with respect to the sphere centre) and J_b the
translational Jacobian of the centre, ``∂d_bo/∂q = n_boᵀ J_b``, so
``∇C_obs = Σ φ'(d_bo) J_bᵀ n_bo``. *C_lim* is the same compact-support form
applied to each joint's distance to its lower and upper position limits
(width = the joint-limit margin). ∇(½eᵀQe) is taken as ``JᵀQe``: the
standard first-order gradient (exact for the translational part; for the
rotation-vector part it is the gradient to first order in the error).

Why the two invariants hold (before the guard and the saturation):

* HJB magnitude: ``uᵀRu = sqrt(·)² ΦᵀR^{-1/2}RR^{-1/2}Φ = (eᵀQe + C)·‖Φ‖²
  = eᵀQe + C`` exactly, since Φ is a unit vector: the HJB equation (10) of
  the paper holds with the whole-arm cost in place of C_o.
* Descent: ``dP/dt = ∇Pᵀu = −sqrt(eᵀQe + C)·(R^{-1/2}∇P)ᵀΦ
  = −sqrt(eᵀQe + C)·‖R^{-1/2}∇P‖ ≤ 0``, with equality only where ∇P = 0
  or eᵀQe + C = 0 (static obstacles; the ½eᵀQe part to first order, as its
  gradient is).

What is added around it:

* A sampled-data guard. The law is continuous-time and normalized: its loop
  gain ``c = sqrt(eᵀQe + C)/‖R^{-1/2}∇P‖`` grows without bound where
  ∇P → 0 (the goal, a local minimum). With Ĥ = R^{-1/2} H R^{-1/2} and H
  the Gauss-Newton Hessian of P (``JᵀQJ + Σ φ''(d) ∇d∇dᵀ`` plus the
  joint-limit terms), one period T of the held command maps the scaled
  gradient as ``ĝ ↦ (I − T c Ĥ)ĝ``. The guard (``sampled_data_filter``)
  scales each eigenmode i of Ĥ by ``min(1, f/(T c λ'_i))``, f =
  ``step_fraction``, ``λ'_i = max(λ_i, guard_floor·λ_max)``, so that no mode
  of P is overshot in one period. With ``guard_floor = 1`` it is one scale
  for all modes (``T c λ_max ≤ f``, the idea of ``laws.sampled_data_scale``
  for this law); the default 0.1 lets the arm slide along an obstacle (a
  soft mode) faster than it may move into it (the stiff φ'' mode), with a
  margin for the curvature the Gauss-Newton model leaves out. The filter
  is symmetric positive semi-definite, so the guarded command still has
  dP/dt = −c ĝᵀSĝ ≤ 0; near a minimum of P it becomes a short gradient
  step and the arm comes to rest smoothly, with no 0/0 and no chatter.
* Moving obstacles: an obstacle may carry a constant ``velocity`` v (3,);
  its centre is c(t) = c0 + v·t (the controller passes the tick's time), so
  d depends on t with ``∂d/∂t = −nᵀv``. Where a pair is approached by the
  obstacle's own motion (a = −∂d/∂t > 0), a feed-forward velocity u_ff
  (like the tracking law's J⁺Ẋ_r) is added: the R-weighted least-norm,
  damped solution of ``∂d_b/∂q · u_ff = α_b a_b`` over the approaching
  pairs, i.e. a motion along +∇d that cancels the approach. α_b rises
  smoothly from 0 to 1 as the pair comes within ``d_inf + τ·a`` to
  ``d_inf/2 + τ·a`` (τ = ``feedforward_lookahead``): the law does not wait
  for the obstacle to enter the influence zone. Then
  ``dP/dt = ∇Pᵀu_fb + (∇Cᵀu_ff + ∂C/∂t)``, the bracket vanishing to first
  order for the pairs fully compensated (α = 1). Limitation: the
  feed-forward cancels the approach, it does not plan a way out: an
  obstacle coming head-on at the arm, fast, makes it back away along the
  obstacle's path until the velocity limits let the obstacle catch up
  (then the feedback, which also steers sideways, is what avoids it).
* Local minima: where the goal gradient and the collision gradient cancel
  (ĝ_V = R^{-1/2}JᵀQe opposed to ĝ_C = R^{-1/2}∇C, e.g. an obstacle
  squarely between start and goal), ∇P vanishes with e ≠ 0. Indicators:
  the opposition cosine ``κ = −ĝ_V·ĝ_C/(‖ĝ_V‖‖ĝ_C‖)`` (1: the goal pulls
  straight into the obstacle) and the stall ratio ``ρ = ‖ĝ_P‖/‖ĝ_V‖``
  (0 at a stationary point). A stall is declared inside the influence zone
  (C > 0), with ‖e‖ > ``escape_min_error``, when κ > cos(escape_on_angle)
  and either ρ < ``stall_ratio`` or P fell by less than
  ``progress_fraction`` over the last ``progress_window`` ticks, for
  ``stall_persistence`` ticks in a row (a transient zero of ρ, as the arm
  backs off an obstacle, is not a stall). It is released (hysteresis) when
  κ falls below cos(escape_off_angle) or the arm leaves the zone. While
  escaping, a tangential term is added to the gradient::

      G = ĝ_P − β‖ĝ_V‖·σ,   Φ = G/‖G‖,   u = −R^{-1/2}Φ·sqrt(eᵀQe + C)

  with σ a unit vector orthogonal to ĝ_C: the goal gradient projected on
  the plane orthogonal to ĝ_C (in the R^{-1} metric), ``σ = −t/‖t‖``,
  ``t = ĝ_V − (ĝ_V·n)n``, ``n = ĝ_C/‖ĝ_C‖``; moving along σ lowers ½eᵀQe
  at constant C to first order. Where t vanishes (at the stationary point
  itself) or turns against the side already chosen, the previous σ,
  re-projected, is kept: the side is chosen once and kept in the memory
  while the arm is in the influence zone, so it does not flip-flop.
  While escaping uᵀRu = eᵀQe + C still holds exactly; before the guard,
  dP/dt ≤ 0 holds while σ is the projected goal gradient
  (ĝ_Pᵀσ = ĝ_Vᵀσ = −‖t‖), and P may rise while σ is held against it
  (leaving a true local minimum needs that). An escape that lets P exceed
  ``(1 + escape_max_rise)`` times its value at the stall is given up, and
  after ``escape_max_attempts`` escapes that got nowhere (the stall found
  again with P no lower) the next stall in the same visit of the
  influence zone is reported and not escaped.
  ``EscapeMemory.status`` (also the controller's ``avoidance_status[0]``)
  is 0 (free), 1 (escaping) or 2 (stalled: a local minimum detected and
  not being escaped, because escape is off or was given up).

* A clearance margin (``clearance_margin``, default 1 cm): the cost sees
  every obstacle inflated by it (φ(d − margin)), so the rest of the law
  keeps the arm that much further away; the clearances reported stay the
  true ones.
* A goal fade (``goal_fade_radius`` r, default 3 cm; see ``goal_fade``):
  with ``s = V/(V + ε²)``, V = eᵀQe, ε² = r²·Q_position, the static
  obstacles' cost A is replaced by
  ``s·A + (1 − s)·Ψ``, where Ψ = Σ κ·min(d − margin, 0)² is zero unless a
  sphere is inside an inflated obstacle (``penetration_stiffness``). s = 1
  far from the goal and 0 at it, so P's minimum is the goal itself even
  when the goal lies within d_inf of an obstacle (the
  gradient gains the term (A − Ψ)·(ds/dV)·2JᵀQe along the goal pull),
  while Ψ still pushes the arm out of an inflated obstacle at the goal.
  Without the fade the arm stops where JᵀQe balances ∇C, short of such a
  goal. A moving obstacle keeps its whole cost (it may come to the arm at
  rest at its goal), and so does the joint-limit cost (a joint inside its
  margin backs off at the goal too; a goal configuration inside the
  margin is not reached exactly). Both invariants hold with this C.
* An approach-speed limit (``approach_speed_limit`` ξ, default 1 m/s; see
  ``approach_speed_scale``): a velocity damper scales the feedback, never
  its direction, so that no arm sphere closes its (inflated) gap faster
  than ξ·d/d_inf. The scale falls at once and rises back at most at
  1/``approach_release_time`` per second, so the arm slows down before an
  obstacle, turns, and speeds up again smoothly. Measured on the
  benchmark's midway-obstacle tasks (docs/results/avoidance.md): the ANTC,
  whose u̇ term a sharp turn at full speed inflates, is about twice the
  obstacle-free value without the limit and within 16 % of it with it.
  uᵀRu ≤ eᵀQe + C and dP/dt ≤ 0 hold with the scale.
* The escape term fades in and out over ``escape_ramp_time`` and its side
  follows the projected goal gradient only gradually
  (``escape_side_follow_rate``): switched at once, or re-chosen each tick,
  either made the command jump between the velocity limits (measured: a
  period-2 reversal at the stall, ANTC 26 505 on one task).

What it cannot do: the rest point is the minimum of P. With the goal fade
off, a goal whose own configuration lies within d_inf of an obstacle is
not reached exactly. With it, such a goal is reached when its
configuration keeps the margin; a goal closer than the margin to an
obstacle (or in contact, as the ``regulation_obstacle`` scenario's, in
every IK branch), or within a joint limit's margin, is not: the arm stops
short of it, at rest, and (in contact) reports a stall. A true local
minimum (the arm wrapped against an obstacle the goal is behind) may still
hold the arm: the escape is tried, and given up with status 2 if P rises
too far or the same stall keeps coming back.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

# Gradient norms (in the R^{-1/2} metric) below this carry no direction.
DEFAULT_FEEDBACK_THRESHOLD = 1e-9
# The approach-speed limit's floor, as a fraction of ξ (approach_speed_scale).
APPROACH_CREEP = 0.02
# Status codes of EscapeMemory.status.
STATUS_FREE = 0
STATUS_ESCAPING = 1
STATUS_STALLED = 2


# ---------------------------------------------------------------------------
# Obstacles and signed distances.


@dataclass(frozen=True)
class BoxObstacle:
    """A box, axis-aligned in its own frame O.

    Attributes:
        center: p_WO, the box centre in W (3,), m, at t = 0.
        half_size: half the side lengths along O's x, y, z (3,), m.
        rotation: R_WO (3, 3); identity when None.
        velocity: constant translational velocity in W (3,), m/s; None = 0.
        name: a label.
    """

    center: Sequence[float]
    half_size: Sequence[float]
    rotation: np.ndarray | None = None
    velocity: Sequence[float] | None = None
    name: str = "box"


@dataclass(frozen=True)
class CylinderObstacle:
    """A solid cylinder whose axis is the z axis of its own frame O.

    Attributes:
        center: p_WO, the centre of the cylinder in W (3,), m, at t = 0.
        radius: m.
        half_length: half the length along O's z, m.
        rotation: R_WO (3, 3); identity when None.
        velocity: constant translational velocity in W (3,), m/s; None = 0.
        name: a label.
    """

    center: Sequence[float]
    radius: float
    half_length: float
    rotation: np.ndarray | None = None
    velocity: Sequence[float] | None = None
    name: str = "cylinder"


@dataclass(frozen=True)
class MovingSphereObstacle:
    """A sphere moving at a constant velocity (``SphereObstacle`` plus a
    velocity); any object with ``center``, ``radius`` and optionally
    ``velocity`` is treated the same way.

    Attributes:
        center: centre in W at t = 0 (3,), m.
        radius: m.
        velocity: constant velocity in W (3,), m/s.
        name: a label.
    """

    center: Sequence[float]
    radius: float
    velocity: Sequence[float] = (0.0, 0.0, 0.0)
    name: str = "sphere"


def obstacle_velocity(obstacle) -> np.ndarray:
    """Returns the obstacle's constant velocity in W (3,), zero if it has
    none."""
    v = getattr(obstacle, "velocity", None)
    return np.zeros(3) if v is None else np.asarray(v, dtype=float).reshape(3)


def obstacle_center(obstacle, t: float = 0.0) -> np.ndarray:
    """Returns the obstacle's centre at time t: ``c0 + v·t`` (3,)."""
    return np.asarray(obstacle.center, dtype=float).reshape(3) + obstacle_velocity(
        obstacle
    ) * float(t)


def _unit_rows(
    vectors: np.ndarray, fallback: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rows normalized, `fallback` where a row is zero; also the norms."""
    norms = np.linalg.norm(vectors, axis=-1)
    safe = np.where(norms > 0.0, norms, 1.0)
    units = np.where((norms > 0.0)[..., None], vectors / safe[..., None], fallback)
    return units, norms


def _rotation(obstacle) -> np.ndarray:
    rotation = getattr(obstacle, "rotation", None)
    return np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)


def _sphere_distance(points, obstacle, t):
    offsets = points - obstacle_center(obstacle, t)[None, :]
    normals, norms = _unit_rows(offsets, np.array([0.0, 0.0, 1.0]))
    return norms - float(obstacle.radius), normals


def _box_distance(points, obstacle, t):
    R_WO = _rotation(obstacle)
    p = (points - obstacle_center(obstacle, t)[None, :]) @ R_WO  # in O
    h = np.asarray(obstacle.half_size, dtype=float).reshape(1, 3)
    sign = np.where(p >= 0.0, 1.0, -1.0)
    excess = np.abs(p) - h
    outside = np.maximum(excess, 0.0)
    outside_norm = np.linalg.norm(outside, axis=1)
    # Inside: the nearest face is the one of the largest (least negative)
    # excess; its outward normal is the gradient.
    axis = np.argmax(excess, axis=1)
    inside_normal = np.zeros_like(p)
    inside_normal[np.arange(p.shape[0]), axis] = sign[np.arange(p.shape[0]), axis]
    is_outside = outside_norm > 0.0
    safe = np.where(is_outside, outside_norm, 1.0)
    normal_O = np.where(
        is_outside[:, None], sign * outside / safe[:, None], inside_normal
    )
    distance = np.where(is_outside, outside_norm, np.max(excess, axis=1))
    return distance, normal_O @ R_WO.T


def _cylinder_distance(points, obstacle, t):
    R_WO = _rotation(obstacle)
    p = (points - obstacle_center(obstacle, t)[None, :]) @ R_WO  # in O
    radial, r = _unit_rows(
        np.column_stack([p[:, 0], p[:, 1], np.zeros(p.shape[0])]),
        np.array([1.0, 0.0, 0.0]),
    )
    axial = np.where(p[:, 2] >= 0.0, 1.0, -1.0)
    excess = np.column_stack(
        [r - float(obstacle.radius), np.abs(p[:, 2]) - float(obstacle.half_length)]
    )
    outside = np.maximum(excess, 0.0)
    outside_norm = np.linalg.norm(outside, axis=1)
    is_outside = outside_norm > 0.0
    safe = np.where(is_outside, outside_norm, 1.0)
    z_axis = np.array([0.0, 0.0, 1.0])
    outside_normal = (
        outside[:, :1] * radial + (outside[:, 1] * axial)[:, None] * z_axis
    ) / safe[:, None]
    to_side = excess[:, 0] >= excess[:, 1]
    inside_normal = np.where(to_side[:, None], radial, axial[:, None] * z_axis)
    normal_O = np.where(is_outside[:, None], outside_normal, inside_normal)
    distance = np.where(is_outside, outside_norm, np.max(excess, axis=1))
    return distance, normal_O @ R_WO.T


def signed_distance_to_obstacle(points, obstacle, t: float = 0.0):
    """Returns the signed distance of points to an obstacle's surface and its
    gradient.

    Dispatches on the obstacle's type: ``BoxObstacle``, ``CylinderObstacle``,
    or anything with ``center`` and ``radius`` (a sphere, such as
    ``hjb_drake.apps.episode.scenario.SphereObstacle``). A moving obstacle is evaluated
    at its position at time t (``obstacle_center``).

    Args:
        points: query points in W (P, 3).
        obstacle: the obstacle.
        t: time, s.

    Returns:
        ``(d, normals)``: d (P,) is negative inside; normals (P, 3) is the
        unit gradient ∂d/∂p in W (outward; a fixed fallback direction where
        it is undefined, at a sphere's centre or a box's medial planes).
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    if isinstance(obstacle, BoxObstacle):
        return _box_distance(points, obstacle, t)
    if isinstance(obstacle, CylinderObstacle):
        return _cylinder_distance(points, obstacle, t)
    return _sphere_distance(points, obstacle, t)


# ---------------------------------------------------------------------------
# The compact-support cost.


def compact_support_cost(d, w: float, k: float, influence_distance: float):
    """Returns φ(d), φ'(d) and φ''(d) of the compact-support exponential.

    ``φ(d) = w·exp(−k d)·(1 − d/d_inf)²`` on (0, d_inf), zero from d_inf on,
    and continued linearly with its slope at 0 for d ≤ 0 (finite inside an
    obstacle, still pushing out). φ is C¹, decreasing and convex.

    Args:
        d: distances (any shape), m (or rad for joint limits).
        w: weight (the cost at d = 0).
        k: fall-off rate, 1/m.
        influence_distance: d_inf > 0; φ vanishes beyond it.

    Returns:
        ``(phi, dphi, ddphi)`` arrays of d's shape (φ'' is 0 on the linear
        floor and beyond d_inf).
    """
    d = np.asarray(d, dtype=float)
    D = float(influence_distance)
    inside = d <= 0.0
    active = (d > 0.0) & (d < D)
    x = np.clip(d, 0.0, D)
    a = 1.0 - x / D
    exp = w * np.exp(-k * x)
    phi = exp * a * a
    dphi = -exp * a * (k * a + 2.0 / D)
    ddphi = exp * (k * k * a * a + 4.0 * k * a / D + 2.0 / (D * D))
    slope0 = -w * (k + 2.0 / D)
    phi = np.where(active, phi, np.where(inside, w + slope0 * d, 0.0))
    dphi = np.where(active, dphi, np.where(inside, slope0, 0.0))
    ddphi = np.where(active, ddphi, 0.0)
    return phi, dphi, ddphi


def smoothstep(x) -> np.ndarray:
    """3x² − 2x³ of x clipped to [0, 1]."""
    x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


# ---------------------------------------------------------------------------
# Whole-arm collision cost and joint-limit cost.


@dataclass(frozen=True)
class CollisionTerms:
    """The whole-arm collision cost at one configuration and time."""

    # C_obs = Σ φ(d_bo).
    cost: float
    # ∇C_obs (n,).
    gradient: np.ndarray
    # Gauss-Newton Hessian Σ φ''(d) ∇d∇dᵀ (n, n).
    hessian: np.ndarray
    # The part of cost, gradient and Hessian due to moving obstacles (those
    # with a nonzero velocity), included in the three above.
    moving_cost: float
    moving_gradient: np.ndarray
    moving_hessian: np.ndarray
    # Ψ = Σ κ·min(d − margin, 0)² over the static pairs, its gradient and
    # Hessian: what the goal fade keeps of the static obstacles (not in
    # `cost`; zero unless some sphere is inside an inflated obstacle).
    penetration_cost: float
    penetration_gradient: np.ndarray
    penetration_hessian: np.ndarray
    # Clearances d_bo of every arm sphere to every obstacle (m, O), m.
    clearances: np.ndarray
    # The pairs the moving-obstacle feed-forward looks at (inside the
    # influence distance, or reaching it within the look-ahead time): their
    # rows ∂d/∂q (p, n), clearances (p,) and ∂d/∂t = −nᵀv (p,).
    rows: np.ndarray
    row_clearances: np.ndarray
    row_rates: np.ndarray

    @property
    def min_clearance(self) -> float:
        return float(np.min(self.clearances)) if self.clearances.size else math.inf


def collision_cost_and_gradient(
    centers,
    radii,
    jacobians,
    obstacles: Sequence,
    *,
    w: float,
    k: float,
    influence_distance: float,
    t: float = 0.0,
    lookahead: float = 0.0,
    margin: float = 0.0,
) -> CollisionTerms:
    """Returns the whole-arm collision cost, its gradient and Gauss-Newton
    Hessian.

    ``d_bo = sd_o(p_b) − r_b`` for arm sphere b (centre p_b, radius r_b) and
    obstacle o with signed distance sd_o; ``C = Σ φ(d_bo − margin)`` (see
    ``compact_support_cost``) and ``∇C = Σ φ'(d_bo − margin) J_bᵀ n_bo``:
    the cost sees every obstacle inflated by `margin`, while the clearances
    returned are the true d_bo.

    Args:
        centers: arm sphere centres in W (m, 3).
        radii: their radii (m,).
        jacobians: translational Jacobians of the centres (m, 3, n).
        obstacles: spheres (``center``, ``radius``), ``BoxObstacle`` or
            ``CylinderObstacle``, each with an optional ``velocity``.
        w, k, influence_distance: the cost's parameters.
        t: time, s (moving obstacles are at c0 + v·t).
        lookahead: s; pairs an obstacle's motion brings inside the influence
            distance within this time are also returned as rows (for the
            feed-forward), though they have no cost yet.
        margin: m, the safety margin the obstacles are inflated by.

    Returns:
        The cost terms (``row_clearances`` are the inflated d − margin, as
        the feed-forward compares them with the influence distance).
    """
    centers = np.asarray(centers, dtype=float).reshape(-1, 3)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    jacobians = np.asarray(jacobians, dtype=float)
    n = jacobians.shape[2]
    m = centers.shape[0]
    clearances = np.empty((m, len(obstacles)))
    cost = 0.0
    gradient = np.zeros(n)
    hessian = np.zeros((n, n))
    moving_cost = 0.0
    moving_gradient = np.zeros(n)
    moving_hessian = np.zeros((n, n))
    penetration_cost = 0.0
    penetration_gradient = np.zeros(n)
    penetration_hessian = np.zeros((n, n))
    stiffness = penetration_stiffness(w, k, influence_distance, margin)
    rows, row_d, row_rates = [], [], []
    for o, obstacle in enumerate(obstacles):
        sd, normals = signed_distance_to_obstacle(centers, obstacle, t)
        clearances[:, o] = sd - radii
        d = sd - radii - margin
        rates = -normals @ obstacle_velocity(obstacle)
        watched = np.flatnonzero(
            d < influence_distance + lookahead * np.maximum(-rates, 0.0)
        )
        if watched.size == 0:
            continue
        # ∂d/∂q = nᵀ J_b for each watched pair (p, n).
        g = np.einsum("pk,pkn->pn", normals[watched], jacobians[watched])
        phi, dphi, ddphi = compact_support_cost(d[watched], w, k, influence_distance)
        pair_cost = float(np.sum(phi))
        pair_gradient = dphi @ g
        pair_hessian = (g * ddphi[:, None]).T @ g
        cost += pair_cost
        gradient += pair_gradient
        hessian += pair_hessian
        if np.any(obstacle_velocity(obstacle) != 0.0):
            moving_cost += pair_cost
            moving_gradient += pair_gradient
            moving_hessian += pair_hessian
        else:
            depth = np.minimum(d[watched], 0.0)
            penetration_cost += float(stiffness * np.sum(depth * depth))
            penetration_gradient += (2.0 * stiffness * depth) @ g
            inside = depth < 0.0
            penetration_hessian += 2.0 * stiffness * (g[inside].T @ g[inside])
        rows.append(g)
        row_d.append(d[watched])
        row_rates.append(rates[watched])
    if rows:
        rows_array = np.vstack(rows)
        row_d_array = np.concatenate(row_d)
        rates_array = np.concatenate(row_rates)
    else:
        rows_array = np.zeros((0, n))
        row_d_array = np.zeros(0)
        rates_array = np.zeros(0)
    return CollisionTerms(
        cost=cost,
        gradient=gradient,
        hessian=hessian,
        moving_cost=moving_cost,
        moving_gradient=moving_gradient,
        moving_hessian=moving_hessian,
        penetration_cost=penetration_cost,
        penetration_gradient=penetration_gradient,
        penetration_hessian=penetration_hessian,
        clearances=clearances,
        rows=rows_array,
        row_clearances=row_d_array,
        row_rates=rates_array,
    )


def penetration_stiffness(
    w: float, k: float, influence_distance: float, margin: float
) -> float:
    """κ of the penetration term κ·min(d − margin, 0)²: the one whose slope
    at the true surface (d = 0, a depth of `margin` into the inflated
    obstacle) is φ'(0) = −w(k + 2/d_inf), the cost's own slope there; with
    no margin, as if the margin were 1 cm."""
    slope = w * (k + 2.0 / influence_distance)
    return slope / (2.0 * max(margin, 0.01))


def collision_cost(
    centers,
    radii,
    obstacles: Sequence,
    *,
    w: float,
    k: float,
    influence_distance: float,
    t: float = 0.0,
    margin: float = 0.0,
) -> float:
    """Returns C_obs alone (no Jacobians needed), e.g. for finite
    differences; same arguments as ``collision_cost_and_gradient``."""
    centers = np.asarray(centers, dtype=float).reshape(-1, 3)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    total = 0.0
    for obstacle in obstacles:
        sd, _ = signed_distance_to_obstacle(centers, obstacle, t)
        total += float(
            np.sum(
                compact_support_cost(sd - radii - margin, w, k, influence_distance)[0]
            )
        )
    return total


def joint_limit_cost_and_gradient(
    q, lower, upper, *, w: float, k: float, margin: float
) -> tuple[float, np.ndarray, np.ndarray]:
    """Returns the joint-limit cost, its gradient and its (diagonal) Hessian.

    ``C_lim = Σ_i φ(q_i − lower_i) + φ(upper_i − q_i)`` with the
    compact-support φ of width `margin` (rad): zero while every joint is at
    least `margin` from its limits. Infinite limits contribute nothing.

    Args:
        q: joint positions (n,), rad.
        lower, upper: position limits (n,), rad.
        w, k: weight and fall-off rate (1/rad).
        margin: the influence distance, rad.

    Returns:
        ``(cost, gradient (n,), hessian (n, n))``.
    """
    q = np.asarray(q, dtype=float)
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    to_lower = np.where(np.isfinite(lower), q - lower, np.inf)
    to_upper = np.where(np.isfinite(upper), upper - q, np.inf)
    phi_l, dphi_l, ddphi_l = compact_support_cost(
        np.where(np.isfinite(to_lower), to_lower, 2 * margin), w, k, margin
    )
    phi_u, dphi_u, ddphi_u = compact_support_cost(
        np.where(np.isfinite(to_upper), to_upper, 2 * margin), w, k, margin
    )
    cost = float(np.sum(phi_l) + np.sum(phi_u))
    gradient = dphi_l - dphi_u
    return cost, gradient, np.diag(ddphi_l + ddphi_u)


# ---------------------------------------------------------------------------
# Moving-obstacle feed-forward.


def obstacle_feedforward(
    rows,
    clearances,
    rates,
    R,
    influence_distance: float,
    damping: float = 1e-2,
    lookahead: float = 0.0,
) -> np.ndarray:
    """Returns the joint velocity that cancels the obstacles' approach.

    For the pairs with ∂d/∂t < 0 (the obstacle's own motion closes the gap
    at the rate a = −∂d/∂t), solves ``rows · u = α·a`` in the R-weighted
    least-norm sense, damped: ``u = R^{-1}Gᵀ(G R^{-1}Gᵀ + damping²·I)^{-1}
    b``, the velocity along +∇d that keeps those clearances from shrinking.
    α rises smoothly (smoothstep) from 0 at ``d = d_inf + lookahead·a`` to
    1 at ``d = d_inf/2 + lookahead·a``: the term starts before the obstacle
    enters the influence zone (it does not wait to be hit) and switches on
    continuously. Zero when nothing approaches.

    Args:
        rows: ∂d/∂q of the watched pairs (p, n).
        clearances: their d (p,), m.
        rates: their ∂d/∂t (p,), m/s.
        R: diag(R) (n,).
        influence_distance: d_inf, m.
        damping: damping of the solve, m/rad.
        lookahead: s, see above.

    Returns:
        u_ff (n,), rad/s.
    """
    rows = np.asarray(rows, dtype=float)
    R = np.asarray(R, dtype=float)
    n = R.size
    rates = np.asarray(rates, dtype=float)
    approaching = rates < 0.0
    if rows.shape[0] == 0 or not np.any(approaching):
        return np.zeros(n)
    G = rows[approaching]
    approach = -rates[approaching]
    start = influence_distance + lookahead * approach
    alpha = smoothstep(
        (start - np.asarray(clearances)[approaching]) / (0.5 * influence_distance)
    )
    if not np.any(alpha > 0.0):
        return np.zeros(n)
    b = alpha * approach
    GRi = G / R[None, :]
    system = GRi @ G.T + damping**2 * np.eye(G.shape[0])
    return GRi.T @ np.linalg.solve(system, b)


def approach_speed_scale(
    rows,
    clearances,
    rates,
    feedback,
    feedforward,
    speed_limit: float,
    influence_distance: float,
) -> float:
    """Returns the scale in [0, 1] on the feedback that keeps every watched
    pair within its approach-speed budget.

    A velocity damper (after Faverjon and Tournassoud's): pair i, at the
    inflated clearance d_i (d − margin), may close at most at
    ``ξ·max(clip(d_i, 0, d_inf)/d_inf, APPROACH_CREEP)`` (ξ = `speed_limit`):
    ξ at the edge of the influence zone, falling linearly to a creep of
    ``APPROACH_CREEP·ξ`` at the inflated surface and inside it. The creep
    keeps the arm from freezing where one sphere inside the margin would
    close slightly while the command slides another along an obstacle (the
    cost's gradient, steep there, pushes it back out). With
    the pair's rate ``ḋ_i = rows_i·(s·u_fb + u_ff) + ∂d_i/∂t``, the
    largest s ≤ 1 with ``−ḋ_i ≤ budget_i`` for every pair is returned
    (0 when the feed-forward and the obstacle's motion alone exceed a
    budget). The direction is kept: only the speed of the feedback falls,
    so uᵀRu ≤ eᵀQe + C and dP/dt = s·∇Pᵀu_fb ≤ 0 still hold. While the
    budget is met, a clearance approaches the margin at most exponentially
    (ḋ ≥ −ξ·d/d_inf), and then only at the creep. With ξ above the arm's
    speed at the zone's edge the scale starts at 1 and falls continuously:
    no jump in the command as the arm enters the zone.

    Args:
        rows: ∂d/∂q of the watched pairs (p, n).
        clearances: their inflated clearances (p,), m.
        rates: their ∂d/∂t (p,), m/s (moving obstacles).
        feedback: the (guarded) feedback u_fb (n,).
        feedforward: u_ff (n,).
        speed_limit: ξ, m/s.
        influence_distance: d_inf, m.

    Returns:
        s in [0, 1].
    """
    rows = np.asarray(rows, dtype=float)
    if rows.shape[0] == 0:
        return 1.0
    closing = -(rows @ np.asarray(feedback, dtype=float))
    budget = (
        float(speed_limit)
        * np.maximum(
            np.clip(np.asarray(clearances, dtype=float), 0.0, influence_distance)
            / influence_distance,
            APPROACH_CREEP,
        )
        + rows @ np.asarray(feedforward, dtype=float)
        + np.asarray(rates, dtype=float)
    )
    limited = closing > 0.0
    if not np.any(limited):
        return 1.0
    ratios = np.maximum(budget[limited], 0.0) / closing[limited]
    return float(min(1.0, np.min(ratios)))


# ---------------------------------------------------------------------------
# Local minima.


@dataclass(frozen=True)
class EscapeMemory:
    """What the local-minimum logic carries from one tick to the next.

    Read ``status``: 0 free, 1 escaping (tangential term on), 2 stalled (a
    local minimum detected and not being escaped).
    """

    status: int = STATUS_FREE
    # The escape side σ (unit, in the R^{1/2}-scaled joint space), kept while
    # the arm is inside the influence zone; None before the first escape.
    side: np.ndarray | None = None
    # P at the last ticks, oldest first (at most `progress_window` values).
    history: tuple[float, ...] = ()
    # P when the current (or last) stall was detected, while in the zone.
    onset_value: float = math.nan
    # Stalls found again, in the zone, with P no lower than at the one
    # before: escapes that got nowhere (see escape_max_attempts).
    failed_escapes: int = 0
    # Consecutive ticks the stall indicators have held.
    suspect_ticks: int = 0
    # How many times an escape started, and ticks spent escaping / stalled.
    escape_onsets: int = 0
    escape_ticks: int = 0
    stall_ticks: int = 0
    # First time an escape / a stall was declared, s (nan: never).
    first_escape_time: float = math.nan
    first_stall_time: float = math.nan
    # Diagnostics of the last tick: opposition cosine κ, stall ratio ρ,
    # collision cost (obstacles + joint limits) and minimum arm clearance.
    opposition: float = math.nan
    stall_ratio: float = math.nan
    cost: float = 0.0
    min_clearance: float = math.inf
    # The weight of the escape term, in [0, 1]: ramps towards 1 while
    # escaping and towards 0 otherwise (``escape_ramp_time``).
    escape_weight: float = 0.0
    # The approach-speed scale sent last tick (its rise is rate-limited).
    approach_scale: float = 1.0

    @property
    def escaping(self) -> bool:
        return self.status == STATUS_ESCAPING

    @property
    def stalled(self) -> bool:
        return self.status == STATUS_STALLED


def local_minimum_indicators(g_goal, g_cost, threshold=DEFAULT_FEEDBACK_THRESHOLD):
    """Returns (κ, ρ) for the scaled gradients ĝ_V = R^{-1/2}JᵀQe and
    ĝ_C = R^{-1/2}∇C.

    κ = −ĝ_V·ĝ_C/(‖ĝ_V‖‖ĝ_C‖) is the cosine of the angle between the goal
    pull −ĝ_V and ĝ_C (1: the goal pulls straight into the cost); ρ =
    ‖ĝ_V + ĝ_C‖/‖ĝ_V‖ is the gradient left relative to its pose part (0 at a
    stationary point of P). (−1, inf) when either gradient vanishes.
    """
    g_goal = np.asarray(g_goal, dtype=float)
    g_cost = np.asarray(g_cost, dtype=float)
    norm_goal = float(np.linalg.norm(g_goal))
    norm_cost = float(np.linalg.norm(g_cost))
    if not (norm_goal > threshold and norm_cost > threshold):
        return -1.0, math.inf
    kappa = -float(g_goal @ g_cost) / (norm_goal * norm_cost)
    rho = float(np.linalg.norm(g_goal + g_cost)) / norm_goal
    return kappa, rho


def escape_direction(
    g_goal,
    g_cost,
    previous_side=None,
    *,
    follow_ratio: float = 0.05,
    follow_rate: float = 1.0,
):
    """Returns the escape side σ: a unit vector orthogonal to ĝ_C.

    The candidate is the goal gradient projected on the plane orthogonal to
    ĝ_C, negated: ``σ = −t/‖t‖``, ``t = ĝ_V − (ĝ_V·n)n``, n = ĝ_C/‖ĝ_C‖
    (motion along σ lowers ½eᵀQe at constant C to first order). It is taken
    when there is no previous side (if t does not vanish). With a previous
    side, re-projected on the plane (σ_kept), the candidate is followed when
    it is significant (‖t‖ > follow_ratio·‖ĝ_V‖) and on the same side
    (σ·σ_kept > 0): the side moves the fraction `follow_rate` of the way
    towards it, ``σ = unit(σ_kept + follow_rate·(σ_cand − σ_kept))``
    re-projected (1: jump to the candidate). Otherwise σ_kept is returned.
    With neither, the basis vector least aligned with n, projected.

    Following slowly matters at the stall itself: there ĝ_V ≈ −ĝ_C, t is the
    small difference of two large vectors, and one period of motion along
    σ at full speed turns it by tens of degrees; a side that jumps to each
    new candidate swings back and forth every tick (measured: the command
    reversing at the velocity limits at 62 Hz).

    Args:
        g_goal: ĝ_V (n,).
        g_cost: ĝ_C (n,), nonzero.
        previous_side: σ of the previous tick, or None.
        follow_ratio, follow_rate: see above.

    Returns:
        σ (n,), unit, orthogonal to ĝ_C.
    """
    g_goal = np.asarray(g_goal, dtype=float)
    g_cost = np.asarray(g_cost, dtype=float)
    normal = g_cost / np.linalg.norm(g_cost)
    tangent = g_goal - (g_goal @ normal) * normal
    tangent_norm = float(np.linalg.norm(tangent))
    goal_norm = float(np.linalg.norm(g_goal))
    candidate = (
        -tangent / tangent_norm
        if tangent_norm > 1e-12 * max(goal_norm, 1e-300)
        else None
    )
    kept = None
    if previous_side is not None:
        kept = np.asarray(previous_side, dtype=float)
        kept = kept - (kept @ normal) * normal
        kept_norm = float(np.linalg.norm(kept))
        kept = kept / kept_norm if kept_norm > 1e-6 else None
    if kept is None:
        if candidate is not None:
            return candidate
        basis = np.zeros_like(normal)
        basis[int(np.argmin(np.abs(normal)))] = 1.0
        basis = basis - (basis @ normal) * normal
        return basis / np.linalg.norm(basis)
    if (
        candidate is not None
        and tangent_norm > follow_ratio * goal_norm
        and candidate @ kept > 0.0
    ):
        blended = kept + float(follow_rate) * (candidate - kept)
        blended = blended - (blended @ normal) * normal
        return blended / np.linalg.norm(blended)
    return kept


# ---------------------------------------------------------------------------
# The law.


@dataclass(frozen=True)
class AvoidanceConfig:
    """Parameters of ``hjb_avoid_velocity``."""

    # Whole-arm collision cost: w·exp(−k d)(1 − d/d_inf)² (w, k as the
    # paper's C_o: w = 5, k = 50 1/m).
    w: float = 5.0
    k: float = 50.0
    # d_inf, m: the cost and its gradient vanish at clearances beyond it.
    influence_distance: float = 0.1
    # Safety margin, m: the cost treats every obstacle as inflated by it, so
    # the arm keeps this much more clearance (0: the bare geometry).
    clearance_margin: float = 0.01
    # Goal fade, m (0: off): the cost is scaled by s = V/(V + ε²), V = eᵀQe,
    # ε² = goal_fade_radius²·mean(Q_position), so it vanishes at the goal
    # and the arm rests there even when the goal is inside the influence
    # zone (see goal_fade).
    goal_fade_radius: float = 0.03
    # Joint-limit cost, same form on the distance to each limit (rad).
    joint_limit_margin: float = 0.2
    joint_limit_w: float = 5.0
    joint_limit_k: float = 10.0
    # Sampled-data guard: each mode of Ĥ is scaled so that T·c·λ'_i <=
    # step_fraction (see sampled_data_filter); None turns the guard off.
    step_fraction: float | None = 0.9
    # The guard's floor on the modes' curvature, as a fraction of the
    # stiffest (see sampled_data_filter): 1 = one scale for all modes.
    guard_floor: float = 0.1
    # Approach-speed limit ξ, m/s (None: off): no arm sphere may close its
    # gap to an obstacle faster than ξ·(d − margin)/d_inf (see
    # approach_speed_scale), so the arm slows down as it nears an obstacle
    # and never reaches the inflated surface.
    approach_speed_limit: float | None = 1.0
    # Time, s, the approach scale takes to rise from 0 back to 1 once the
    # arm turns away (it falls at once); 0: no limit on its rise.
    approach_release_time: float = 1.5
    # Moving obstacles: add the feed-forward that cancels their approach.
    obstacle_feedforward: bool = True
    feedforward_damping: float = 0.2
    # Look-ahead time, s: the feed-forward starts when an obstacle would
    # reach the influence zone within it.
    feedforward_lookahead: float = 0.1
    # Local minima: escape on/off, the tangential gain β, the detection and
    # release angles between −ĝ_V and ĝ_C (degrees), the stall ratio ρ, the
    # pose-error norm below which no stall is declared, and the progress
    # window (ticks) and fraction of P.
    escape: bool = True
    escape_gain: float = 1.0
    # The fraction of the way the escape side moves each tick towards the
    # current candidate (``escape_direction``'s follow_rate; 1: jump).
    escape_side_follow_rate: float = 0.1
    # Time, s, over which the escape term fades in at a stall's onset and
    # out at its release (0: switched at once).
    escape_ramp_time: float = 0.15
    escape_on_angle_deg: float = 30.0
    escape_off_angle_deg: float = 70.0
    stall_ratio: float = 0.1
    escape_min_error: float = 0.01
    # An escape that lets P exceed (1 + escape_max_rise) times its value at
    # the stall is given up (status 2) until the arm leaves the stall.
    escape_max_rise: float = 1.0
    progress_window: int = 25
    progress_fraction: float = 0.01
    # After this many escapes that got nowhere (the stall found again, P not
    # lower) the next stall is reported (status 2) and not escaped, until
    # the arm leaves the influence zone: no endless escape-and-return cycle
    # (measured: one at 2.5 Hz around a box).
    escape_max_attempts: int = 3
    # A stall is declared once its indicators held this many ticks in a row
    # (a transient crossing of ρ = 0, as the arm backs off an obstacle, is
    # not one).
    stall_persistence: int = 12
    # ‖ĝ‖ below this gives no feedback (no 0/0).
    feedback_threshold: float = DEFAULT_FEEDBACK_THRESHOLD


@dataclass(frozen=True)
class AvoidCommand:
    """One step of ``hjb_avoid``: the command (before the joint-velocity
    saturation) and why."""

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
    # The local-minimum logic's memory for the next tick (status inside).
    memory: EscapeMemory = field(default_factory=EscapeMemory)

    @property
    def status(self) -> int:
        return self.memory.status


@dataclass(frozen=True)
class GoalFade:
    """The goal fade's scale s and its slope ds/dV at one pose error."""

    scale: float
    slope: float


def goal_fade(goal_error: float, Q, radius: float) -> GoalFade:
    """Returns the goal fade of the cost at ``V = eᵀQe``.

    ``s = V/(V + ε²)``, ``ds/dV = ε²/(V + ε²)²``, with ε² = radius²·mean of
    Q's position weights (so `radius` is the position error, m, at which
    s = ½). The law uses ``s·A + (1 − s)·Ψ`` for the static cost A (see the
    module docstring): far from the goal (V ≫ ε²) it is A; at the goal it is
    Ψ, zero unless the arm is inside an inflated obstacle, so P has its
    minimum exactly at a clear goal (∇(s·A) = O(‖e‖) there) and the arm
    comes to rest at a goal inside the influence zone of a static obstacle,
    instead of stopping short where the pull of ½eᵀQe balances ∇A. The price: within about `radius` of the goal the obstacles
    push less, so such a goal is approached with less warning. radius = 0
    gives s = 1 (no fade).
    """
    if radius <= 0.0:
        return GoalFade(1.0, 0.0)
    epsilon_squared = radius * radius * float(np.mean(np.asarray(Q)[:3]))
    total = goal_error + epsilon_squared
    return GoalFade(goal_error / total, epsilon_squared / (total * total))


def _scaled_hessian(J, Q, R, extra_hessian) -> np.ndarray:
    """Ĥ = R^{-1/2}(JᵀQJ + extra)R^{-1/2}, symmetrized."""
    scale = 1.0 / np.sqrt(R)
    H = (J.T * Q) @ J + extra_hessian
    H_hat = scale[:, None] * H * scale[None, :]
    return 0.5 * (H_hat + H_hat.T)


def sampled_data_filter(
    H_hat, loop_gain_per_lambda: float, step_fraction: float, floor: float = 1.0
):
    """Returns the guard's mode-wise scales and modes.

    With Ĥ = V diag(λ) Vᵀ and the held command acting on mode i as
    ``ĝ_i ↦ (1 − T c λ_i) ĝ_i`` over one period, mode i is scaled by
    ``min(1, step_fraction / (T c λ'_i))``, ``λ'_i = max(λ_i, floor·λ_max)``,
    so that none is overshot. ``floor = 1`` scales every mode alike by the
    stiffest one (a pure slow-down that keeps the direction); smaller floors
    let soft modes (sliding along an obstacle) move faster than the stiff
    ones, while keeping a margin for the curvature the Gauss-Newton model
    misses (kinematic second derivatives, the distance's own curvature).

    Args:
        H_hat: the scaled Gauss-Newton Hessian Ĥ (n, n).
        loop_gain_per_lambda: T·c.
        step_fraction: the largest T c λ' allowed, in (0, 1].
        floor: in (0, 1], see above.

    Returns:
        ``(scales (n,), V (n, n))``.
    """
    lambdas, V = np.linalg.eigh(H_hat)
    lambdas = np.maximum(lambdas, floor * max(float(lambdas[-1]), 0.0))
    gains = loop_gain_per_lambda * lambdas
    with np.errstate(divide="ignore", invalid="ignore"):
        scales = np.where(gains > step_fraction, step_fraction / gains, 1.0)
    return scales, V


def _next_memory(
    memory: EscapeMemory,
    config: AvoidanceConfig,
    *,
    t,
    value,
    kappa,
    rho,
    in_zone,
    error_norm,
) -> EscapeMemory:
    """The status machine (see the module docstring): detection, release
    with hysteresis, and giving up an escape that makes P rise too much."""
    history = (memory.history + (value,))[-max(config.progress_window, 1) :]
    on = math.cos(math.radians(config.escape_on_angle_deg))
    off = math.cos(math.radians(config.escape_off_angle_deg))
    candidate = in_zone and error_norm > config.escape_min_error and math.isfinite(rho)
    no_progress = len(history) >= config.progress_window and history[
        0
    ] - value < config.progress_fraction * max(history[0], 1e-12)
    engaged = candidate and kappa > off
    onset_value = memory.onset_value if in_zone else math.nan
    failed_escapes = memory.failed_escapes if in_zone else 0
    suspect = candidate and kappa > on and (rho < config.stall_ratio or no_progress)
    suspect_ticks = memory.suspect_ticks + 1 if suspect else 0
    if memory.status == STATUS_FREE:
        status = STATUS_FREE
        if suspect_ticks >= config.stall_persistence:
            # A stall found again with P no lower than at the last one is
            # an escape that did not get anywhere.
            repeated = math.isfinite(onset_value) and value > onset_value * (
                1.0 - config.progress_fraction
            )
            failed_escapes += int(repeated)
            retry = failed_escapes < config.escape_max_attempts
            status = STATUS_ESCAPING if config.escape and retry else STATUS_STALLED
            onset_value = value
    elif not engaged:
        status = STATUS_FREE
    elif memory.status == STATUS_ESCAPING and value > onset_value * (
        1.0 + config.escape_max_rise
    ):
        status = STATUS_STALLED  # the escape failed: give up, stay stalled
    else:
        status = memory.status
    onset = status == STATUS_ESCAPING and memory.status != STATUS_ESCAPING
    return replace(
        memory,
        status=status,
        side=memory.side if in_zone else None,
        history=history,
        onset_value=onset_value,
        failed_escapes=failed_escapes,
        suspect_ticks=suspect_ticks,
        escape_onsets=memory.escape_onsets + int(onset),
        escape_ticks=memory.escape_ticks + int(status == STATUS_ESCAPING),
        stall_ticks=memory.stall_ticks + int(status == STATUS_STALLED),
        first_escape_time=(
            t
            if status == STATUS_ESCAPING and math.isnan(memory.first_escape_time)
            else memory.first_escape_time
        ),
        first_stall_time=(
            t
            if status == STATUS_STALLED and math.isnan(memory.first_stall_time)
            else memory.first_stall_time
        ),
        opposition=kappa,
        stall_ratio=rho,
    )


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
    config: AvoidanceConfig = AvoidanceConfig(),
    period: float | None = None,
    t: float = 0.0,
    memory: EscapeMemory | None = None,
) -> AvoidCommand:
    """Returns the obstacle-aware HJB command for one tick (no saturation).

    ``u_fb = −R^{-1/2}Φ·sqrt(eᵀQe + C)`` with Φ the unit direction of
    R^{-1/2}∇P (plus the escape term while escaping), scaled by the
    sampled-data guard when `period` is given; ``u = u_fb + u_ff`` (see the
    module docstring). At the goal with C = 0 (or wherever the direction
    vanishes) the feedback is zero: no 0/0.

    Args:
        J: end-effector Jacobian J_WE (6, n).
        e: pose error (6,).
        Q: diag(Q) (6,).
        R: diag(R) (n,).
        q: joint positions (n,), for the joint-limit cost.
        spheres: the arm spheres at q (``ArmSpheres.at(q)``, a ``SphereSet``:
            centers, radii and their Jacobians).
        obstacles: see ``collision_cost_and_gradient``.
        position_limits: (lower, upper) joint limits; None for no limit cost.
        config: the law's parameters.
        period: control period T, s; None turns the guard off.
        t: time, s (moving obstacles; the memory's times).
        memory: the local-minimum memory of the previous tick (None: fresh).

    Returns:
        The command and its diagnostics, with the next tick's memory.
    """
    J = np.asarray(J, dtype=float)
    e = np.asarray(e, dtype=float)
    Q = np.asarray(Q, dtype=float)
    R = np.asarray(R, dtype=float)
    n = J.shape[1]
    memory = EscapeMemory() if memory is None else memory
    collision = collision_cost_and_gradient(
        spheres.centers,
        spheres.radii,
        spheres.jacobians,
        obstacles,
        w=config.w,
        k=config.k,
        influence_distance=config.influence_distance,
        t=t,
        lookahead=config.feedforward_lookahead if config.obstacle_feedforward else 0.0,
        margin=config.clearance_margin,
    )
    if position_limits is not None:
        limit_cost, limit_gradient, limit_hessian = joint_limit_cost_and_gradient(
            q,
            position_limits[0],
            position_limits[1],
            w=config.joint_limit_w,
            k=config.joint_limit_k,
            margin=config.joint_limit_margin,
        )
    else:
        limit_cost, limit_gradient, limit_hessian = 0.0, np.zeros(n), np.zeros((n, n))
    goal_error = float(e @ (Q * e))
    fade = goal_fade(goal_error, Q, config.goal_fade_radius)
    # The fade takes the static obstacles' cost A to their penetration term
    # Ψ: C = s·A + (1 − s)·Ψ + C_moving + C_lim. A moving obstacle keeps its
    # whole cost (it may come to the arm at rest at its goal), Ψ keeps a
    # sphere inside an inflated static obstacle from staying there, and the
    # joint limits keep theirs (a joint backs off a limit at the goal too).
    s = fade.scale
    faded = collision.cost - collision.moving_cost
    penetration = collision.penetration_cost
    collision_cost_faded = s * faded + (1.0 - s) * penetration + collision.moving_cost
    cost = collision_cost_faded + limit_cost
    # ∇C = s∇A + (1 − s)∇Ψ + ∇C_moving + (A − Ψ)·(ds/dV)·2JᵀQe, the last
    # part along the goal pull.
    pull = 2.0 * (faded - penetration) * fade.slope
    goal_gradient = J.T @ (Q * e) * (1.0 + pull)
    cost_gradient = (
        s * (collision.gradient - collision.moving_gradient)
        + (1.0 - s) * collision.penetration_gradient
        + collision.moving_gradient
        + limit_gradient
    )
    cost_hessian = (
        s * (collision.hessian - collision.moving_hessian)
        + (1.0 - s) * collision.penetration_hessian
        + collision.moving_hessian
        + limit_hessian
        + max(pull, 0.0) * ((J.T * Q) @ J)
    )
    gradient = goal_gradient + cost_gradient
    value = 0.5 * goal_error + cost
    magnitude_squared = max(goal_error + cost, 0.0)
    magnitude = math.sqrt(magnitude_squared)

    inverse_sqrt_R = 1.0 / np.sqrt(R)
    g_goal = inverse_sqrt_R * goal_gradient
    g_cost = inverse_sqrt_R * cost_gradient
    g_total = g_goal + g_cost
    kappa, rho = local_minimum_indicators(g_goal, g_cost, config.feedback_threshold)
    memory = _next_memory(
        memory,
        config,
        t=t,
        value=value,
        kappa=kappa,
        rho=rho,
        in_zone=cost > 0.0,
        error_norm=float(np.linalg.norm(e)),
    )
    target_weight = 1.0 if memory.status == STATUS_ESCAPING else 0.0
    if period is None or config.escape_ramp_time <= 0.0:
        weight = target_weight
    else:
        ramp = period / config.escape_ramp_time
        weight = float(
            np.clip(
                target_weight, memory.escape_weight - ramp, memory.escape_weight + ramp
            )
        )
    if memory.status != STATUS_ESCAPING and memory.side is None:
        weight = 0.0  # left the influence zone: nothing to fade out along
    direction = g_total
    if weight > 0.0 and float(np.linalg.norm(g_cost)) > 0.0:
        side = escape_direction(
            g_goal,
            g_cost,
            memory.side,
            follow_rate=config.escape_side_follow_rate,
        )
        memory = replace(memory, side=side)
        direction = (
            g_total - weight * config.escape_gain * float(np.linalg.norm(g_goal)) * side
        )
    memory = replace(
        memory,
        cost=cost,
        min_clearance=collision.min_clearance,
        escape_weight=weight,
    )

    direction_norm = float(np.linalg.norm(direction))
    if direction_norm > config.feedback_threshold and magnitude > 0.0:
        z = -(direction / direction_norm) * magnitude  # z = R^{1/2} u
        feedback_unguarded = inverse_sqrt_R * z
    else:
        feedback_unguarded = np.zeros(n)
    feedback = feedback_unguarded
    guard_scale = 1.0
    if (
        period is not None
        and config.step_fraction is not None
        and direction_norm > config.feedback_threshold
        and magnitude > 0.0
    ):
        H_hat = _scaled_hessian(J, Q, R, cost_hessian)
        scales, V = sampled_data_filter(
            H_hat,
            period * magnitude / direction_norm,
            config.step_fraction,
            config.guard_floor,
        )
        if np.any(scales < 1.0):
            z = -(magnitude / direction_norm) * (V @ (scales * (V.T @ direction)))
            feedback = inverse_sqrt_R * z
            guard_scale = float(np.linalg.norm(z)) / magnitude

    feedforward = np.zeros(n)
    if config.obstacle_feedforward and collision.rows.shape[0]:
        feedforward = obstacle_feedforward(
            collision.rows,
            collision.row_clearances,
            collision.row_rates,
            R,
            config.influence_distance,
            config.feedforward_damping,
            config.feedforward_lookahead,
        )
    approach_scale = 1.0
    if config.approach_speed_limit is not None and collision.rows.shape[0]:
        approach_scale = approach_speed_scale(
            collision.rows,
            collision.row_clearances,
            collision.row_rates,
            feedback,
            feedforward,
            config.approach_speed_limit,
            config.influence_distance,
        )
    if (
        config.approach_speed_limit is not None
        and period is not None
        and config.approach_release_time > 0.0
    ):
        # Falls at once (safety), rises at most 1/release_time per second.
        approach_scale = min(
            approach_scale,
            memory.approach_scale + period / config.approach_release_time,
        )
    memory = replace(memory, approach_scale=approach_scale)
    feedback = approach_scale * feedback
    achieved = float(feedback @ (R * feedback))
    residual = (
        (achieved - magnitude_squared) / magnitude_squared
        if magnitude_squared > 0
        else 0.0
    )
    return AvoidCommand(
        velocity=feedback + feedforward,
        feedback_unguarded=feedback_unguarded,
        feedback=feedback,
        guard_scale=guard_scale,
        approach_scale=approach_scale,
        feedforward=feedforward,
        magnitude_squared=magnitude_squared,
        value=value,
        cost=cost,
        collision_cost=collision_cost_faded,
        joint_limit_cost=limit_cost,
        gradient=gradient,
        goal_gradient=goal_gradient,
        cost_gradient=cost_gradient,
        residual=residual,
        min_clearance=collision.min_clearance,
        memory=memory,
    )
