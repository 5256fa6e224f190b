"""A scenario's target as a path (for checks before the run) and as the
system that feeds it to the controller."""

from __future__ import annotations

import numpy as np

from hjb_drake.apps.episode.scenario import (
    CircularTarget,
    EllipticalTarget,
    FixedTarget,
    TrajectoryTarget,
    orientation_wxyz,
    pose_vector,
)
from hjb_drake.geometry.paths import CirclePath, EllipsePath, FixedPath, PosePath
from hjb_drake.systems.targets import (
    CircularTrajectorySource,
    FixedPoseSource,
    PathTargetSource,
)

TargetConfig = FixedTarget | CircularTarget | EllipticalTarget | TrajectoryTarget
TargetPath = FixedPath | CirclePath | EllipsePath | PosePath
TargetSource = FixedPoseSource | CircularTrajectorySource | PathTargetSource


def _circle_arguments(target: CircularTarget) -> dict:
    return {
        "center": target.center,
        "radius": target.radius,
        "angular_speed": target.angular_speed,
        "normal": target.normal,
        "quaternion_wxyz": orientation_wxyz(
            target.quaternion_xyzw, target.rpy_deg, "target"
        ),
        "phase": target.phase,
    }


def _ellipse(target: EllipticalTarget) -> EllipsePath:
    return EllipsePath(
        center=target.center,
        semi_axes=target.semi_axes,
        angular_speed=target.angular_speed,
        normal=target.normal,
        quaternion_wxyz=orientation_wxyz(
            target.quaternion_xyzw, target.rpy_deg, "target"
        ),
        phase=target.phase,
        major_axis=target.major_axis,
        center_velocity=target.center_velocity,
        semi_axes_rate=target.semi_axes_rate,
    )


def _trajectory(target: TrajectoryTarget) -> PosePath:
    poses = [
        np.concatenate(
            [
                np.asarray(w.position, dtype=float),
                orientation_wxyz(
                    w.quaternion_xyzw, w.rpy_deg, f"target.waypoints[{i}]"
                ),
            ]
        )
        for i, w in enumerate(target.waypoints)
    ]
    return PosePath([w.time for w in target.waypoints], poses)


def is_tracking(target: TargetConfig) -> bool:
    """Whether the target moves (tracking: the ANTC counts every step)."""
    return not isinstance(target, FixedTarget)


def target_path(target: TargetConfig) -> TargetPath:
    """The path a scenario's target describes."""
    if isinstance(target, FixedTarget):
        return FixedPath(pose_vector(target.pose, "target.pose"))
    if isinstance(target, CircularTarget):
        return CirclePath(**_circle_arguments(target))
    if isinstance(target, EllipticalTarget):
        return _ellipse(target)
    return _trajectory(target)


def make_target_source(target: TargetConfig) -> TargetSource:
    """The target source system a scenario's target describes."""
    if isinstance(target, FixedTarget):
        return FixedPoseSource(pose_vector(target.pose, "target.pose"))
    if isinstance(target, CircularTarget):
        return CircularTrajectorySource(**_circle_arguments(target))
    return PathTargetSource(target_path(target))
