"""Command latency, estimated from what the arm does: a pure function.

A controller that knows the commands it sent can tell how late they act:
the arm's displacement over the last period, (q_k - q_{k-1}) / T, is the
command that acted over it, u_{k-1-L} for a latency of L periods (exactly
for an ideal velocity-tracking arm; on the dynamic plant the servo's lag
behind its reference adds about a period, and shows in the positions, not
in the measured velocities). ``update_latency_estimate`` keeps a smoothed
squared mismatch between that displacement rate and each candidate
u_{k-1-j}, j = 0 .. MAX - 1, moves its estimate to the best candidate only
when that one is clearly better (hysteresis: a steady command, which
matches every candidate alike, does not move it), and refines it between
candidates (a lag is rarely a whole number of periods).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

# Weight of the past in the smoothed mismatch (per tick: a memory of about
# ten ticks).
SMOOTHING = 0.9
# The estimate moves to a candidate whose mismatch is below this fraction of
# the current one's.
HYSTERESIS = 0.5


class LatencyEstimate(NamedTuple):
    """The estimate after one tick."""

    # The best whole candidate, control periods.
    periods: int
    # The smoothed squared mismatch of each candidate j (MAX,).
    mismatch: np.ndarray
    # The latency refined between the candidates, periods (the minimum of
    # the parabola through the best candidate's mismatch and its
    # neighbours'; a servo's lag is a fraction of a period).
    fractional: float


def update_latency_estimate(
    sent, measured_velocity, mismatch, periods: int
) -> LatencyEstimate:
    """One tick of the estimate.

    Args:
        sent: the last MAX commands sent (MAX, n), oldest first (the last
            row is u_{k-1}).
        measured_velocity: how fast the arm moved over the last period,
            (q_k - q_{k-1}) / T (n,).
        mismatch: the smoothed mismatch of the previous tick (MAX,).
        periods: the previous estimate.

    Returns:
        The new estimate and mismatch.
    """
    sent = np.asarray(sent, dtype=float)
    difference = sent[::-1] - np.asarray(measured_velocity, dtype=float)
    squared = np.einsum("ij,ij->i", difference, difference)
    mismatch = SMOOTHING * np.asarray(mismatch, dtype=float) + (1.0 - SMOOTHING) * (
        squared
    )
    best = int(np.argmin(mismatch))
    if mismatch[best] < HYSTERESIS * mismatch[periods]:
        periods = best
    return LatencyEstimate(periods, mismatch, _refined(mismatch, periods))


def _refined(mismatch, j: int) -> float:
    """The parabola's minimum through candidates j - 1, j, j + 1, within
    half a period of j (j itself at either end or without curvature)."""
    if not 0 < j < mismatch.size - 1:
        return float(j)
    left, centre, right = (float(m) for m in mismatch[j - 1 : j + 2])
    curvature = left - 2.0 * centre + right
    if not curvature > 0.0:
        return float(j)
    return j + min(max(0.5 * (left - right) / curvature, -0.5), 0.5)
