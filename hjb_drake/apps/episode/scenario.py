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

from hjb_drake.control.configs import HjbReachConfig
from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.control.registry import (
    controller_union,
    declare_controller_field,
    spec_for,
    validate_controller,
)
from hjb_drake.loading import (
    ScenarioError,
    check_attributes,
    check_fields,
    check_range,
    check_vector,
    load_typed,
    raw_loader,
    unit_quaternion,
)
from hjb_drake.sim.configs import (
    MAX_ENTRIES,
    CollisionCostConfig,
    CommandStageConfig,
    FaultConfig,
    Obstacle,
    PlantConfig,
    check_joint_angles,
    check_length,
    check_position,
    check_quaternion_elements,
    check_rpy_deg,
    check_seed,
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
    # Range: each coordinate in [-10, 10] m.
    position: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Orientation as a quaternion in (x, y, z, w) order: the ROS order, and how
    # the paper's numbers read. Give exactly one of this and rpy_deg.
    # Range: each element in [-2, 2], not all zero.
    quaternion_xyzw: list[float] | None = None
    # Orientation as Drake roll-pitch-yaw (fixed axes X, Y, Z), degrees.
    # Range: each in [-360, 360].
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
    # Range: each coordinate in [-10, 10] m.
    center: list[float] = field(default_factory=lambda: [-0.8, 0.0, 0.5])
    # Radius, metres.
    # Range: [1e-4, 2] m.
    radius: float = 0.2
    # Angular speed, rad/s (the sign gives the direction about `normal`).
    # Range: [-10, 10] rad/s.
    angular_speed: float = 1.5
    # Normal of the circle's plane in W (normalized on use).
    # Range: each element in [-1e3, 1e3], not all zero.
    normal: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    # Phase at t = 0, radians, measured from the plane's first axis.
    # Range: [-100, 100] rad.
    phase: float = 0.0
    # The fixed orientation of the target: one of these two.
    # Range: each element in [-2, 2], rpy_deg each in [-360, 360].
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
    # Range: each coordinate in [-10, 10] m.
    center: list[float] = field(default_factory=lambda: [-0.8, 0.0, 0.5])
    # Semi-axes at t = 0, metres: along major_axis, then along normal ×
    # major_axis (either may be the longer). Range: each in [1e-4, 2] m.
    semi_axes: list[float] = field(default_factory=lambda: [0.2, 0.1])
    # Angular speed of the parameter φ(t) = phase + angular_speed t, rad/s
    # (the sign gives the direction about `normal`). Range: [-10, 10] rad/s.
    angular_speed: float = 1.0
    # Normal of the ellipse's plane in W (normalized on use).
    # Range: each element in [-1e3, 1e3], not all zero.
    normal: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    # Direction of the first semi-axis in W, projected on the plane; None:
    # W's x axis projected (y when x is the normal). Range: each element
    # in [-1e3, 1e3], not along the normal.
    major_axis: list[float] | None = None
    # Phase at t = 0, radians, measured from the first axis.
    # Range: [-100, 100] rad.
    phase: float = 0.0
    # Drift of the centre, m/s (zero: a fixed ellipse). Range: each in
    # [-2, 2] m/s.
    center_velocity: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Rates of change of the two semi-axes, m/s; both must stay positive
    # over the duration. Range: each in [-2, 2] m/s.
    semi_axes_rate: list[float] = field(default_factory=lambda: [0.0, 0.0])
    # The fixed orientation of the target: one of these two.
    # Range: each element in [-2, 2], rpy_deg each in [-360, 360].
    quaternion_xyzw: list[float] | None = None
    rpy_deg: list[float] | None = None


@dataclass
class TimedPose:
    one_of_fields: ClassVar[tuple[tuple[str, ...], ...]] = (ORIENTATION_FIELDS,)

    # When the target passes this pose, s. Range: [0, 1e6] s.
    time: float = 0.0
    # Position in W, metres. Range: each coordinate in [-10, 10] m.
    position: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Orientation: one of these two (as in PoseConfig). Range: quaternion
    # elements in [-2, 2], rpy_deg each in [-360, 360].
    quaternion_xyzw: list[float] | None = None
    rpy_deg: list[float] | None = None


@dataclass
class TrajectoryTarget:
    """A target through timed poses, interpolated by Drake's PiecewisePose:
    the position a cubic spline (C², at rest at the first and last
    waypoints), the orientation a slerp eased per segment so its angular
    velocity is continuous; before the first time and after the last the
    target holds still (see hjb_drake.geometry.paths.PosePath)."""

    # At least two (at most 1000), their times strictly increasing.
    waypoints: list[TimedPose] = field(default_factory=list)


@dataclass
class StartConfig:
    # Start joint positions, rad. When absent, they are solved from `pose`
    # with Drake's InverseKinematics from `ik_seed`.
    # Range: each in [-4π, 4π] rad.
    joint_positions: list[float] | None = None
    # Start pose of the end effector.
    pose: PoseConfig | None = None
    # Seed of the start IK; it picks the branch (shoulder, elbow, wrist).
    # Range: each in [-4π, 4π] rad.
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
    # obstacle-aware law without the joint goal), a baseline
    # (!RrtKdlConfig, !SvfClikConfig, !StompConfig, !RnnConfig, !AdpConfig,
    # !DrakeDiffIkConfig, !DrakeDiffIkCollisionConfig: fields in
    # hjb_drake/control/baselines/configs.py) or any registered
    # controller's (`hjb-drake list-controllers`; hjb_drake.controllers).
    controller: controller_union() = field(default_factory=HjbReachConfig)
    # The control period, s: every controller runs at it (125 Hz is the
    # UR10's real-time interface).
    # Range: [0.001, 0.1] s.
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
    # Spheres (untagged), !BoxObstacle or !CylinderObstacle entries; at
    # most 1000.
    obstacles: list[Obstacle] = field(default_factory=list)
    collision_cost: CollisionCostConfig = field(default_factory=CollisionCostConfig)
    # Tool offset from the tool0 flange to the controlled point, in tool0, m.
    # Range: each in [-1, 1] m.
    tool_offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Simulated time, seconds.
    # Range: (control_period, 3600] s; up to 1e6 s with allow_long_duration.
    duration: float = 5.0
    # Run a duration over an hour of simulated time (refused otherwise).
    allow_long_duration: bool = False
    # RMS pose error (m and rad mixed, see docs/conventions.md) counted as converged.
    # Range: [1e-9, 1].
    convergence_threshold: float = 1e-3
    # Largest IK pose residual (norm of the 6-vector error) for a target to be
    # called reachable.
    # Range: [1e-8, 1] (the IK reaches about 1e-10).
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
    # Range: [0, 10].
    singularity_threshold: float = 0.02
    # Seed of any randomness in the run.
    # Range: a whole number in [0, 2147483646].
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


# (Its controller field holds every registered config type.)
declare_controller_field(Scenario)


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
        check_quaternion_elements(quaternion_xyzw, f"{path}.quaternion_xyzw")
        return unit_quaternion(
            wxyz_from_xyzw(quaternion_xyzw), f"{path}.quaternion_xyzw"
        )
    check_rpy_deg(rpy_deg, f"{path}.rpy_deg")
    quaternion = RotationMatrix(RollPitchYaw(np.radians(rpy_deg))).ToQuaternion()
    return np.array([quaternion.w(), quaternion.x(), quaternion.y(), quaternion.z()])


def pose_vector(pose: PoseConfig, path: str) -> np.ndarray:
    """Returns the 7-vector [p ; q_wxyz] of a PoseConfig."""
    check_position(pose.position, f"{path}.position")
    q = orientation_wxyz(pose.quaternion_xyzw, pose.rpy_deg, path)
    return np.concatenate([np.asarray(pose.position, dtype=float), q])


def unhandled_obstacles(scenario: Scenario) -> list[tuple[int, str]]:
    """The obstacles the scenario's controller does not handle (its spec's
    `Handles`), each as (index, what it is: ``a !BoxObstacle``, ``a moving
    !SphereObstacle``)."""
    handles = spec_for(scenario.controller).handles
    found = []
    for i, obstacle in enumerate(scenario.obstacles):
        kind = type(obstacle).__name__
        moving = any(v != 0.0 for v in obstacle.velocity)
        if kind not in handles.obstacle_kinds or (
            moving and not handles.moving_obstacles
        ):
            found.append((i, f"a {'moving ' if moving else ''}!{kind}"))
    return found


def unhandled_lines(scenario: Scenario) -> list[str]:
    """One warning line about what the scenario asks of its controller that
    the controller does not handle (obstacles, a moving target), or none."""
    spec = spec_for(scenario.controller)
    missing = [kind for _, kind in unhandled_obstacles(scenario)]
    if not isinstance(scenario.target, FixedTarget) and not spec.handles.tracking:
        missing.append("a moving target")
    if not missing:
        return []
    line = (
        f"{spec.label} does not handle {', '.join(dict.fromkeys(missing))} "
        f"of this scenario (it handles {spec.handles.describe()}): it runs "
        "blind to it"
    )
    return [line]


# The largest tool offset, m, and circle of a target, m, and its angular
# speed, rad/s (0.2 m at 10 rad/s is 2 m/s, beyond what the UR10 follows).
MAX_TOOL_OFFSET = 1.0
MAX_CIRCLE_RADIUS = 2.0
MAX_ANGULAR_SPEED = 10.0
# An ellipse's drift (of its centre, of its semi-axes), m/s, and the latest
# waypoint time, s.
MAX_DRIFT_SPEED = 2.0
MAX_TARGET_TIME = 1e6


def validate_target(target, duration: float, path: str = "target") -> None:
    """Raises ScenarioError naming the first field of a target that cannot
    be used (`duration`: how long the run follows it); each range is stated
    above its field."""
    if isinstance(target, FixedTarget):
        pose_vector(target.pose, f"{path}.pose")
        return
    if isinstance(target, TrajectoryTarget):
        check_length(target.waypoints, MAX_ENTRIES, f"{path}.waypoints")
        if len(target.waypoints) < 2:
            raise ScenarioError(
                f"{path}.waypoints: give at least two, got {len(target.waypoints)}"
            )
        previous = -math.inf
        for i, waypoint in enumerate(target.waypoints):
            where = f"{path}.waypoints[{i}]"
            check_attributes(waypoint, where)
            check_range(waypoint.time, 0.0, MAX_TARGET_TIME, f"{where}.time", unit="s")
            if waypoint.time <= previous:
                raise ScenarioError(
                    f"{where}.time: must be later than the waypoint before "
                    f"({previous:g} s), got {waypoint.time:g}"
                )
            previous = waypoint.time
            check_position(waypoint.position, f"{where}.position")
            orientation_wxyz(waypoint.quaternion_xyzw, waypoint.rpy_deg, where)
        return
    check_position(target.center, f"{path}.center")
    check_range(
        target.angular_speed,
        -MAX_ANGULAR_SPEED,
        MAX_ANGULAR_SPEED,
        f"{path}.angular_speed",
        unit="rad/s",
    )
    check_range(target.phase, -100.0, 100.0, f"{path}.phase", unit="rad")
    check_vector(target.normal, 3, f"{path}.normal", lo=-1e3, hi=1e3)
    normal = np.asarray(target.normal, dtype=float)
    if np.linalg.norm(normal) < 1e-9:
        raise ScenarioError(f"{path}.normal: must be nonzero")
    normal = normal / np.linalg.norm(normal)
    orientation_wxyz(target.quaternion_xyzw, target.rpy_deg, path)
    if isinstance(target, CircularTarget):
        check_range(target.radius, 1e-4, MAX_CIRCLE_RADIUS, f"{path}.radius", unit="m")
        return
    check_vector(
        target.semi_axes, 2, f"{path}.semi_axes", lo=1e-4, hi=MAX_CIRCLE_RADIUS
    )
    if target.major_axis is not None:
        check_vector(target.major_axis, 3, f"{path}.major_axis", lo=-1e3, hi=1e3)
        in_plane = np.asarray(target.major_axis, dtype=float)
        in_plane = in_plane - (in_plane @ normal) * normal
        if np.linalg.norm(in_plane) < 1e-6:
            raise ScenarioError(
                f"{path}.major_axis: must not be parallel to the normal "
                "(it is projected on the plane)"
            )
    check_vector(
        target.center_velocity,
        3,
        f"{path}.center_velocity",
        lo=-MAX_DRIFT_SPEED,
        hi=MAX_DRIFT_SPEED,
    )
    check_vector(
        target.semi_axes_rate,
        2,
        f"{path}.semi_axes_rate",
        lo=-MAX_DRIFT_SPEED,
        hi=MAX_DRIFT_SPEED,
    )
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
    (however the scenario was built: from a file, or changed in Python).
    Every numeric field has a range (stated in the comment above it)."""
    check_attributes(scenario)
    validate_control_period(scenario.control_period)
    validate_controller(scenario.controller)
    validate_plant(scenario.plant, scenario.control_period)
    validate_command_stage(scenario.command_stage)

    start = scenario.start
    if start.joint_positions is None and start.pose is None:
        raise ScenarioError("start: give joint_positions or pose")
    if start.joint_positions is not None:
        check_joint_angles(start.joint_positions, "start.joint_positions")
    if start.pose is not None:
        pose_vector(start.pose, "start.pose")
    check_joint_angles(start.ik_seed, "start.ik_seed")

    validate_target(scenario.target, scenario.duration)

    check_length(scenario.obstacles, MAX_ENTRIES, "obstacles")
    for i, obstacle in enumerate(scenario.obstacles):
        validate_obstacle(obstacle, f"obstacles[{i}]")
    spec = spec_for(scenario.controller)
    if spec.handles.refuses_unhandled_obstacles:
        for i, kind in unhandled_obstacles(scenario):
            raise ScenarioError(
                f"obstacles[{i}]: {kind}, but {spec.label} cannot run with it: "
                f"it handles {spec.handles.describe()}"
            )
    validate_collision_cost(scenario.collision_cost)
    check_vector(
        scenario.tool_offset,
        3,
        "tool_offset",
        lo=-MAX_TOOL_OFFSET,
        hi=MAX_TOOL_OFFSET,
        unit="m",
    )
    validate_duration(
        scenario.duration, scenario.control_period, scenario.allow_long_duration
    )
    check_range(scenario.convergence_threshold, 1e-9, 1.0, "convergence_threshold")
    check_range(scenario.reachability_tolerance, 1e-8, 1.0, "reachability_tolerance")
    validate_faults(scenario.faults)
    check_seed(scenario.random_seed, "random_seed")
    check_range(scenario.singularity_threshold, 0.0, 10.0, "singularity_threshold")
