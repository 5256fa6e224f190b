"""A scenario's target as a path (for checks before the run) and as the
system that feeds it to the controller."""

from __future__ import annotations

from hjb_drake.apps.episode.scenario import (
    CircularTarget,
    FixedTarget,
    orientation_wxyz,
    pose_vector,
)
from hjb_drake.geometry.paths import CirclePath, FixedPath
from hjb_drake.systems.targets import CircularTrajectorySource, FixedPoseSource

TargetPath = FixedPath | CirclePath
TargetSource = FixedPoseSource | CircularTrajectorySource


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


def target_path(target: FixedTarget | CircularTarget) -> TargetPath:
    """The path a scenario's target describes."""
    if isinstance(target, FixedTarget):
        return FixedPath(pose_vector(target.pose, "target.pose"))
    return CirclePath(**_circle_arguments(target))


def make_target_source(target: FixedTarget | CircularTarget) -> TargetSource:
    """The target source system a scenario's target describes."""
    if isinstance(target, FixedTarget):
        return FixedPoseSource(pose_vector(target.pose, "target.pose"))
    return CircularTrajectorySource(**_circle_arguments(target))
