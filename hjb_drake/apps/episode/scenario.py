"""Scenario schemas and ``load_scenario``.

(No ``from __future__ import annotations`` here: pydrake.common.yaml reads
the dataclass field types at run time.)

A scenario is data: the plant mode, the controller and its gains, the start,
the target, the obstacles and how long to simulate. The packaged scenario
files live in ``hjb_drake/scenarios/`` and hold several named scenarios that
share YAML anchors::

    regulation: &regulation
      plant: {driver: !VelocityServoDriver {}}
      target: !FixedTarget
        pose: {position: [-0.5, 0.5, 0.2], quaternion_xyzw: [...]}
    regulation_kinematic:
      <<: *regulation
      plant: {driver: !IdealVelocityDriver {}}

Files are read with ``pydrake.common.yaml``; every problem (an unknown field, a
wrong length, a bad quaternion) is a ``ScenarioError`` naming the file and the
field.
"""

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.math import RollPitchYaw, RotationMatrix

from hjb_drake.control.configs import (
    ControllerConfig,
    HjbReachConfig,
    validate_any_controller,
)
from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.loading import (
    ScenarioError,
    check_attributes,
    check_count,
    check_fields,
    check_positive,
    check_vector,
    load_typed,
    raw_loader,
    unit_quaternion,
)
from hjb_drake.sim.configs import (
    CollisionCostConfig,
    CommandStageConfig,
    FaultConfig,
    Obstacle,
    PlantConfig,
    SphereObstacle,
    validate_collision_cost,
    validate_command_stage,
    validate_control_period,
    validate_duration,
    validate_faults,
    validate_obstacle,
    validate_plant,
)
from hjb_drake.task_space import (
    wxyz_from_xyzw,
)

# The two ways to give an orientation: a scenario gives exactly one, and a
# ``--set`` of one clears the other (hjb_drake.cli.overrides).
ORIENTATION_FIELDS = ("quaternion_xyzw", "rpy_deg")


@dataclass
class PoseConfig:
    one_of_fields: ClassVar[tuple[tuple[str, ...], ...]] = (ORIENTATION_FIELDS,)

    # Position of the end effector in W (the UR base frame), metres.
    position: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Orientation as a quaternion in (x, y, z, w) order: the ROS order, and how
    # the paper's numbers read. Give exactly one of this and rpy_deg.
    quaternion_xyzw: list[float] | None = None
    # Orientation as Drake roll-pitch-yaw (fixed axes X, Y, Z), degrees.
    rpy_deg: list[float] | None = None


@dataclass
class FixedTarget:
    """A constant target pose (the paper's Case I)."""

    pose: PoseConfig = field(default_factory=PoseConfig)


@dataclass
class CircularTarget:
    """A target moving on a circle at constant angular speed with a fixed
    orientation (the paper's Case II)."""

    one_of_fields: ClassVar[tuple[tuple[str, ...], ...]] = (ORIENTATION_FIELDS,)

    # Centre of the circle in W, metres.
    center: list[float] = field(default_factory=lambda: [-0.8, 0.0, 0.5])
    # Radius, metres.
    radius: float = 0.2
    # Angular speed, rad/s (the sign gives the direction about `normal`).
    angular_speed: float = 1.5
    # Normal of the circle's plane in W (normalized on use).
    normal: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    # Phase at t = 0, radians, measured from the plane's first axis.
    phase: float = 0.0
    # The fixed orientation of the target: one of these two.
    quaternion_xyzw: list[float] | None = None
    rpy_deg: list[float] | None = None


@dataclass
class EllipticalTarget:
    """A target moving on an ellipse at constant angular speed with a fixed
    orientation, its centre and semi-axes optionally drifting at constant
    rates (the paper's "time varying elliptical trajectory", Fig. 2 k-o;
    see hjb_drake.geometry.paths.EllipsePath)."""

    one_of_fields: ClassVar[tuple[tuple[str, ...], ...]] = (ORIENTATION_FIELDS,)

    # Centre of the ellipse at t = 0 in W, metres.
    center: list[float] = field(default_factory=lambda: [-0.8, 0.0, 0.5])
    # Semi-axes at t = 0, metres: along major_axis, then along normal ×
    # major_axis (either may be the longer).
    semi_axes: list[float] = field(default_factory=lambda: [0.2, 0.1])
    # Angular speed of the parameter φ(t) = phase + angular_speed t, rad/s
    # (the sign gives the direction about `normal`).
    angular_speed: float = 1.0
    # Normal of the ellipse's plane in W (normalized on use).
    normal: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    # Direction of the first semi-axis in W, projected on the plane; None:
    # W's x axis projected (y when x is the normal).
    major_axis: list[float] | None = None
    # Phase at t = 0, radians, measured from the first axis.
    phase: float = 0.0
    # Drift of the centre, m/s (zero: a fixed ellipse).
    center_velocity: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Rates of change of the two semi-axes, m/s; both must stay positive
    # over the duration.
    semi_axes_rate: list[float] = field(default_factory=lambda: [0.0, 0.0])
    # The fixed orientation of the target: one of these two.
    quaternion_xyzw: list[float] | None = None
    rpy_deg: list[float] | None = None


@dataclass
class TimedPose:
    one_of_fields: ClassVar[tuple[tuple[str, ...], ...]] = (ORIENTATION_FIELDS,)

    # When the target passes this pose, s.
    time: float = 0.0
    # Position in W, metres.
    position: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Orientation: one of these two (as in PoseConfig).
    quaternion_xyzw: list[float] | None = None
    rpy_deg: list[float] | None = None


@dataclass
class TrajectoryTarget:
    """A target through timed poses, interpolated by Drake's PiecewisePose:
    the position a cubic spline (C², at rest at the first and last
    waypoints), the orientation a slerp eased per segment so its angular
    velocity is continuous; before the first time and after the last the
    target holds still (see hjb_drake.geometry.paths.PosePath)."""

    # At least two, their times strictly increasing.
    waypoints: list[TimedPose] = field(default_factory=list)


@dataclass
class StartConfig:
    # Start joint positions, rad. When absent, they are solved from `pose`
    # with Drake's InverseKinematics from `ik_seed`.
    joint_positions: list[float] | None = None
    # Start pose of the end effector.
    pose: PoseConfig | None = None
    # Seed of the start IK; it picks the branch (shoulder, elbow, wrist).
    ik_seed: list[float] = field(
        default_factory=lambda: [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]
    )


@dataclass
class Scenario:
    # A short name, used for output files.
    name: str = "scenario"
    # One line saying what this scenario is.
    description: str = ""
    plant: PlantConfig = field(default_factory=PlantConfig)
    # The controller, by tag: !HjbReachConfig (the law that reaches every
    # reachable goal; the default, and what an untagged entry is),
    # !HjbConfig (the paper's law, eq. 16/17), !HjbAvoidConfig (the
    # obstacle-aware law without the joint goal) or a baseline:
    # !RrtKdlConfig, !SvfClikConfig, !StompConfig, !RnnConfig, !AdpConfig,
    # !DrakeDiffIkConfig, !DrakeDiffIkCollisionConfig (fields in
    # hjb_drake/control/baselines/configs.py).
    controller: ControllerConfig = field(default_factory=HjbReachConfig)
    # The control period, s: every controller runs at it (125 Hz is the
    # UR10's real-time interface).
    control_period: float = DEFAULT_CONTROL_PERIOD
    # The command stage between the controller and the arm: acceleration
    # and velocity limits and position-limit braking, smooth stops (on by
    # default with the dynamic plant only; see CommandStageConfig).
    command_stage: CommandStageConfig = field(default_factory=CommandStageConfig)
    start: StartConfig = field(default_factory=StartConfig)
    # The target, by tag: !FixedTarget (the default, and what an untagged
    # entry is), !CircularTarget, !EllipticalTarget or !TrajectoryTarget.
    target: FixedTarget | CircularTarget | EllipticalTarget | TrajectoryTarget = field(
        default_factory=FixedTarget
    )
    # Spheres (untagged), !BoxObstacle or !CylinderObstacle entries.
    obstacles: list[Obstacle] = field(default_factory=list)
    collision_cost: CollisionCostConfig = field(default_factory=CollisionCostConfig)
    # Tool offset from the tool0 flange to the controlled point, in tool0, m.
    tool_offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Simulated time, seconds.
    duration: float = 5.0
    # Run a duration over an hour of simulated time (refused otherwise).
    allow_long_duration: bool = False
    # RMS pose error (m and rad mixed, see README) counted as converged.
    convergence_threshold: float = 1e-3
    # Largest IK pose residual (norm of the 6-vector error) for a target to be
    # called reachable.
    reachability_tolerance: float = 1e-4
    # Run anyway when the target is not reachable (the error becomes a
    # warning and the result records it).
    allow_unreachable_target: bool = False
    # Run anyway when the target's IK configuration puts the end effector
    # or the arm (its collision-sphere cover) inside a static obstacle; the
    # error becomes a warning and the result records it.
    allow_target_in_collision: bool = False
    # The same for the start configuration.
    allow_start_in_collision: bool = False
    # Smallest singular value of the start Jacobian J_WE below which
    # preflight warns that the start is (near) singular.
    singularity_threshold: float = 0.02
    # Seed of any randomness in the run.
    random_seed: int = 0
    # Fault injection (encoder noise, latency, jitter, dropout, stale or
    # jumping target); off by default.
    faults: FaultConfig = field(default_factory=FaultConfig)

    def unused_fields(self) -> dict[str, str]:
        """The fields this scenario does not read, each with why (a
        ``--set`` of one would change nothing: `hjb_drake.cli.overrides`
        refuses it)."""
        unused = {}
        if self.start.joint_positions is not None:
            for name in ("pose", "ik_seed"):
                unused[f"start.{name}"] = (
                    "start.joint_positions is given (the start IK runs only without it)"
                )
        return unused


# ---------------------------------------------------------------------------
# Loading.


def load_scenario(path, name: str | None = None) -> Scenario:
    """Loads and validates a scenario.

    Args:
        path: a YAML file; ``"FILE:NAME"`` is accepted as well. A bare file
            name that does not exist in the working directory is looked up
            among the packaged scenario files (``"scenarios.yaml"``).
        name: the top-level key of the scenario in the file; when None, the
            file's root is the scenario (or, with exactly one top-level key
            holding a mapping, that one).

    Raises:
        ScenarioError: naming the file and field of the first problem.
    """
    return load_typed(path, name, schema=Scenario, validate=validate_scenario)


def load_scenario_text(text: str) -> Scenario:
    """Loads and validates a scenario from a YAML string."""
    raw = yaml.load(text, Loader=raw_loader())
    check_fields(raw, Scenario, "scenario")
    try:
        scenario = yaml_load_typed(schema=Scenario, data=text)
    except Exception as exc:
        raise ScenarioError(f"<text>: {exc}") from exc
    validate_scenario(scenario)
    return scenario


def dump_scenario(scenario: Scenario) -> str:
    """Returns the scenario as YAML (to write next to results)."""
    return yaml_dump_typed(scenario)


# ---------------------------------------------------------------------------
# Validation and resolved values.


def orientation_wxyz(quaternion_xyzw, rpy_deg, path: str) -> np.ndarray:
    """Returns the unit quaternion (w, x, y, z) of one of the two orientation
    fields; raises ScenarioError naming `path` otherwise."""
    if (quaternion_xyzw is None) == (rpy_deg is None):
        raise ScenarioError(f"{path}: give exactly one of quaternion_xyzw and rpy_deg")
    if quaternion_xyzw is not None:
        check_vector(quaternion_xyzw, 4, f"{path}.quaternion_xyzw")
        return unit_quaternion(
            wxyz_from_xyzw(quaternion_xyzw), f"{path}.quaternion_xyzw"
        )
    check_vector(rpy_deg, 3, f"{path}.rpy_deg")
    quaternion = RotationMatrix(RollPitchYaw(np.radians(rpy_deg))).ToQuaternion()
    return np.array([quaternion.w(), quaternion.x(), quaternion.y(), quaternion.z()])


def pose_vector(pose: PoseConfig, path: str) -> np.ndarray:
    """Returns the 7-vector [p ; q_wxyz] of a PoseConfig."""
    check_vector(pose.position, 3, f"{path}.position")
    q = orientation_wxyz(pose.quaternion_xyzw, pose.rpy_deg, path)
    return np.concatenate([np.asarray(pose.position, dtype=float), q])


def _check_finite(value, path: str) -> None:
    if not (
        isinstance(value, (int, float))
        and not isinstance(value, bool)
        and math.isfinite(value)
    ):
        raise ScenarioError(f"{path}: must be a finite number, got {value!r}")


def _check_plane(target, path: str) -> np.ndarray:
    """The unit normal of a circle's or an ellipse's plane."""
    check_vector(target.normal, 3, f"{path}.normal")
    normal = np.asarray(target.normal, dtype=float)
    if np.linalg.norm(normal) < 1e-9:
        raise ScenarioError(f"{path}.normal: must be nonzero")
    return normal / np.linalg.norm(normal)


def validate_target(target, duration: float, path: str = "target") -> None:
    """Raises ScenarioError naming the first field of a target that cannot
    be used (`duration`: how long the run follows it)."""
    if isinstance(target, FixedTarget):
        pose_vector(target.pose, f"{path}.pose")
        return
    if isinstance(target, TrajectoryTarget):
        if len(target.waypoints) < 2:
            raise ScenarioError(
                f"{path}.waypoints: give at least two, got {len(target.waypoints)}"
            )
        previous = -math.inf
        for i, waypoint in enumerate(target.waypoints):
            where = f"{path}.waypoints[{i}]"
            check_attributes(waypoint, where)
            _check_finite(waypoint.time, f"{where}.time")
            if waypoint.time <= previous:
                raise ScenarioError(
                    f"{where}.time: must be later than the waypoint before "
                    f"({previous:g} s), got {waypoint.time:g}"
                )
            previous = waypoint.time
            check_vector(waypoint.position, 3, f"{where}.position")
            orientation_wxyz(waypoint.quaternion_xyzw, waypoint.rpy_deg, where)
        return
    check_vector(target.center, 3, f"{path}.center")
    _check_finite(target.angular_speed, f"{path}.angular_speed")
    _check_finite(target.phase, f"{path}.phase")
    normal = _check_plane(target, path)
    orientation_wxyz(target.quaternion_xyzw, target.rpy_deg, path)
    if isinstance(target, CircularTarget):
        check_positive(target.radius, f"{path}.radius")
        return
    check_vector(target.semi_axes, 2, f"{path}.semi_axes", positive=True)
    if target.major_axis is not None:
        check_vector(target.major_axis, 3, f"{path}.major_axis")
        in_plane = np.asarray(target.major_axis, dtype=float)
        in_plane = in_plane - (in_plane @ normal) * normal
        if np.linalg.norm(in_plane) < 1e-6:
            raise ScenarioError(
                f"{path}.major_axis: must not be parallel to the normal "
                "(it is projected on the plane)"
            )
    check_vector(target.center_velocity, 3, f"{path}.center_velocity")
    check_vector(target.semi_axes_rate, 2, f"{path}.semi_axes_rate")
    final = np.asarray(target.semi_axes, float) + duration * np.asarray(
        target.semi_axes_rate, float
    )
    if np.any(final <= 0.0):
        raise ScenarioError(
            f"{path}.semi_axes_rate: the semi-axes reach {final.tolist()} m at "
            f"the end of the duration ({duration:g} s); they must stay positive"
        )


def validate_scenario(scenario: Scenario) -> None:
    """Raises ScenarioError naming the first field that cannot be used
    (however the scenario was built: from a file, or changed in Python)."""
    check_attributes(scenario)
    validate_control_period(scenario.control_period)
    validate_any_controller(scenario.controller)
    validate_plant(scenario.plant, scenario.control_period)
    validate_command_stage(scenario.command_stage)

    start = scenario.start
    if start.joint_positions is None and start.pose is None:
        raise ScenarioError("start: give joint_positions or pose")
    if start.joint_positions is not None:
        check_vector(start.joint_positions, 6, "start.joint_positions")
    if start.pose is not None:
        pose_vector(start.pose, "start.pose")
    check_vector(start.ik_seed, 6, "start.ik_seed")

    validate_target(scenario.target, scenario.duration)

    for i, obstacle in enumerate(scenario.obstacles):
        validate_obstacle(obstacle, f"obstacles[{i}]")
        moving = any(v != 0.0 for v in obstacle.velocity)
        limited = not getattr(scenario.controller, "handles_any_obstacle", False)
        if limited and (moving or not isinstance(obstacle, SphereObstacle)):
            kind = "a moving obstacle" if moving else f"a !{type(obstacle).__name__}"
            raise ScenarioError(
                f"obstacles[{i}]: {kind}, but the "
                f"!{type(scenario.controller).__name__} baseline handles static "
                "spheres only (the HJB laws and the DiffIK baselines take any)"
            )
    validate_collision_cost(scenario.collision_cost)
    check_vector(scenario.tool_offset, 3, "tool_offset")
    validate_duration(
        scenario.duration, scenario.control_period, scenario.allow_long_duration
    )
    check_positive(scenario.convergence_threshold, "convergence_threshold")
    check_positive(scenario.reachability_tolerance, "reachability_tolerance")
    validate_faults(scenario.faults)
    check_count(scenario.random_seed, "random_seed")
    if not (
        math.isfinite(scenario.singularity_threshold)
        and scenario.singularity_threshold >= 0.0
    ):
        raise ScenarioError("singularity_threshold: must be >= 0")
