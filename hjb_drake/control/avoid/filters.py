"""The avoidance law's safety filters on its feedback.

The sampled-data guard (``guard_mode_scales``: each eigenmode of the scaled
Gauss-Newton Hessian slowed so that one period does not overshoot it) and
the approach-speed limit (``approach_speed_scale``: a velocity damper on
every arm-obstacle pair). Both scale the feedback without turning it
against ∇P, so uᵀRu ≤ eᵀQe + C and dP/dt ≤ 0 still hold. Compiled
(numba: they run at every tick near an obstacle; ``hjb_drake.compiled``).
"""

from __future__ import annotations

import math

import numpy as np

from hjb_drake.compiled import compiled
from hjb_drake.control.hjb_kernel import jacobi_eigen

# The approach-speed limit's floor, as a fraction of ξ (approach_speed_scale).
APPROACH_CREEP = 0.02


@compiled
def scaled_hessian(J, Q, R, extra_hessian) -> np.ndarray:
    """Ĥ = R^{-1/2}(JᵀQJ + extra)R^{-1/2}, symmetrized."""
    n = J.shape[1]
    H_hat = np.empty((n, n))
    for a in range(n):
        for c in range(n):
            total = 0.0
            for i in range(J.shape[0]):
                total += J[i, a] * Q[i] * J[i, c]
            H_hat[a, c] = (
                (1.0 / math.sqrt(R[a]))
                * (total + extra_hessian[a, c])
                * (1.0 / math.sqrt(R[c]))
            )
    for a in range(n):
        for c in range(a + 1, n):
            mean = 0.5 * (H_hat[a, c] + H_hat[c, a])
            H_hat[a, c] = mean
            H_hat[c, a] = mean
    return H_hat


@compiled
def guard_mode_scales(
    H_hat, loop_gain_per_lambda: float, step_fraction: float, floor: float = 1.0
):
    """Returns the guard's mode-wise scales and modes.

    With Ĥ = V diag(λ) Vᵀ (λ ascending; ``hjb_kernel.jacobi_eigen``) and
    the held command acting on mode i as ``ĝ_i ↦ (1 − T c λ_i) ĝ_i`` over
    one period, mode i is scaled by ``min(1, step_fraction / (T c λ'_i))``,
    ``λ'_i = max(λ_i, floor·λ_max)``, so that none is overshot. ``floor =
    1`` scales every mode alike by the stiffest one (a pure slow-down that
    keeps the direction); smaller floors let soft modes (sliding along an
    obstacle) move faster than the stiff ones, while keeping a margin for
    the curvature the Gauss-Newton model misses (kinematic second
    derivatives, the distance's own curvature).

    Args:
        H_hat: the scaled Gauss-Newton Hessian Ĥ (n, n).
        loop_gain_per_lambda: T·c.
        step_fraction: the largest T c λ' allowed, in (0, 1].
        floor: in (0, 1], see above.

    Returns:
        ``(scales (n,), V (n, n))``.
    """
    n = H_hat.shape[0]
    rotated = np.eye(n)
    unsorted = jacobi_eigen(H_hat, rotated, True)
    order = np.argsort(unsorted)
    V = np.empty((n, n))
    lambdas = np.empty(n)
    for i in range(n):
        lambdas[i] = unsorted[order[i]]
        for k in range(n):
            V[k, i] = rotated[k, order[i]]
    stiffest = floor * max(lambdas[n - 1], 0.0)
    scales = np.ones(n)
    for i in range(n):
        # step_fraction / gain where the gain exceeds it, 1 elsewhere (no
        # division by a zero gain).
        gain = loop_gain_per_lambda * max(lambdas[i], stiffest)
        if gain > step_fraction:
            scales[i] = step_fraction / gain
    return scales, V


@compiled
def guarded_feedback(
    direction,
    magnitude,
    J,
    Q,
    R,
    cost_hessian,
    feedback_threshold,
    guarded,
    period,
    step_fraction,
    guard_floor,
    bound_margin,
):
    """Returns the HJB feedback ``u = −R^{-1/2}·G/‖G‖·magnitude`` before and
    after the sampled-data guard (``guard_mode_scales``, when `guarded`),
    and the guard's speed ratio; zero where ‖G‖ (at most
    `feedback_threshold`) or the magnitude vanishes (no 0/0). The
    eigendecomposition is skipped where T·c·‖Ĥ‖_F, a bound on every |λ|,
    is at most step_fraction·`bound_margin` (no mode can be scaled)."""
    n = direction.shape[0]
    inverse_sqrt_R = np.empty(n)
    for j in range(n):
        inverse_sqrt_R[j] = 1.0 / math.sqrt(R[j])
    squared = 0.0
    for j in range(n):
        squared += direction[j] * direction[j]
    direction_norm = math.sqrt(squared)
    unguarded = np.zeros(n)
    active = direction_norm > feedback_threshold and magnitude > 0.0
    if active:
        for j in range(n):
            unguarded[j] = inverse_sqrt_R[j] * (
                -(direction[j] / direction_norm) * magnitude
            )
    if not (guarded and active):
        return unguarded, unguarded, 1.0
    H_hat = scaled_hessian(J, Q, R, cost_hessian)
    loop_gain = period * magnitude / direction_norm
    frobenius = 0.0
    for a in range(n):
        for c in range(n):
            frobenius += H_hat[a, c] * H_hat[a, c]
    if guard_floor <= 1.0 and loop_gain * math.sqrt(frobenius) <= (
        step_fraction * bound_margin
    ):
        return unguarded, unguarded, 1.0
    scales, V = guard_mode_scales(H_hat, loop_gain, step_fraction, guard_floor)
    smallest = scales[0]
    for i in range(1, n):
        smallest = min(smallest, scales[i])
    if not smallest < 1.0:
        return unguarded, unguarded, 1.0
    # z = −(magnitude/‖G‖)·V diag(scales) Vᵀ G, u = R^{-1/2} z.
    modes = np.zeros(n)
    for i in range(n):
        for k in range(n):
            modes[i] += V[k, i] * direction[k]
        modes[i] *= scales[i]
    feedback = np.empty(n)
    z_squared = 0.0
    for k in range(n):
        z = 0.0
        for i in range(n):
            z += V[k, i] * modes[i]
        z = -(magnitude / direction_norm) * z
        z_squared += z * z
        feedback[k] = inverse_sqrt_R[k] * z
    return unguarded, feedback, math.sqrt(z_squared) / magnitude


@compiled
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
    if rows.shape[0] == 0:
        return 1.0
    n = rows.shape[1]
    scale = 1.0
    for i in range(rows.shape[0]):
        closing = 0.0
        for j in range(n):
            closing += rows[i, j] * feedback[j]
        closing = -closing
        if not closing > 0.0:
            continue
        fraction = min(max(clearances[i], 0.0), influence_distance) / influence_distance
        ahead = 0.0
        for j in range(n):
            ahead += rows[i, j] * feedforward[j]
        budget = speed_limit * max(fraction, APPROACH_CREEP) + ahead + rates[i]
        scale = min(scale, max(budget, 0.0) / closing)
    return scale
