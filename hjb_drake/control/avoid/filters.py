"""The avoidance law's safety filters on its feedback.

The sampled-data guard (``guard_mode_scales``: each eigenmode of the scaled
Gauss-Newton Hessian slowed so that one period does not overshoot it) and
the approach-speed limit (``approach_speed_scale``: a velocity damper on
every arm-obstacle pair). Both scale the feedback without turning it
against ∇P, so uᵀRu ≤ eᵀQe + C and dP/dt ≤ 0 still hold. Pure numpy.
"""

from __future__ import annotations

import numpy as np

# The approach-speed limit's floor, as a fraction of ξ (approach_speed_scale).
APPROACH_CREEP = 0.02

try:
    # numpy's own LAPACK ufunc behind ``np.linalg.eigh`` (lower triangle),
    # called directly as ``hjb_drake.control.laws`` does for the eigenvalues:
    # the same routine and numbers, without the public wrapper's checks (the
    # guard runs at every tick near an obstacle).
    from numpy.linalg._umath_linalg import eigh_lo as _eigh_lo

    def _eigh_lower(H):
        return _eigh_lo(H, signature="d->dd")

except ImportError:  # pragma: no cover (numpy without the private ufunc)
    _eigh_lower = np.linalg.eigh


def scaled_hessian(J, Q, R, extra_hessian) -> np.ndarray:
    """Ĥ = R^{-1/2}(JᵀQJ + extra)R^{-1/2}, symmetrized."""
    scale = 1.0 / np.sqrt(R)
    H = (J.T * Q) @ J + extra_hessian
    H_hat = scale[:, None] * H * scale[None, :]
    return 0.5 * (H_hat + H_hat.T)


def guard_mode_scales(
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
    lambdas, V = _eigh_lower(H_hat)
    lambdas = np.maximum(lambdas, floor * max(float(lambdas[-1]), 0.0))
    gains = loop_gain_per_lambda * lambdas
    # step_fraction / gain where the gain exceeds it, 1 elsewhere (no
    # division by a zero gain).
    scales = np.divide(
        step_fraction, gains, out=np.ones_like(gains), where=gains > step_fraction
    )
    return scales, V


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
    limited = closing > 0.0
    if not limited.any():
        return 1.0
    clearances = np.asarray(clearances, dtype=float)
    budget = (
        float(speed_limit)
        * np.maximum(
            np.minimum(np.maximum(clearances, 0.0), influence_distance)
            / influence_distance,
            APPROACH_CREEP,
        )
        + rows @ np.asarray(feedforward, dtype=float)
        + np.asarray(rates, dtype=float)
    )
    ratios = np.maximum(budget[limited], 0.0) / closing[limited]
    return float(min(1.0, np.min(ratios)))
