"""The moving-obstacle feed-forward of the avoidance law.

The joint velocity that cancels the approach of an obstacle's own motion
(like the tracking law's J⁺Ẋ_r), switched on smoothly before the obstacle
reaches the influence zone. Pure numpy.
"""

from __future__ import annotations

import numpy as np


def smoothstep(x) -> np.ndarray:
    """3x² − 2x³ of x clipped to [0, 1]."""
    x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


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
