"""Scripted obstacle motion: a centre that passes timed waypoints.

An obstacle's centre at time t is ``center + velocity·t + s(t)``
(``hjb_drake.geometry.obstacles.center``), where s is its script: the
waypoints' offsets interpolated in time by Drake's ``PiecewisePolynomial``,
piecewise linear (``FirstOrderHold``: the obstacle moves at a constant
velocity from waypoint to waypoint) or a cubic spline with continuous second
derivatives that starts and ends at rest (C², for a smooth feed-forward).
Before the first waypoint's time the offset is the first waypoint's, after the
last one's the last's, and the script's velocity is zero there.

With ``center`` and ``velocity`` left at zero, the waypoints are positions in
W. The script's velocity ṡ(t) is exact (the polynomial's derivative): the
law's cost takes it as the obstacle's velocity, as it does a constant one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

# The interpolations a script may use.
INTERPOLATIONS = ("linear", "cubic")


@dataclass(frozen=True, eq=False)
class WaypointMotion:
    """The offset s(t) of an obstacle's centre through timed waypoints.

    Attributes:
        times: the waypoints' times (K,), s, strictly increasing, K ≥ 2.
        offsets: the centre's offsets at those times (K, 3), m.
        interpolation: ``"linear"`` or ``"cubic"`` (see the module).
    """

    times: np.ndarray
    offsets: np.ndarray
    interpolation: str = "linear"

    def __post_init__(self) -> None:
        times = np.asarray(self.times, dtype=float).reshape(-1)
        offsets = np.asarray(self.offsets, dtype=float).reshape(-1, 3)
        if times.size < 2 or offsets.shape[0] != times.size:
            raise ValueError(
                f"a waypoint script needs two or more waypoints, each with a "
                f"time and an offset; got {times.size} times and "
                f"{offsets.shape[0]} offsets"
            )
        if np.any(np.diff(times) <= 0.0):
            raise ValueError(f"waypoint times must increase strictly, got {times}")
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(
                f"interpolation must be one of {', '.join(INTERPOLATIONS)}, "
                f"got {self.interpolation!r}"
            )
        if self.interpolation == "linear":
            path = PiecewisePolynomial.FirstOrderHold(times, offsets.T)
        else:
            rest = np.zeros(3)
            path = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
                times, offsets.T, rest, rest
            )
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "offsets", offsets)
        object.__setattr__(self, "_path", path)
        object.__setattr__(self, "_rate", path.derivative(1))

    @property
    def start_time(self) -> float:
        return float(self.times[0])

    @property
    def end_time(self) -> float:
        return float(self.times[-1])

    def offset(self, t: float) -> np.ndarray:
        """s(t) (3,), m: held at the first and the last waypoint outside
        their times."""
        t = min(max(float(t), self.start_time), self.end_time)
        return self._path.value(t).reshape(3)

    def rate(self, t: float) -> np.ndarray:
        """ṡ(t) (3,), m/s: zero outside the waypoints' times (and, for a
        linear script, the next segment's at a waypoint)."""
        t = float(t)
        if t < self.start_time or t >= self.end_time:
            return np.zeros(3)
        return self._rate.value(t).reshape(3)

    def max_speed(self) -> float:
        """The largest ‖ṡ‖ over the script, m/s (exact: a cubic segment's
        velocity is quadratic in time, so ‖ṡ‖² peaks at a segment's end or
        where its derivative, a cubic, vanishes)."""
        if self.interpolation == "linear":
            steps = np.diff(self.offsets, axis=0) / np.diff(self.times)[:, None]
            return float(np.max(np.linalg.norm(steps, axis=1)))
        best = 0.0
        for a, b, coefficients in self._rate_quadratics():
            # ‖ṡ‖² as a polynomial in τ = t − a, and where it is stationary.
            square = sum(np.polymul(c, c) for c in coefficients)
            candidates = [0.0, b - a, *_real_roots_in(np.polyder(square), b - a)]
            best = max(best, max(np.polyval(square, tau) for tau in candidates))
        return float(np.sqrt(best))

    def extent(self) -> float:
        """The largest |offset| component over the script, m (a linear
        script's is a waypoint's; a cubic one's may overshoot them, at a
        zero of the component's rate)."""
        extent = float(np.max(np.abs(self.offsets)))
        if self.interpolation == "linear":
            return extent
        for a, b, coefficients in self._rate_quadratics():
            for coefficient in coefficients:
                for tau in _real_roots_in(coefficient, b - a):
                    extent = max(extent, float(np.max(np.abs(self.offset(a + tau)))))
        return extent

    def _rate_quadratics(self):
        """Each segment's (start, end, [ṡ_x, ṡ_y, ṡ_z] as quadratics in
        τ = t − start): fitted through three of its points (exact)."""
        for a, b in zip(self.times[:-1], self.times[1:], strict=True):
            taus = np.array([0.0, 0.5, 1.0]) * (b - a)
            # (The polynomial's own values: the end's too, not rate()'s 0.)
            rates = np.array([self._rate.value(a + tau).reshape(3) for tau in taus])
            yield a, b, [np.polyfit(taus, rates[:, i], 2) for i in range(3)]


def _real_roots_in(polynomial, length: float) -> list[float]:
    """The real roots of `polynomial` (numpy's order) in [0, length]."""
    polynomial = np.trim_zeros(np.asarray(polynomial, dtype=float), "f")
    if polynomial.size < 2:
        return []
    roots = np.roots(polynomial)
    real = roots[np.abs(roots.imag) <= 1e-9 * max(1.0, length)].real
    return [float(r) for r in real if 0.0 <= r <= length]


def waypoint_motion(waypoints: Sequence, interpolation: str = "linear"):
    """The ``WaypointMotion`` of a scenario obstacle's ``waypoints``
    (``ObstacleWaypoint`` entries: ``time`` and ``offset``), or None when
    it has none."""
    if not waypoints:
        return None
    return WaypointMotion(
        times=np.array([w.time for w in waypoints], dtype=float),
        offsets=np.array([w.offset for w in waypoints], dtype=float).reshape(-1, 3),
        interpolation=interpolation,
    )
