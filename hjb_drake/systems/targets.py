"""Target sources: what the end effector should be at, and how fast it moves."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from hjb_drake.task_space import make_pose, normalized_quaternion


class FixedPoseSource(LeafSystem):
    """A constant target pose with zero twist (the paper's Case I).

    .. pydrake_system::

        name: FixedPoseSource
        output_ports:
        - desired_pose
        - desired_twist

    Ports:
        desired_pose (7): X_r = [p ; q_wxyz] in W.
        desired_twist (6): zeros.

    Args:
        X_r: the target pose vector; its quaternion is validated.
    """

    def __init__(self, X_r):
        super().__init__()
        X_r = np.asarray(X_r, dtype=float).reshape(7)
        self._X_r = make_pose(X_r[:3], X_r[3:], name="target pose")
        self.DeclareVectorOutputPort(
            "desired_pose", BasicVector(7), self._calc_pose, {self.nothing_ticket()}
        )
        self.DeclareVectorOutputPort(
            "desired_twist", BasicVector(6), self._calc_twist, {self.nothing_ticket()}
        )

    @property
    def pose(self) -> np.ndarray:
        return self._X_r.copy()

    def _calc_pose(self, context, output) -> None:
        output.SetFromVector(self._X_r)

    def _calc_twist(self, context, output) -> None:
        output.SetFromVector(np.zeros(6))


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


class CircularTrajectorySource(LeafSystem):
    """A target moving on a circle at constant angular speed, with a fixed
    orientation (the paper's Case II).

    ``p(t) = c + r (cos φ(t) a + sin φ(t) b)``, ``φ(t) = φ0 + ω t``, where
    (a, b) span the plane normal to n (see ``plane_basis``); the twist is its
    exact derivative ``[r ω (-sin φ a + cos φ b) ; 0]``.

    .. pydrake_system::

        name: CircularTrajectorySource
        output_ports:
        - desired_pose
        - desired_twist

    Args:
        center: c (3,), metres in W.
        radius: r, metres.
        angular_speed: ω, rad/s (positive turns about n by the right hand).
        normal: n (3,), the plane normal in W.
        quaternion_wxyz: the fixed target orientation.
        phase: φ0, radians.
    """

    def __init__(
        self, center, radius, angular_speed, normal, quaternion_wxyz, phase=0.0
    ):
        super().__init__()
        self._center = np.asarray(center, dtype=float).reshape(3)
        self._radius = float(radius)
        self._omega = float(angular_speed)
        self._phase = float(phase)
        self._a, self._b = plane_basis(normal)
        self._quaternion = normalized_quaternion(
            quaternion_wxyz, name="circle orientation"
        )
        self.DeclareVectorOutputPort(
            "desired_pose", BasicVector(7), self._calc_pose, {self.time_ticket()}
        )
        self.DeclareVectorOutputPort(
            "desired_twist", BasicVector(6), self._calc_twist, {self.time_ticket()}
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

    def _calc_pose(self, context, output) -> None:
        output.SetFromVector(self.pose(context.get_time()))

    def _calc_twist(self, context, output) -> None:
        output.SetFromVector(
            np.concatenate([self.velocity(context.get_time()), np.zeros(3)])
        )
