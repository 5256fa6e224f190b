"""A joint path with a time law within velocity and acceleration limits
(``TimedPath``, ``time_parameterize``, ``densify_path``): what a planned
path is followed along, by the planning baselines and by the hybrid reach
supervisor."""

from __future__ import annotations

import bisect
import functools
import itertools
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TimedPath:
    """A joint path with a time law: q(t) moves along the straight segment
    between vertices j and j+1 with constant path acceleration, from path
    speed ``speeds[j]`` at ``times[j]`` to ``speeds[j+1]`` at ``times[j+1]``
    (path speed = joint-space Euclidean speed, rad/s)."""

    # Vertex times (M,), s; times[0] = 0.
    times: np.ndarray
    # Vertices (M, n), rad.
    positions: np.ndarray
    # Path speed at each vertex (M,), rad/s; zero at both ends.
    speeds: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    @property
    def start(self) -> np.ndarray:
        return self.positions[0].copy()

    @property
    def end(self) -> np.ndarray:
        return self.positions[-1].copy()

    @functools.cached_property
    def _vertex_lists(self) -> tuple[list, list]:
        # The vertex times and speeds as Python floats, for `sample` at one
        # time (a follower samples the path twice a control step).
        return self.times.tolist(), self.speeds.tolist()

    def sample(self, t) -> np.ndarray:
        """q at each time in t ((K,) -> (K, n); a scalar -> (n,)), held at the
        ends outside [0, duration]."""
        if isinstance(t, float | int) and self.positions.shape[0] > 1:
            return self._sample_at(float(t))
        scalar = np.ndim(t) == 0
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration)
        if self.positions.shape[0] == 1:
            q = np.repeat(self.positions, t.size, axis=0)
            return q[0] if scalar else q
        j = np.clip(
            np.searchsorted(self.times, t, side="right") - 1, 0, self.times.size - 2
        )
        dt = self.times[j + 1] - self.times[j]
        tau = t - self.times[j]
        accel = np.where(
            dt > 0, (self.speeds[j + 1] - self.speeds[j]) / np.where(dt > 0, dt, 1), 0
        )
        s = self.speeds[j] * tau + 0.5 * accel * tau * tau
        delta = self.positions[j + 1] - self.positions[j]
        length = np.linalg.norm(delta, axis=1)
        fraction = np.where(length > 0, s / np.where(length > 0, length, 1.0), 0.0)
        q = self.positions[j] + np.clip(fraction, 0.0, 1.0)[:, None] * delta
        return q[0] if scalar else q

    def _sample_at(self, t: float) -> np.ndarray:
        """`sample` at one time, in Python floats where the array path works
        on one-element arrays: the same operations in the same order, so the
        same numbers (tests/test_baseline_rrt_kdl.py compares them)."""
        times, speeds = self._vertex_lists
        t = min(max(t, 0.0), times[-1])
        j = min(max(bisect.bisect_right(times, t) - 1, 0), len(times) - 2)
        dt = times[j + 1] - times[j]
        tau = t - times[j]
        accel = (speeds[j + 1] - speeds[j]) / dt if dt > 0 else 0.0
        s = speeds[j] * tau + 0.5 * accel * tau * tau
        # (The segment as a one-row array: its length is the array path's
        # row reduction.)
        delta = self.positions[j + 1 : j + 2] - self.positions[j : j + 1]
        length = float(np.sqrt(np.add.reduce(delta * delta, axis=1))[0])
        fraction = s / length if length > 0 else 0.0
        return self.positions[j] + min(max(fraction, 0.0), 1.0) * delta[0]


def densify_path(waypoints, max_step: float) -> np.ndarray:
    """Subdivides every segment of a joint polyline into equal pieces no
    longer than ``max_step`` (rad, Euclidean); the original vertices stay, so
    the polyline itself is unchanged."""
    waypoints = np.asarray(waypoints, dtype=float)
    points = [waypoints[0]]
    for a, b in itertools.pairwise(waypoints):
        length = float(np.linalg.norm(b - a))
        if length == 0.0:
            continue
        pieces = max(1, int(np.ceil(length / max_step)))
        for k in range(1, pieces + 1):
            points.append(a + (b - a) * (k / pieces))
    return np.array(points)


def time_parameterize(
    waypoints,
    velocity_limits,
    acceleration_limits,
    *,
    max_step: float = 0.01,
    period: float | None = None,
) -> TimedPath:
    """Times a joint polyline within joint velocity and acceleration limits.

    The polyline is subdivided into pieces of at most ``max_step`` rad; the
    path speed ṡ at each vertex is capped by the velocity limits of the
    adjacent pieces (ṡ |d_i| <= v_i, d the unit direction), by the corner
    (the direction change Δd over a piece of length h needs ṡ² |Δd_i| / h <=
    a_i, and, with a control ``period`` T, ṡ |Δd_i| / T <= a_i: a follower
    sampling at T sees the corner as a velocity step within one period) and
    by zero at both ends; a forward and a backward pass then apply
    the tangential acceleration limit (ṡ_{j+1}² <= ṡ_j² + 2 a_s h with a_s =
    min_i a_i / |d_i|), and each piece takes 2h / (ṡ_j + ṡ_{j+1}).

    Args:
        waypoints: (M, n) joint positions, the path's vertices.
        velocity_limits: (n,) rad/s, positive.
        acceleration_limits: (n,) rad/s², positive.
        max_step: the longest piece, rad.
        period: the follower's sampling period, s (None: no corner term for
            it).

    Returns:
        The TimedPath (a single vertex, duration 0, when the path has no
        length).
    """
    points = densify_path(waypoints, max_step)
    v = np.asarray(velocity_limits, dtype=float)
    a = np.asarray(acceleration_limits, dtype=float)
    if points.shape[0] < 2:
        return TimedPath(np.zeros(1), points[:1].copy(), np.zeros(1))
    delta = np.diff(points, axis=0)
    lengths = np.linalg.norm(delta, axis=1)
    directions = delta / lengths[:, None]
    with np.errstate(divide="ignore"):
        speed_cap = np.min(v / np.abs(directions), axis=1)  # per piece
        accel_cap = np.min(a / np.abs(directions), axis=1)
    cap = np.empty(points.shape[0])
    cap[0] = cap[-1] = 0.0
    turn = np.abs(directions[1:] - directions[:-1])  # (M-2, n)
    h = 0.5 * (lengths[1:] + lengths[:-1])
    with np.errstate(divide="ignore"):
        corner_cap = np.min(np.sqrt(a * h[:, None] / turn), axis=1)
        if period is not None:
            corner_cap = np.minimum(corner_cap, np.min(a * period / turn, axis=1))
    cap[1:-1] = np.minimum(np.minimum(speed_cap[1:], speed_cap[:-1]), corner_cap)
    return _profile(points, lengths, cap, accel_cap)


def _profile(points, lengths, cap, accel_cap) -> TimedPath:
    """The forward-backward pass: the fastest vertex speeds under the caps
    and the tangential acceleration limit, and the times they give."""
    speeds = cap.copy()
    for j in range(lengths.size):
        speeds[j + 1] = min(
            speeds[j + 1], np.sqrt(speeds[j] ** 2 + 2.0 * accel_cap[j] * lengths[j])
        )
    for j in range(lengths.size - 1, -1, -1):
        speeds[j] = min(
            speeds[j], np.sqrt(speeds[j + 1] ** 2 + 2.0 * accel_cap[j] * lengths[j])
        )
    durations = 2.0 * lengths / (speeds[:-1] + speeds[1:])
    times = np.concatenate([[0.0], np.cumsum(durations)])
    return TimedPath(times, points, speeds)
