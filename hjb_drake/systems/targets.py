"""Target sources: what the end effector should be at, and how fast it moves
(a `hjb_drake.geometry.paths` path, as a system)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from hjb_drake.geometry.paths import CirclePath, FixedPath
from hjb_drake.systems.callbacks import weak_method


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

    __slots__ = ()

    def __init__(self, X_r):
        super().__init__()
        self._path = FixedPath(X_r)
        self._X_r = self._path.pose()
        self.DeclareVectorOutputPort(
            "desired_pose",
            BasicVector(7),
            weak_method(self._calc_pose),
            {self.nothing_ticket()},
        )
        self.DeclareVectorOutputPort(
            "desired_twist",
            BasicVector(6),
            weak_method(self._calc_twist),
            {self.nothing_ticket()},
        )

    @property
    def path(self) -> FixedPath:
        return self._path

    @property
    def pose(self) -> np.ndarray:
        return self._X_r.copy()

    def _calc_pose(self, context, output) -> None:
        output.SetFromVector(self._X_r)

    def _calc_twist(self, context, output) -> None:
        output.SetFromVector(np.zeros(6))


class PathTargetSource(LeafSystem):
    """Any target path as a system: its pose and twist at the context's
    time (an ellipse, timed waypoints; see `hjb_drake.geometry.paths`).

    .. pydrake_system::

        name: PathTargetSource
        output_ports:
        - desired_pose
        - desired_twist

    Args:
        path: an object with ``pose(t)`` (7,) and ``twist(t)`` (6,).
    """

    __slots__ = ()

    def __init__(self, path):
        super().__init__()
        self._path = path
        self.DeclareVectorOutputPort(
            "desired_pose",
            BasicVector(7),
            weak_method(self._calc_pose),
            {self.time_ticket()},
        )
        self.DeclareVectorOutputPort(
            "desired_twist",
            BasicVector(6),
            weak_method(self._calc_twist),
            {self.time_ticket()},
        )

    @property
    def path(self):
        return self._path

    def pose(self, t: float) -> np.ndarray:
        return self._path.pose(t)

    def _calc_pose(self, context, output) -> None:
        output.SetFromVector(self._path.pose(context.get_time()))

    def _calc_twist(self, context, output) -> None:
        output.SetFromVector(self._path.twist(context.get_time()))


class CircularTrajectorySource(PathTargetSource):
    """A target moving on a circle at constant angular speed, with a fixed
    orientation (the paper's Case II): `hjb_drake.geometry.paths.CirclePath`
    as a system.

    .. pydrake_system::

        name: CircularTrajectorySource
        output_ports:
        - desired_pose
        - desired_twist

    Args: those of ``CirclePath`` (center, radius, angular_speed, normal,
    quaternion_wxyz, phase).
    """

    __slots__ = ()

    def __init__(
        self, center, radius, angular_speed, normal, quaternion_wxyz, phase=0.0
    ):
        super().__init__(
            CirclePath(center, radius, angular_speed, normal, quaternion_wxyz, phase)
        )

    def position(self, t: float) -> np.ndarray:
        return self._path.position(t)

    def velocity(self, t: float) -> np.ndarray:
        return self._path.velocity(t)
