"""The avoidance law's cost C = C_obs + C_lim and its derivatives.

The compact-support exponential φ, the whole-arm clearance cost C_obs (every
arm sphere against every obstacle, with its gradient, Gauss-Newton Hessian,
moving and penetration parts), the penetration stiffness, and the
joint-limit cost C_lim. The clearance cost's pairs are computed by the
compiled ``cost_kernel`` (every pair's clearance; the normals and
rows only of the pairs inside the influence distance, or reaching it
within the look-ahead); the rest is numpy.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from hjb_drake.control.avoid.cost_kernel import (
    compact_support_values,
    joint_limit_terms,
    pair_terms,
    watched_pairs,
)
from hjb_drake.geometry.shapes import ObstacleArrays, as_obstacle_arrays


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
    phi, dphi, ddphi = compact_support_values(
        np.ascontiguousarray(d.reshape(-1)),
        float(w),
        float(k),
        float(influence_distance),
    )
    return phi.reshape(d.shape), dphi.reshape(d.shape), ddphi.reshape(d.shape)


class ClearanceTerms(NamedTuple):
    """The whole-arm collision cost at one configuration and time (a named
    tuple: one is built at every tick)."""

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
        return float(self.clearances.min()) if self.clearances.size else math.inf


def clearance_cost_and_gradient(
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
    num_joints: int | None = None,
) -> ClearanceTerms:
    """Returns the whole-arm collision cost, its gradient and Gauss-Newton
    Hessian.

    ``d_bo = sd_o(p_b) − r_b`` for arm sphere b (centre p_b, radius r_b) and
    obstacle o with signed distance sd_o; ``C = Σ φ(d_bo − margin)`` (see
    ``compact_support_cost``) and ``∇C = Σ φ'(d_bo − margin) J_bᵀ n_bo``:
    the cost sees every obstacle inflated by `margin`, while the clearances
    returned are the true d_bo.

    Args:
        centers: arm sphere centres in W (m, 3), or a function of no
            arguments returning them, called only if there is an obstacle
            (``ArmSpheres.at`` defers them).
        radii: their radii (m,).
        jacobians: translational Jacobians of the centres (m, 3, n), or a
            function of sphere indices (sorted, unique) returning theirs
            (k, 3, n), called only if some pair is watched and only for the
            watched spheres (then give `num_joints`; ``SphereSet.jacobians_of``
            is one).
        obstacles: spheres (``center``, ``radius``), ``BoxShape`` or
            ``CylinderShape`` (``hjb_drake.geometry.shapes``), each with an
            optional ``velocity``; or those packed once into
            ``ObstacleArrays`` (``shapes.pack_obstacles``; a list is packed
            on every call).
        w, k, influence_distance: the cost's parameters.
        t: time, s (moving obstacles are at c0 + v·t).
        lookahead: s; pairs an obstacle's motion brings inside the influence
            distance within this time are also returned as rows (for the
            feed-forward), though they have no cost yet.
        margin: m, the safety margin the obstacles are inflated by.
        num_joints: n, when `jacobians` is a function.

    Returns:
        The cost terms (``row_clearances`` are the inflated d − margin, as
        the feed-forward compares them with the influence distance).
    """
    radii = np.asarray(radii, dtype=float).reshape(-1)
    if not callable(jacobians):
        jacobians = np.asarray(jacobians, dtype=float)
        num_joints = jacobians.shape[2]
    n = int(num_joints)
    packed = as_obstacle_arrays(obstacles)
    if packed.count == 0:
        # No obstacle, no pair: no centre is needed.
        return _no_pairs(np.zeros((radii.size, 0)), n)
    centers = np.asarray(centers() if callable(centers) else centers, dtype=float)
    clearances, o_watched, b_watched, d_watched, pair_normals, rates_watched = (
        watched_pair_arrays(
            packed,
            centers,
            radii,
            t=t,
            influence_distance=influence_distance,
            lookahead=lookahead,
            margin=margin,
        )
    )
    if b_watched.size == 0:
        return _no_pairs(clearances, n)
    # ∂d/∂q = nᵀ J_b for each watched pair (p, n); the Jacobians of the
    # watched spheres alone.
    if callable(jacobians):
        spheres = b_watched.tolist()
        if all(a < b for a, b in itertools.pairwise(spheres)):
            # Each watched sphere once, in order (always so with one
            # obstacle): `np.unique` would return them as they are, and the
            # identity as the rows.
            pair_jacobians = np.asarray(jacobians(b_watched), dtype=float)
        else:
            watched_spheres, sphere_rows = np.unique(b_watched, return_inverse=True)
            pair_jacobians = np.asarray(jacobians(watched_spheres), dtype=float)[
                sphere_rows
            ]
    else:
        pair_jacobians = jacobians[b_watched]
    # The rows, then the sums in ClearanceTerms' order (cost_kernel).
    rows, *sums = pair_terms(
        pair_normals,
        np.ascontiguousarray(pair_jacobians),
        d_watched,
        packed.moving[o_watched],
        float(w),
        float(k),
        float(influence_distance),
        penetration_stiffness(w, k, influence_distance, margin),
    )
    return ClearanceTerms(
        *sums,
        clearances=clearances,
        rows=rows,
        row_clearances=d_watched,
        row_rates=rates_watched,
    )


def watched_pair_arrays(
    packed: ObstacleArrays,
    centers,
    radii,
    *,
    t: float,
    influence_distance: float,
    lookahead: float,
    margin: float,
):
    """Every (arm sphere, obstacle) pair's clearance (m, O) and the watched
    pairs (``cost_kernel.watched_pairs``, one compiled call): their
    obstacle and sphere indices, inflated clearances, unit normals (p, 3)
    and ∂d/∂t, obstacle by obstacle, spheres in order; the spheres' centres
    (m, 3) and radii (m,) at time `t`."""
    clearances, *pairs = watched_pairs(
        np.ascontiguousarray(np.asarray(centers, dtype=float).reshape(-1, 3)),
        np.asarray(radii, dtype=float).reshape(-1),
        packed.kinds,
        packed.positions,
        packed.centers_at(t),
        packed.velocities_at(t),
        packed.moving,
        packed.any_moving,
        packed.shape_arrays,
        float(influence_distance),
        float(lookahead),
        float(margin),
        _REACH_BOUND_MARGIN,
    )
    return (clearances.T, *pairs)  # (m, O): as ClearanceTerms keeps them


# The candidate pairs of a moving obstacle are taken with this margin on
# lookahead·‖v‖ (≥ lookahead·|nᵀv| up to rounding).
_REACH_BOUND_MARGIN = 1.0 + 1e-9


def _no_pairs(clearances, n: int) -> ClearanceTerms:
    """The terms where no pair is watched: all zero, the clearances (m, O)
    kept."""
    return ClearanceTerms(
        cost=0.0,
        gradient=np.zeros(n),
        hessian=np.zeros((n, n)),
        moving_cost=0.0,
        moving_gradient=np.zeros(n),
        moving_hessian=np.zeros((n, n)),
        penetration_cost=0.0,
        penetration_gradient=np.zeros(n),
        penetration_hessian=np.zeros((n, n)),
        clearances=clearances,
        rows=np.zeros((0, n)),
        row_clearances=np.zeros(0),
        row_rates=np.zeros(0),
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


def clearance_cost(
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
    differences; same arguments as ``clearance_cost_and_gradient``."""
    centers = np.asarray(centers, dtype=float).reshape(-1, 3)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    sd = as_obstacle_arrays(obstacles).distances(centers, t).values
    phi = compact_support_cost(sd - radii - margin, w, k, influence_distance)[0]
    return float(np.sum(phi))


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
    cost, gradient, hessian_diagonal = joint_limit_terms(
        np.asarray(q, dtype=float),
        np.asarray(lower, dtype=float),
        np.asarray(upper, dtype=float),
        float(w),
        float(k),
        float(margin),
    )
    return cost, gradient, np.diag(hessian_diagonal)
