"""Target paths: where the end effector should be at time t, and how fast
that moves (pure numpy; the target systems and the pre-flight checks share
them)."""

from __future__ import annotations

import numpy as np

from hjb_drake.task_space import make_pose, normalized_quaternion


class FixedPath:
    """A constant pose with zero twist (the paper's Case I)."""

    def __init__(self, X_r):
        X_r = np.asarray(X_r, dtype=float).reshape(7)
        self._X_r = make_pose(X_r[:3], X_r[3:], name="target pose")

    def pose(self, t: float = 0.0) -> np.ndarray:
        """X_r = [p ; q_wxyz] (7,)."""
        return self._X_r.copy()

    def twist(self, t: float = 0.0) -> np.ndarray:
        return np.zeros(6)

    def check_times(self, duration: float, samples: int) -> np.ndarray:
        """Times at which a pre-flight check samples the path: one."""
        return np.zeros(1)


def plane_basis(normal) -> tuple[np.ndarray, np.ndarray]:
    """Returns orthonormal (a, b) spanning the plane with unit normal n, with
    a × b = n; a is W's x axis projected on the plane (y if x is normal)."""
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    reference = np.array([1.0, 0.0, 0.0])
    if abs(n @ reference) > 0.9:
        reference = np.array([0.0, 1.0, 0.0])
    a = reference - (reference @ n) * n
    a /= np.linalg.norm(a)
    return a, np.cross(n, a)


class CirclePath:
    """A point moving on a circle at constant angular speed, with a fixed
    orientation (the paper's Case II).

    ``p(t) = c + r (cos φ(t) a + sin φ(t) b)``, ``φ(t) = φ0 + ω t``, where
    (a, b) span the plane normal to n (see ``plane_basis``); the twist is its
    exact derivative ``[r ω (-sin φ a + cos φ b) ; 0]``.

    Args:
        center: c (3,), metres in W.
        radius: r, metres.
        angular_speed: ω, rad/s (positive turns about n by the right hand).
        normal: n (3,), the plane normal in W.
        quaternion_wxyz: the fixed orientation.
        phase: φ0, radians.
    """

    def __init__(
        self, center, radius, angular_speed, normal, quaternion_wxyz, phase=0.0
    ):
        self._center = np.asarray(center, dtype=float).reshape(3)
        self._radius = float(radius)
        self._omega = float(angular_speed)
        self._phase = float(phase)
        self._a, self._b = plane_basis(normal)
        self._quaternion = normalized_quaternion(
            quaternion_wxyz, name="circle orientation"
        )

    def position(self, t: float) -> np.ndarray:
        phi = self._phase + self._omega * t
        return self._center + self._radius * (
            np.cos(phi) * self._a + np.sin(phi) * self._b
        )

    def velocity(self, t: float) -> np.ndarray:
        phi = self._phase + self._omega * t
        return (
            self._radius
            * self._omega
            * (-np.sin(phi) * self._a + np.cos(phi) * self._b)
        )

    def pose(self, t: float) -> np.ndarray:
        return np.concatenate([self.position(t), self._quaternion])

    def twist(self, t: float) -> np.ndarray:
        return np.concatenate([self.velocity(t), np.zeros(3)])

    def check_times(self, duration: float, samples: int) -> np.ndarray:
        """Times at which a pre-flight check samples the path: one turn
        (whatever the duration; t = 0 only when ω = 0)."""
        if self._omega == 0.0:
            return np.zeros(1)
        period = 2.0 * np.pi / abs(self._omega)
        return np.linspace(0.0, period, samples, endpoint=False)


def _finite_check_times(duration: float, period: float, samples: int) -> np.ndarray:
    """`samples` times over one period (or over the duration when shorter
    or when the path does not repeat)."""
    span = duration if period <= 0.0 else min(period, duration)
    if span <= 0.0:
        return np.zeros(1)
    return np.linspace(0.0, span, samples, endpoint=period <= 0.0 or span < period)


class EllipsePath:
    """A point moving on an ellipse at constant angular speed, with a fixed
    orientation; its centre and semi-axes may drift linearly in time (the
    paper's "time varying elliptical trajectory", Fig. 2 k-o).

    ``p(t) = c(t) + A(t) cos φ(t) a + B(t) sin φ(t) b``, ``φ(t) = φ0 + ω t``,
    ``c(t) = c0 + ċ t``, ``A(t) = A0 + Ȧ t``, ``B(t) = B0 + Ḃ t``, where a is
    the major axis (``major_axis`` projected on the plane normal to n, or
    ``plane_basis``'s first axis when None) and b = n × a. The twist is the
    exact derivative ``[ċ + (Ȧ cos φ - A ω sin φ) a + (Ḃ sin φ + B ω cos φ) b
    ; 0]``: the controllers' feed-forward.

    Args:
        center: c0 (3,), metres in W.
        semi_axes: (A0, B0), metres: along a, then along b.
        angular_speed: ω, rad/s (positive turns about n by the right hand).
        normal: n (3,), the plane normal in W.
        quaternion_wxyz: the fixed orientation.
        phase: φ0, radians, measured from a.
        major_axis: the direction of a in W (projected on the plane), or None.
        center_velocity: ċ (3,), m/s.
        semi_axes_rate: (Ȧ, Ḃ), m/s.
    """

    def __init__(
        self,
        center,
        semi_axes,
        angular_speed,
        normal,
        quaternion_wxyz,
        phase=0.0,
        major_axis=None,
        center_velocity=(0.0, 0.0, 0.0),
        semi_axes_rate=(0.0, 0.0),
    ):
        self._center = np.asarray(center, dtype=float).reshape(3)
        self._axes = np.asarray(semi_axes, dtype=float).reshape(2)
        self._omega = float(angular_speed)
        self._phase = float(phase)
        self._center_velocity = np.asarray(center_velocity, dtype=float).reshape(3)
        self._axes_rate = np.asarray(semi_axes_rate, dtype=float).reshape(2)
        n = np.asarray(normal, dtype=float).reshape(3)
        n = n / np.linalg.norm(n)
        if major_axis is None:
            self._a, self._b = plane_basis(n)
        else:
            a = np.asarray(major_axis, dtype=float).reshape(3)
            a = a - (a @ n) * n
            self._a = a / np.linalg.norm(a)
            self._b = np.cross(n, self._a)
        self._quaternion = normalized_quaternion(
            quaternion_wxyz, name="ellipse orientation"
        )

    @property
    def period(self) -> float:
        """2π/|ω| (0 when ω = 0)."""
        return 2.0 * np.pi / abs(self._omega) if self._omega != 0.0 else 0.0

    def semi_axes(self, t: float) -> np.ndarray:
        return self._axes + self._axes_rate * t

    def position(self, t: float) -> np.ndarray:
        phi = self._phase + self._omega * t
        A, B = self.semi_axes(t)
        return (
            self._center
            + self._center_velocity * t
            + A * np.cos(phi) * self._a
            + B * np.sin(phi) * self._b
        )

    def velocity(self, t: float) -> np.ndarray:
        phi = self._phase + self._omega * t
        A, B = self.semi_axes(t)
        dA, dB = self._axes_rate
        c, s = np.cos(phi), np.sin(phi)
        return (
            self._center_velocity
            + (dA * c - A * self._omega * s) * self._a
            + (dB * s + B * self._omega * c) * self._b
        )

    def pose(self, t: float) -> np.ndarray:
        return np.concatenate([self.position(t), self._quaternion])

    def twist(self, t: float) -> np.ndarray:
        return np.concatenate([self.velocity(t), np.zeros(3)])

    def check_times(self, duration: float, samples: int) -> np.ndarray:
        """Times at which a pre-flight check samples the path: one turn, or
        the whole duration when the ellipse drifts (it does not repeat)."""
        drifts = np.any(self._center_velocity != 0.0) or np.any(self._axes_rate != 0.0)
        period = 0.0 if drifts else self.period
        return _finite_check_times(duration, period, samples)


def _smoothstep(s: float) -> tuple[float, float]:
    """(3s² - 2s³, its derivative 6s - 6s²) on s in [0, 1]."""
    return s * s * (3.0 - 2.0 * s), 6.0 * s * (1.0 - s)


class PosePath:
    """Timed poses interpolated with Drake's ``PiecewisePose``: the position
    a cubic spline through the waypoints (C², at rest at the first and last),
    the orientation Drake's piecewise slerp with each segment's time eased by
    a smoothstep, so the angular velocity is continuous too (it passes zero
    at each waypoint, where a plain slerp would jump). Before the first time
    the path holds the first pose, after the last the last, both at rest.

    Args:
        times: strictly increasing waypoint times, s (at least two).
        poses: the waypoint poses, rows of [p ; q_wxyz] (7,).
    """

    def __init__(self, times, poses):
        # (Imported here: the rest of this module is pure numpy.)
        from pydrake.common.eigen_geometry import Quaternion
        from pydrake.math import RigidTransform
        from pydrake.trajectories import PiecewisePose

        self._times = np.asarray(times, dtype=float).reshape(-1)
        poses = np.asarray(poses, dtype=float).reshape(-1, 7)
        if self._times.size < 2 or self._times.size != poses.shape[0]:
            raise ValueError("a pose path needs at least two times, one per pose")
        if np.any(np.diff(self._times) <= 0.0):
            raise ValueError("a pose path's times must increase strictly")
        transforms = [
            RigidTransform(
                Quaternion(normalized_quaternion(X[3:], name="waypoint")), X[:3]
            )
            for X in poses
        ]
        self._trajectory = PiecewisePose.MakeCubicLinearWithEndLinearVelocity(
            list(self._times), transforms
        )
        self._position = self._trajectory.get_position_trajectory()
        self._velocity = self._position.MakeDerivative()
        self._orientation = self._trajectory.get_orientation_trajectory()

    @property
    def trajectory(self):
        """The ``PiecewisePose`` (its orientation before the easing)."""
        return self._trajectory

    @property
    def times(self) -> np.ndarray:
        return self._times.copy()

    def _eased(self, t: float) -> tuple[float, float]:
        """The slerp's time for t, and its derivative d(time)/dt."""
        times = self._times
        if t <= times[0]:
            return times[0], 0.0
        if t >= times[-1]:
            return times[-1], 0.0
        k = int(np.searchsorted(times, t, side="right")) - 1
        span = times[k + 1] - times[k]
        s, ds = _smoothstep((t - times[k]) / span)
        return times[k] + s * span, ds

    def position(self, t: float) -> np.ndarray:
        t = min(max(t, self._times[0]), self._times[-1])
        return np.asarray(self._position.value(t)).reshape(3)

    def velocity(self, t: float) -> np.ndarray:
        if t <= self._times[0] or t >= self._times[-1]:
            return np.zeros(3)
        return np.asarray(self._velocity.value(t)).reshape(3)

    def pose(self, t: float) -> np.ndarray:
        q = self._orientation.orientation(self._eased(t)[0])
        quaternion = np.array([q.w(), q.x(), q.y(), q.z()])
        return make_pose(self.position(t), quaternion, name="trajectory pose")

    def twist(self, t: float) -> np.ndarray:
        tau, rate = self._eased(t)
        omega = np.asarray(self._orientation.angular_velocity(tau)).reshape(3)
        return np.concatenate([self.velocity(t), rate * omega])

    def check_times(self, duration: float, samples: int) -> np.ndarray:
        """The waypoint times and `samples` more across the path (within
        the duration)."""
        end = min(duration, self._times[-1])
        times = np.concatenate([self._times, np.linspace(self._times[0], end, samples)])
        times = times[(times >= 0.0) & (times <= max(end, 0.0))]
        return np.unique(np.concatenate([[0.0], times]))
