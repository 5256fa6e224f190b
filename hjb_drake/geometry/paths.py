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
