"""The avoidance law's cost and potential, compiled (issue 15).

The one definition of the per-tick arithmetic of ``cost`` and of the
potential P in ``law`` (numba: they run at every tick):

* ``compact_support``: the compact-support exponential φ, φ', φ'' at one
  distance (``cost.compact_support_cost`` maps it over an array);
* ``watched_pairs``: the clearance of every (arm sphere, obstacle) pair,
  and the pairs the law watches (inside the influence distance, or for a
  moving obstacle reaching it within the look-ahead), with their unit
  normals and ∂d/∂t, obstacle by obstacle, spheres in order;
* ``pair_terms``: the watched pairs' rows ∂d/∂q = nᵀJ_b and the cost, its
  gradient and Gauss-Newton Hessian, the moving obstacles' part and the
  static ones' penetration term;
* ``joint_limit_terms``: the joint-limit cost C_lim and its derivatives;
* ``goal_fade_terms`` and ``potential``: the goal fade, and P = ½eᵀQe + C
  assembled from the terms above with its gradient parts and Hessian.

The signed distances are those of ``hjb_drake.geometry.shapes`` (numpy,
which the observer uses), point by point: the same formulas, the same
numbers to rounding (tests/test_avoid_kernels.py holds the two together).
"""

from __future__ import annotations

import math

import numpy as np

from hjb_drake.compiled import compiled

# ObstacleArrays' kind codes.
_SPHERE, _BOX = 0, 1


@compiled
def _in_frame(R, k, dx, dy, dz):
    # The offset (dx, dy, dz) in W expressed in obstacle k's frame O:
    # Σ_i d_i R[k, i, j].
    return (
        dx * R[k, 0, 0] + dy * R[k, 1, 0] + dz * R[k, 2, 0],
        dx * R[k, 0, 1] + dy * R[k, 1, 1] + dz * R[k, 2, 1],
        dx * R[k, 0, 2] + dy * R[k, 1, 2] + dz * R[k, 2, 2],
    )


@compiled
def _to_world(R, k, x, y, z, normals, row):
    # normals[row] = R_k·n_O.
    for i in range(3):
        normals[row, i] = x * R[k, i, 0] + y * R[k, i, 1] + z * R[k, i, 2]


@compiled
def _distance_and_normal(
    kind,
    k,
    dx,
    dy,
    dz,
    shapes,
    normals,
    row,
):
    """The signed distance to obstacle k of its kind of the point at
    (dx, dy, dz) from its centre, in W, and, when `row` >= 0, its unit
    outward gradient in W written into ``normals[row]``
    (``shapes.signed_distance_to_obstacle``'s conventions and fallbacks;
    `shapes`: ``ObstacleArrays.shape_arrays``). Scalars and indices only:
    it runs for every pair."""
    (
        sphere_radii,
        box_rotations,
        box_half_sizes,
        cylinder_rotations,
        cylinder_radii,
        cylinder_half_lengths,
    ) = shapes
    want_normal = row >= 0
    if kind == _SPHERE:
        norm = math.sqrt(dx * dx + dy * dy + dz * dz)
        if want_normal:
            if norm > 0.0:
                normals[row, 0] = dx / norm
                normals[row, 1] = dy / norm
                normals[row, 2] = dz / norm
            else:
                normals[row, 0], normals[row, 1], normals[row, 2] = 0.0, 0.0, 1.0
        return norm - sphere_radii[k]
    if kind == _BOX:
        R = box_rotations
        x, y, z = _in_frame(R, k, dx, dy, dz)
        ex = abs(x) - box_half_sizes[k, 0]
        ey = abs(y) - box_half_sizes[k, 1]
        ez = abs(z) - box_half_sizes[k, 2]
        ox, oy, oz = max(ex, 0.0), max(ey, 0.0), max(ez, 0.0)
        outside_norm = math.sqrt(ox * ox + oy * oy + oz * oz)
        # The face of the largest excess (the first of equal ones).
        largest, excess = 0, ex
        if ey > excess:
            largest, excess = 1, ey
        if ez > excess:
            largest, excess = 2, ez
        if want_normal:
            sx = 1.0 if x >= 0.0 else -1.0
            sy = 1.0 if y >= 0.0 else -1.0
            sz = 1.0 if z >= 0.0 else -1.0
            if outside_norm > 0.0:
                _to_world(
                    R,
                    k,
                    sx * ox / outside_norm,
                    sy * oy / outside_norm,
                    sz * oz / outside_norm,
                    normals,
                    row,
                )
            else:
                _to_world(
                    R,
                    k,
                    sx if largest == 0 else 0.0,
                    sy if largest == 1 else 0.0,
                    sz if largest == 2 else 0.0,
                    normals,
                    row,
                )
        return outside_norm if outside_norm > 0.0 else excess
    R = cylinder_rotations
    x, y, z = _in_frame(R, k, dx, dy, dz)
    r = math.sqrt(x * x + y * y)
    side = r - cylinder_radii[k]
    cap = abs(z) - cylinder_half_lengths[k]
    out_side, out_cap = max(side, 0.0), max(cap, 0.0)
    outside_norm = math.sqrt(out_side * out_side + out_cap * out_cap)
    if want_normal:
        if r > 0.0:
            radial_x, radial_y = x / r, y / r
        else:
            radial_x, radial_y = 1.0, 0.0
        axial = 1.0 if z >= 0.0 else -1.0
        if outside_norm > 0.0:
            _to_world(
                R,
                k,
                out_side * radial_x / outside_norm,
                out_side * radial_y / outside_norm,
                out_cap * axial / outside_norm,
                normals,
                row,
            )
        elif side >= cap:
            _to_world(R, k, radial_x, radial_y, 0.0, normals, row)
        else:
            _to_world(R, k, 0.0, 0.0, axial, normals, row)
    return outside_norm if outside_norm > 0.0 else max(side, cap)


@compiled
def _pair(o, b, points, centers, kinds, positions, shapes, normals, row):
    # _distance_and_normal of sphere centre b to obstacle o.
    return _distance_and_normal(
        kinds[o],
        positions[o],
        points[b, 0] - centers[o, 0],
        points[b, 1] - centers[o, 1],
        points[b, 2] - centers[o, 2],
        shapes,
        normals,
        row,
    )


@compiled
def watched_pairs(
    points,
    radii,
    kinds,
    positions,
    centers,
    velocities,
    moving,
    any_moving,
    shapes,
    influence_distance,
    lookahead,
    margin,
    reach_margin,
):
    """Returns the clearances d_bo = sd_o(p_b) − r_b (O, m) of the arm
    spheres (`points` (m, 3), `radii`) to the obstacles (an
    ``ObstacleArrays``' arrays, `centers` at the tick's time, `shapes` its
    ``shape_arrays``), and the
    watched pairs: obstacle and sphere indices, inflated clearances
    d − `margin`, unit normals (p, 3) and ∂d/∂t = −nᵀv (p,), obstacle by
    obstacle, spheres in order.

    Watched: d − margin < d_inf; for a moving obstacle, d − margin <
    d_inf + lookahead·max(−∂d/∂t, 0), looked at only for the obstacles
    with a pair below d_inf + max(lookahead, 0)·‖v‖·`reach_margin`.
    """
    m, count = points.shape[0], centers.shape[0]
    # Obstacle-major (O, m), as the loops run.
    clearances = np.empty((count, m))
    # Rates ∂d/∂t of the pairs of moving obstacles (0 for a static one).
    rates = np.zeros((count, m))
    normal = np.empty((1, 3))
    watched = np.zeros((count, m), dtype=np.bool_)
    total = 0
    for o in range(count):
        if kinds[o] == _SPHERE:
            # (The common kind, inline: a call per pair costs more than
            # its arithmetic.)
            radius = shapes[0][positions[o]]
            cx, cy, cz = centers[o, 0], centers[o, 1], centers[o, 2]
            for b in range(m):
                dx, dy, dz = points[b, 0] - cx, points[b, 1] - cy, points[b, 2] - cz
                clearances[o, b] = (
                    math.sqrt(dx * dx + dy * dy + dz * dz) - radius
                ) - radii[b]
        else:
            for b in range(m):
                clearances[o, b] = (
                    _pair(o, b, points, centers, kinds, positions, shapes, normal, -1)
                    - radii[b]
                )
        if any_moving:
            vx, vy, vz = velocities[o, 0], velocities[o, 1], velocities[o, 2]
            speed = math.sqrt(vx * vx + vy * vy + vz * vz)
            reach = influence_distance + max(lookahead, 0.0) * speed * reach_margin
            near = False
            for b in range(m):
                if clearances[o, b] - margin < reach:
                    near = True
                    break
            if not near:
                continue
        for b in range(m):
            threshold = influence_distance
            if any_moving:
                if moving[o]:
                    _pair(o, b, points, centers, kinds, positions, shapes, normal, 0)
                    rates[o, b] = -(
                        normal[0, 0] * vx + normal[0, 1] * vy + normal[0, 2] * vz
                    )
                threshold = influence_distance + lookahead * max(-rates[o, b], 0.0)
            if clearances[o, b] - margin < threshold:
                watched[o, b] = True
                total += 1
    obstacle_index = np.empty(total, dtype=np.int64)
    sphere_index = np.empty(total, dtype=np.int64)
    pair_clearances = np.empty(total)
    pair_normals = np.empty((total, 3))
    pair_rates = np.empty(total)
    i = 0
    for o in range(count):
        for b in range(m):
            if not watched[o, b]:
                continue
            _pair(o, b, points, centers, kinds, positions, shapes, pair_normals, i)
            obstacle_index[i] = o
            sphere_index[i] = b
            pair_clearances[i] = clearances[o, b] - margin
            pair_rates[i] = rates[o, b]
            i += 1
    return (
        clearances,
        obstacle_index,
        sphere_index,
        pair_clearances,
        pair_normals,
        pair_rates,
    )


@compiled
def compact_support(d, w, k, influence_distance):
    """φ(d), φ'(d), φ''(d) of the compact-support exponential
    (``cost.compact_support_cost``); a NaN distance gives zeros, as beyond
    d_inf."""
    D = influence_distance
    if d > 0.0 and d < D:
        a = 1.0 - d / D
        exp = w * math.exp(-k * d)
        return (
            exp * a * a,
            -exp * a * (k * a + 2.0 / D),
            exp * (k * k * a * a + 4.0 * k * a / D + 2.0 / (D * D)),
        )
    if d <= 0.0:
        slope = -w * (k + 2.0 / D)
        return w + slope * d, slope, 0.0
    return 0.0, 0.0, 0.0


@compiled
def compact_support_values(d, w, k, influence_distance):
    """``compact_support`` over a 1-D array: (φ, φ', φ'') arrays."""
    phi = np.empty(d.shape[0])
    dphi = np.empty(d.shape[0])
    ddphi = np.empty(d.shape[0])
    for i in range(d.shape[0]):
        phi[i], dphi[i], ddphi[i] = compact_support(d[i], w, k, influence_distance)
    return phi, dphi, ddphi


@compiled
def pair_terms(
    normals, jacobians, clearances, moving, w, k, influence_distance, stiffness
):
    """Returns, for the watched pairs (unit normals (p, 3), their spheres'
    Jacobians (p, 3, n), inflated clearances (p,), whether each pair's
    obstacle moves (p,)): the rows g = nᵀJ_b (p, n); C = Σ φ(d), ∇C = Σ
    φ'(d)·g and Σ φ''(d)·g gᵀ; the same three over the moving pairs; and
    the penetration term κ·Σ min(d, 0)², its gradient and Hessian, over the
    static pairs (κ = `stiffness`): the rows, then the nine sums in the
    order of ``cost.ClearanceTerms``' first fields."""
    p, n = jacobians.shape[0], jacobians.shape[2]
    rows = np.empty((p, n))
    cost, moving_cost, penetration_cost = 0.0, 0.0, 0.0
    gradient = np.zeros(n)
    moving_gradient = np.zeros(n)
    penetration_gradient = np.zeros(n)
    hessian = np.zeros((n, n))
    moving_hessian = np.zeros((n, n))
    penetration_hessian = np.zeros((n, n))
    for i in range(p):
        for c in range(n):
            rows[i, c] = (
                normals[i, 0] * jacobians[i, 0, c]
                + normals[i, 1] * jacobians[i, 1, c]
                + normals[i, 2] * jacobians[i, 2, c]
            )
        phi, dphi, ddphi = compact_support(clearances[i], w, k, influence_distance)
        cost += phi
        for a in range(n):
            gradient[a] += dphi * rows[i, a]
            weighted = rows[i, a] * ddphi
            for c in range(n):
                hessian[a, c] += weighted * rows[i, c]
        if moving[i]:
            moving_cost += phi
            for a in range(n):
                moving_gradient[a] += dphi * rows[i, a]
                weighted = rows[i, a] * ddphi
                for c in range(n):
                    moving_hessian[a, c] += weighted * rows[i, c]
        elif clearances[i] < 0.0:
            depth = clearances[i]
            penetration_cost += depth * depth
            for a in range(n):
                penetration_gradient[a] += 2.0 * stiffness * depth * rows[i, a]
                for c in range(n):
                    penetration_hessian[a, c] += rows[i, a] * rows[i, c]
    for a in range(n):
        for c in range(n):
            penetration_hessian[a, c] *= 2.0 * stiffness
    return (
        rows,
        cost,
        gradient,
        hessian,
        moving_cost,
        moving_gradient,
        moving_hessian,
        stiffness * penetration_cost,
        penetration_gradient,
        penetration_hessian,
    )


@compiled
def joint_limit_terms(q, lower, upper, w, k, margin):
    """C_lim = Σ_i φ(q_i − lower_i) + φ(upper_i − q_i) (φ of width
    `margin`), its gradient and the diagonal of its Hessian (n,); an
    infinite limit (or a distance that is not finite) contributes
    nothing."""
    n = q.shape[0]
    lower_cost, upper_cost = 0.0, 0.0
    gradient = np.empty(n)
    hessian_diagonal = np.empty(n)
    for i in range(n):
        to_lower = q[i] - lower[i] if math.isfinite(lower[i]) else math.inf
        to_upper = upper[i] - q[i] if math.isfinite(upper[i]) else math.inf
        if not math.isfinite(to_lower):
            to_lower = 2.0 * margin
        if not math.isfinite(to_upper):
            to_upper = 2.0 * margin
        phi_l, dphi_l, ddphi_l = compact_support(to_lower, w, k, margin)
        phi_u, dphi_u, ddphi_u = compact_support(to_upper, w, k, margin)
        lower_cost += phi_l
        upper_cost += phi_u
        gradient[i] = dphi_l - dphi_u
        hessian_diagonal[i] = ddphi_l + ddphi_u
    return lower_cost + upper_cost, gradient, hessian_diagonal


@compiled
def goal_fade_terms(goal_error, Q, radius):
    """The goal fade's scale s = V/(V + ε²) and slope ds/dV at V =
    `goal_error`, ε² = radius²·(the mean of Q's position weights);
    (1, 0) for radius <= 0 (``law.goal_fade``)."""
    if radius <= 0.0:
        return 1.0, 0.0
    epsilon_squared = radius * radius * ((Q[0] + Q[1] + Q[2]) / 3.0)
    total = goal_error + epsilon_squared
    return goal_error / total, epsilon_squared / (total * total)


@compiled
def potential(
    J,
    e,
    Q,
    fade_radius,
    cost,
    gradient,
    hessian,
    moving_cost,
    moving_gradient,
    moving_hessian,
    penetration_cost,
    penetration_gradient,
    penetration_hessian,
    limit_cost,
    limit_gradient,
    limit_hessian_diagonal,
):
    """P = ½eᵀQe + C with C = s·A + (1 − s)·Ψ + C_moving + C_lim (A the
    static obstacles' cost, Ψ their penetration term, s the goal fade):
    returns eᵀQe, P, C, the obstacles' part of C (faded), ∇P's pose part
    JᵀQe·(1 + pull) and cost part ∇C (n,), and C's Gauss-Newton Hessian
    (n, n) with the fade's pull along JᵀQJ (``law.potential_terms``), from
    the clearance terms (``pair_terms``) and the joint-limit terms."""
    rows, n = J.shape[0], J.shape[1]
    Qe = np.empty(rows)
    goal_error = 0.0
    for i in range(rows):
        Qe[i] = Q[i] * e[i]
        goal_error += e[i] * Qe[i]
    s, slope = goal_fade_terms(goal_error, Q, fade_radius)
    faded = cost - moving_cost
    collision_cost = s * faded + (1.0 - s) * penetration_cost + moving_cost
    total_cost = collision_cost + limit_cost
    # ∇C's part along the goal pull: (A − Ψ)·(ds/dV)·2JᵀQe.
    pull = 2.0 * (faded - penetration_cost) * slope
    goal_gradient = np.empty(n)
    cost_gradient = np.empty(n)
    cost_hessian = np.empty((n, n))
    for a in range(n):
        pulled = 0.0
        for i in range(rows):
            pulled += J[i, a] * Qe[i]
        goal_gradient[a] = pulled * (1.0 + pull)
        cost_gradient[a] = (
            s * (gradient[a] - moving_gradient[a])
            + (1.0 - s) * penetration_gradient[a]
            + moving_gradient[a]
            + limit_gradient[a]
        )
        for c in range(n):
            cost_hessian[a, c] = (
                s * (hessian[a, c] - moving_hessian[a, c])
                + (1.0 - s) * penetration_hessian[a, c]
                + moving_hessian[a, c]
            )
        cost_hessian[a, a] += limit_hessian_diagonal[a]
    if not pull <= 0.0:  # (a zero term otherwise; NaN stays NaN)
        for a in range(n):
            for c in range(n):
                weighted = 0.0
                for i in range(rows):
                    weighted += J[i, a] * Q[i] * J[i, c]
                cost_hessian[a, c] += pull * weighted
    return (
        goal_error,
        0.5 * goal_error + total_cost,
        total_cost,
        collision_cost,
        goal_gradient,
        cost_gradient,
        cost_hessian,
    )


@compiled
def min_clearance(points, radii, kinds, positions, centers, shapes):
    """The smallest clearance sd_o(p_b) − r_b over every (arm sphere,
    obstacle) pair (``_distance_and_normal`` without normals): a planner's
    state check, one call per state. +inf with no obstacles."""
    best = np.inf
    normals = np.empty((1, 3))
    for o in range(centers.shape[0]):
        for b in range(points.shape[0]):
            d = _pair(o, b, points, centers, kinds, positions, shapes, normals, -1)
            d -= radii[b]
            best = min(best, d)
    return best


@compiled
def min_pair_gap(points, radii, pairs):
    """The smallest gap ‖p_i − p_j‖ − r_i − r_j over the sphere index
    `pairs` (P, 2): the arm's clearance to itself in its sphere cover.
    +inf with no pairs."""
    best = np.inf
    for k in range(pairs.shape[0]):
        i, j = pairs[k, 0], pairs[k, 1]
        dx = points[i, 0] - points[j, 0]
        dy = points[i, 1] - points[j, 1]
        dz = points[i, 2] - points[j, 2]
        gap = math.sqrt(dx * dx + dy * dy + dz * dz) - radii[i] - radii[j]
        best = min(best, gap)
    return best
