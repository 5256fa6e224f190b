"""Scenario schemas and ``load_scenario``.

(No ``from __future__ import annotations`` here: pydrake.common.yaml reads
the dataclass field types at run time.)

A scenario is data: the plant mode, the controller and its gains, the start,
the target, the obstacles and how long to simulate. The packaged scenario
files live in ``hjb_drake/scenarios/`` and hold several named scenarios that
share YAML anchors::

    regulation: &regulation
      plant: {mode: dynamic}
      target: !FixedTarget
        pose: {position: [-0.5, 0.5, 0.2], quaternion_xyzw: [...]}
    regulation_kinematic:
      <<: *regulation
      plant: {mode: kinematic}

Files are read with ``pydrake.common.yaml``; every problem (an unknown field, a
wrong length, a bad quaternion) is a ``ScenarioError`` naming the file and the
field.
"""

import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar, Union

import numpy as np
import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.math import RollPitchYaw, RotationMatrix

from hjb_drake.control.baselines.configs import (
    AdpConfig,
    DrakeDiffIkCollisionConfig,
    DrakeDiffIkConfig,
    RnnConfig,
    RrtKdlConfig,
    StompConfig,
    SvfClikConfig,
)
from hjb_drake.resources import SCENARIOS_DIR
from hjb_drake.task_space import (
    InvalidQuaternionError,
    normalized_quaternion,
    wxyz_from_xyzw,
)

PLANT_MODES = ("dynamic", "kinematic")


class ScenarioError(ValueError):
    """A scenario file or value that cannot be used; the message names the
    file (when there is one) and the field."""


@dataclass
class PoseConfig:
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
class PlantConfig:
    # "dynamic": discrete MultibodyPlant with gravity, PD servos tracking the
    # integral of the velocity command (the default, like the real UR10).
    # "kinematic": ideal velocity tracking, qdot = u.
    mode: str = "dynamic"
    # Discrete time step of the dynamic plant, seconds.
    time_step: float = 0.001
    # Joint PD servo gains of the dynamic plant (N m/rad, N m s/rad).
    servo_kp: list[float] = field(
        default_factory=lambda: [8000.0, 8000.0, 4000.0, 500.0, 500.0, 200.0]
    )
    servo_kd: list[float] = field(
        default_factory=lambda: [400.0, 400.0, 200.0, 20.0, 20.0, 8.0]
    )
    # Gravity compensation feed-forward in the servo (the UR's does this).
    gravity_compensation: bool = True
    # Standard deviation of Gaussian joint-position measurement noise seen
    # by the controller (rad), sampled at the control period from
    # `random_seed`; 0 for none. The observer and the logs see the truth.
    measurement_noise_std: float = 0.0


@dataclass
class HjbControllerConfig:
    # Both HJB laws take obstacles of any shape, moving or not (a controller
    # config without this attribute is one written for static spheres).
    handles_any_obstacle: ClassVar[bool] = True

    # Control period, seconds (125 Hz is the UR10 real-time interface).
    period: float = 0.008
    # The law: "paper" (eq. 16/17: C_o changes only the speed) or
    # "hjb_avoid" (the same closed-form magnitude, the direction from the
    # gradient of ½eᵀQe + a whole-arm collision cost + a joint-limit cost,
    # with local-minimum escape; see hjb_drake/avoidance.py). hjb_avoid uses
    # collision_cost.w and .k on the clearance of every arm sphere.
    law: str = "paper"
    # hjb_avoid: clearance beyond which the collision cost is exactly zero, m.
    influence_distance: float = 0.1
    # hjb_avoid: distance to a joint limit where its cost starts, rad.
    joint_limit_margin: float = 0.2
    # hjb_avoid: escape local minima tangentially (else stall and say so).
    escape: bool = True
    # hjb_avoid: safety margin, m: the cost treats every obstacle as
    # inflated by it (0: the bare geometry).
    clearance_margin: float = 0.01
    # hjb_avoid: goal fade, m: the cost of static obstacles and joint limits
    # fades out within about this position error of the goal, so the arm
    # rests at a goal inside an obstacle's influence zone (0: off, the arm
    # stops short of such a goal).
    goal_fade_radius: float = 0.03
    # hjb_avoid: approach-speed limit, m/s: no part of the arm closes on an
    # obstacle faster than this times (clearance - margin)/influence_distance
    # (0: off).
    approach_speed_limit: float = 1.0
    # Named gain preset (see hjb_drake.control.gains.GAIN_PRESETS): "default",
    # "paper" or "paper_obstacle".
    gains: str = "default"
    # Explicit diag(Q) (6) and diag(R) (6); each overrides the preset's.
    q_diag: list[float] | None = None
    r_diag: list[float] | None = None
    # Speed scale: Q is multiplied by gain², so the feedback speed
    # sqrt(eᵀQe/R) by gain (the benchmark's calibration sets it).
    gain: float = 1.0
    # Sampled-data guard: the feedback is scaled so that one control period
    # removes at most this fraction of any error mode (see
    # hjb_drake.control.laws.sampled_data_scale); 0 turns it off (the paper's law as
    # written, which chatters at 125 Hz with large gains or near
    # singularities).
    step_fraction: float = 0.9
    # Below this ‖Jᵀe‖ the feedback term is zero (no 0/0).
    feedback_threshold: float = 1e-9
    # Damped pseudo-inverse of the tracking feed-forward.
    singular_value_threshold: float = 0.05
    max_damping: float = 0.05


@dataclass
class SphereObstacle:
    """A sphere (untagged obstacle entries are spheres)."""

    # Name used in visualization and reports.
    name: str = "obstacle"
    # Centre in W at t = 0, metres: the paper's virtual collision point p_j.
    center: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Radius, metres (for clearance and visualization; the paper's C_o uses
    # the distance to the centre).
    radius: float = 0.05
    # Constant velocity in W, m/s: the centre is center + velocity * t.
    velocity: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class BoxObstacle:
    """A box (``!BoxObstacle``), its sides along its own frame's axes."""

    name: str = "box"
    # Centre in W at t = 0, metres.
    center: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Full side lengths along the box frame's x, y, z, metres.
    size: list[float] = field(default_factory=lambda: [0.1, 0.1, 0.1])
    # Orientation of the box frame in W, roll-pitch-yaw, degrees.
    rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Constant velocity in W, m/s.
    velocity: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class CylinderObstacle:
    """A solid cylinder (``!CylinderObstacle``) along its frame's z axis."""

    name: str = "cylinder"
    # Centre in W at t = 0, metres.
    center: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    radius: float = 0.05
    # Full length along the axis, metres.
    length: float = 0.2
    # Orientation of the cylinder frame in W, roll-pitch-yaw, degrees.
    rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Constant velocity in W, m/s.
    velocity: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


# Any obstacle a scenario may hold.
Obstacle = SphereObstacle | BoxObstacle | CylinderObstacle


@dataclass
class CollisionCostConfig:
    # C_o = Σ w exp(-k ‖p - p_j‖); the paper uses w = 5, k = 50.
    w: float = 5.0
    k: float = 50.0


@dataclass
class FaultConfig:
    """Faults injected into the loop (all off by default; a diagram gets the
    fault systems only when one is on). See hjb_drake/systems/faults.py."""

    # Joint-position encoder noise, rad (std of a Gaussian per control
    # period on what the controller measures). The same mechanism as
    # plant.measurement_noise_std; when both are set their variances add.
    encoder_noise_std: float = 0.0
    # Command latency: k control periods between the controller's output
    # and the plant.
    command_latency_steps: int = 0
    # Controller timing jitter, s: each tick's command arrives |N(0, σ²)|
    # late (at most one period), the previous command held meanwhile; the
    # plant gets the time average over the period (exact for the kinematic
    # plant at the control instants, an approximation for the dynamic one).
    controller_jitter_std: float = 0.0
    # Probability that a tick's command is lost.
    command_dropout_probability: float = 0.0
    # A lost tick: the plant keeps the last command it received (true, as a
    # UR controller keeps the last speedj) or gets zero (false).
    dropout_holds_last_command: bool = True
    # Stale target: from this time (s) the target stops updating for
    # target_freeze_duration seconds (the controller sees the last pose and
    # twist received); null for never.
    target_freeze_time: float | None = None
    target_freeze_duration: float = 0.0
    # With a stale target, the arm is stopped (zero command) once the target
    # is older than this, s (MoveIt Servo's incoming-command timeout is
    # 0.1 s), and resumes when it is fresh again.
    target_timeout: float = 0.1
    # Target jump: from this time (s) the target position is offset by
    # target_jump (m, in W); null for never.
    target_jump_time: float | None = None
    target_jump: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    def any(self) -> bool:
        """Whether any fault is on."""
        return bool(
            self.encoder_noise_std > 0.0
            or self.command_latency_steps > 0
            or self.controller_jitter_std > 0.0
            or self.command_dropout_probability > 0.0
            or self.target_freeze_time is not None
            or self.target_jump_time is not None
        )

    def random(self) -> bool:
        """Whether a fault draws random numbers (needs a seeded context)."""
        return bool(
            self.encoder_noise_std > 0.0
            or self.controller_jitter_std > 0.0
            or self.command_dropout_probability > 0.0
        )


@dataclass
class Scenario:
    # A short name, used for output files.
    name: str = "scenario"
    # One line saying what this scenario is.
    description: str = ""
    plant: PlantConfig = field(default_factory=PlantConfig)
    # The HJB controller (untagged, the default) or a baseline, by tag:
    # !RrtKdlConfig, !SvfClikConfig, !StompConfig, !RnnConfig, !AdpConfig,
    # !DrakeDiffIkConfig, !DrakeDiffIkCollisionConfig (fields in
    # hjb_drake/baselines/configs.py).
    controller: (
        HjbControllerConfig
        | RrtKdlConfig
        | SvfClikConfig
        | StompConfig
        | RnnConfig
        | AdpConfig
        | DrakeDiffIkConfig
        | DrakeDiffIkCollisionConfig
    ) = field(default_factory=HjbControllerConfig)
    start: StartConfig = field(default_factory=StartConfig)
    target: FixedTarget | CircularTarget = field(default_factory=FixedTarget)
    # Spheres (untagged), !BoxObstacle or !CylinderObstacle entries.
    obstacles: list[Obstacle] = field(default_factory=list)
    collision_cost: CollisionCostConfig = field(default_factory=CollisionCostConfig)
    # Tool offset from the tool0 flange to the controlled point, in tool0, m.
    tool_offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Simulated time, seconds.
    duration: float = 5.0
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


# ---------------------------------------------------------------------------
# Loading.


class _TaggedMapping(dict):
    """A YAML mapping that carried a ``!Tag``."""

    tag: str = ""


def _construct_tagged(loader, tag_suffix, node):
    mapping = _TaggedMapping(loader.construct_mapping(node, deep=True))
    mapping.tag = tag_suffix
    return mapping


class _RawLoader(yaml.SafeLoader):
    pass


_RawLoader.add_multi_constructor("!", _construct_tagged)


def _unwrap_optional(annotation):
    if typing.get_origin(annotation) in (Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        return args
    return [annotation]


def _optional(annotation) -> bool:
    return typing.get_origin(annotation) in (Union, types.UnionType) and (
        type(None) in typing.get_args(annotation)
    )


def _describe(value) -> str:
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return f"{type(value).__name__} {value!r}"


def _check_scalar(value, candidates, path: str) -> None:
    """Raises ScenarioError when a raw YAML `value` cannot be any of the
    scalar or list types in `candidates` (what pydrake would reject with a
    message naming no field)."""
    kinds = []
    for candidate in candidates:
        origin = typing.get_origin(candidate)
        if origin is list:
            if isinstance(value, list):
                return
            kinds.append("a list")
        elif dataclasses.is_dataclass(candidate):
            kinds.append("a mapping")
        elif candidate is float:
            if isinstance(value, int | float) and not isinstance(value, bool):
                return
            if isinstance(value, str):
                try:
                    float(value)
                    return
                except ValueError:
                    pass
            kinds.append("a number")
        elif candidate is int:
            if isinstance(value, int) and not isinstance(value, bool):
                return
            kinds.append("an integer")
        elif candidate is bool:
            if isinstance(value, bool):
                return
            kinds.append("true or false")
        elif candidate is str:
            if not isinstance(value, dict | list):
                return
            kinds.append("a string")
        else:
            return  # a type this check does not know: leave it to pydrake
    expected = " or ".join(dict.fromkeys(kinds))
    raise ScenarioError(f"{path}: expected {expected}, got {_describe(value)}")


def _check_fields(value, annotation, path: str) -> None:
    """Raises ScenarioError naming the first unknown field, or the first
    value of the wrong type, under `path`."""
    candidates = _unwrap_optional(annotation)
    if value is None:
        if _optional(annotation) or annotation is typing.Any:
            return
        raise ScenarioError(f"{path}: no value (give one, or leave the field out)")
    classes = [c for c in candidates if dataclasses.is_dataclass(c)]
    if not (classes and isinstance(value, dict)):
        _check_scalar(value, candidates, path)
    if classes and isinstance(value, dict):
        if isinstance(value, _TaggedMapping):
            matching = [c for c in classes if c.__name__ == value.tag]
            if not matching:
                names = ", ".join(f"!{c.__name__}" for c in classes)
                raise ScenarioError(
                    f"{path}: unknown type !{value.tag} (expected one of {names})"
                )
            schema = matching[0]
        else:
            schema = classes[0]
        hints = typing.get_type_hints(schema)
        for key, item in value.items():
            if key == "<<":
                continue
            if key not in hints:
                known = ", ".join(hints)
                raise ScenarioError(f"{path}.{key}: unknown field (known: {known})")
            _check_fields(item, hints[key], f"{path}.{key}")
        return
    for candidate in candidates:
        if typing.get_origin(candidate) is list and isinstance(value, list):
            (item_type,) = typing.get_args(candidate)
            for i, item in enumerate(value):
                _check_fields(item, item_type, f"{path}[{i}]")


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


def load_typed(path, name, *, schema, validate, root: str = "scenario"):
    """Loads a YAML file (or its entry `name`) as the dataclass `schema`,
    checks every field's name and type first (naming the file and the dotted
    field path of the first problem), then calls ``validate(result)``.

    Raises:
        ScenarioError: naming the file and field of the first problem.
    """
    path_str = str(path)
    if name is None and ":" in path_str and not Path(path_str).exists():
        path_str, name = path_str.rsplit(":", 1)
    filename = Path(path_str)
    packaged = SCENARIOS_DIR / path_str
    if not filename.exists() and filename.name == path_str and packaged.is_file():
        filename = packaged
    if not filename.is_file():
        raise ScenarioError(f"{filename}: no such scenario file")
    try:
        raw = yaml.load(filename.read_text(), Loader=_RawLoader)
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{filename}: not valid YAML: {exc}") from exc
    if name is not None:
        if not isinstance(raw, dict) or name not in raw:
            available = ", ".join(k for k in (raw or {}) if not str(k).startswith("_"))
            raise ScenarioError(
                f"{filename}: no scenario named {name!r} (has: {available})"
            )
        raw = raw[name]
    where = f"{filename}:{name}" if name else str(filename)
    try:
        _check_fields(raw, schema, root)
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    try:
        loaded = yaml_load_typed(schema=schema, filename=str(filename), child_name=name)
    except Exception as exc:  # pydrake raises RuntimeError / TypeError / ...
        raise ScenarioError(f"{where}: {exc}") from exc
    if name and getattr(loaded, "name", None) == root:
        loaded.name = name
    try:
        validate(loaded)
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    return loaded


def load_scenario_text(text: str) -> Scenario:
    """Loads and validates a scenario from a YAML string."""
    raw = yaml.load(text, Loader=_RawLoader)
    _check_fields(raw, Scenario, "scenario")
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


def _check_vector(value, size: int, path: str, *, positive: bool = False) -> None:
    if value is None:
        raise ScenarioError(f"{path}: missing")
    array = np.asarray(value, dtype=float).reshape(-1)
    if array.size != size:
        raise ScenarioError(f"{path}: expected {size} numbers, got {array.size}")
    if not np.all(np.isfinite(array)):
        raise ScenarioError(f"{path}: not finite: {array.tolist()}")
    if positive and not np.all(array > 0.0):
        raise ScenarioError(f"{path}: every element must be > 0, got {array.tolist()}")


def _check_positive(value: float, path: str) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise ScenarioError(f"{path}: must be a positive number, got {value}")


def _check_nonnegative(value: float, path: str) -> None:
    if not (math.isfinite(value) and value >= 0.0):
        raise ScenarioError(f"{path}: must be a number >= 0, got {value}")


def orientation_wxyz(quaternion_xyzw, rpy_deg, path: str) -> np.ndarray:
    """Returns the unit quaternion (w, x, y, z) of one of the two orientation
    fields; raises ScenarioError naming `path` otherwise."""
    if (quaternion_xyzw is None) == (rpy_deg is None):
        raise ScenarioError(f"{path}: give exactly one of quaternion_xyzw and rpy_deg")
    if quaternion_xyzw is not None:
        _check_vector(quaternion_xyzw, 4, f"{path}.quaternion_xyzw")
        try:
            return normalized_quaternion(
                wxyz_from_xyzw(quaternion_xyzw), name=f"{path}.quaternion_xyzw"
            )
        except InvalidQuaternionError as exc:
            raise ScenarioError(str(exc)) from None
    _check_vector(rpy_deg, 3, f"{path}.rpy_deg")
    quaternion = RotationMatrix(RollPitchYaw(np.radians(rpy_deg))).ToQuaternion()
    return np.array([quaternion.w(), quaternion.x(), quaternion.y(), quaternion.z()])


def pose_vector(pose: PoseConfig, path: str) -> np.ndarray:
    """Returns the 7-vector [p ; q_wxyz] of a PoseConfig."""
    _check_vector(pose.position, 3, f"{path}.position")
    q = orientation_wxyz(pose.quaternion_xyzw, pose.rpy_deg, path)
    return np.concatenate([np.asarray(pose.position, dtype=float), q])


def validate_scenario(scenario: Scenario) -> None:
    """Raises ScenarioError naming the first field that cannot be used."""
    plant = scenario.plant
    if plant.mode not in PLANT_MODES:
        raise ScenarioError(f"plant.mode: {plant.mode!r} is not one of {PLANT_MODES}")
    _check_positive(plant.time_step, "plant.time_step")
    _check_vector(plant.servo_kp, 6, "plant.servo_kp", positive=True)
    _check_vector(plant.servo_kd, 6, "plant.servo_kd", positive=True)
    if not (
        math.isfinite(plant.measurement_noise_std) and plant.measurement_noise_std >= 0
    ):
        raise ScenarioError("plant.measurement_noise_std: must be >= 0")

    controller = scenario.controller
    _check_positive(controller.period, "controller.period")
    _check_positive(controller.gain, "controller.gain")
    if isinstance(controller, HjbControllerConfig):
        validate_controller(controller)
    if plant.mode == "dynamic":
        steps = controller.period / plant.time_step
        if abs(steps - round(steps)) > 1e-9:
            raise ScenarioError(
                "plant.time_step: must divide controller.period "
                f"({controller.period} / {plant.time_step} = {steps:.4g})"
            )

    start = scenario.start
    if start.joint_positions is None and start.pose is None:
        raise ScenarioError("start: give joint_positions or pose")
    if start.joint_positions is not None:
        _check_vector(start.joint_positions, 6, "start.joint_positions")
    if start.pose is not None:
        pose_vector(start.pose, "start.pose")
    _check_vector(start.ik_seed, 6, "start.ik_seed")

    target = scenario.target
    if isinstance(target, FixedTarget):
        pose_vector(target.pose, "target.pose")
    else:
        _check_vector(target.center, 3, "target.center")
        _check_positive(target.radius, "target.radius")
        if not math.isfinite(target.angular_speed):
            raise ScenarioError("target.angular_speed: not finite")
        _check_vector(target.normal, 3, "target.normal")
        if np.linalg.norm(target.normal) < 1e-9:
            raise ScenarioError("target.normal: must be nonzero")
        orientation_wxyz(target.quaternion_xyzw, target.rpy_deg, "target")

    for i, obstacle in enumerate(scenario.obstacles):
        _validate_obstacle(obstacle, f"obstacles[{i}]")
        moving = any(v != 0.0 for v in obstacle.velocity)
        limited = not getattr(scenario.controller, "handles_any_obstacle", False)
        if limited and (moving or not isinstance(obstacle, SphereObstacle)):
            kind = "a moving obstacle" if moving else f"a !{type(obstacle).__name__}"
            raise ScenarioError(
                f"obstacles[{i}]: {kind}, but the "
                f"!{type(scenario.controller).__name__} baseline handles static "
                "spheres only (the HJB laws and the DiffIK baselines take any)"
            )
    if scenario.collision_cost.w < 0.0 or not math.isfinite(scenario.collision_cost.w):
        raise ScenarioError("collision_cost.w: must be >= 0")
    _check_positive(scenario.collision_cost.k, "collision_cost.k")
    _check_vector(scenario.tool_offset, 3, "tool_offset")
    _check_positive(scenario.duration, "duration")
    _check_positive(scenario.convergence_threshold, "convergence_threshold")
    _check_positive(scenario.reachability_tolerance, "reachability_tolerance")
    _validate_faults(scenario.faults)
    if not (
        math.isfinite(scenario.singularity_threshold)
        and scenario.singularity_threshold >= 0.0
    ):
        raise ScenarioError("singularity_threshold: must be >= 0")


def _validate_obstacle(obstacle, path: str) -> None:
    _check_vector(obstacle.center, 3, f"{path}.center")
    _check_vector(obstacle.velocity, 3, f"{path}.velocity")
    if isinstance(obstacle, BoxObstacle):
        _check_vector(obstacle.size, 3, f"{path}.size", positive=True)
    else:
        _check_positive(obstacle.radius, f"{path}.radius")
    if isinstance(obstacle, CylinderObstacle):
        _check_positive(obstacle.length, f"{path}.length")
    if not isinstance(obstacle, SphereObstacle):
        _check_vector(obstacle.rpy_deg, 3, f"{path}.rpy_deg")


HJB_LAWS = ("paper", "hjb_avoid")


def validate_controller(controller: HjbControllerConfig) -> None:
    """Raises ScenarioError naming the first invalid field of an HJB
    controller entry."""
    if controller.law not in HJB_LAWS:
        raise ScenarioError(
            f"controller.law: {controller.law!r} is not one of {HJB_LAWS}"
        )
    _check_positive(controller.influence_distance, "controller.influence_distance")
    _check_positive(controller.joint_limit_margin, "controller.joint_limit_margin")
    for name in ("clearance_margin", "goal_fade_radius", "approach_speed_limit"):
        _check_nonnegative(getattr(controller, name), f"controller.{name}")
    if controller.clearance_margin >= controller.influence_distance:
        raise ScenarioError(
            "controller.clearance_margin: must be less than "
            f"controller.influence_distance ({controller.influence_distance}), "
            f"got {controller.clearance_margin}"
        )
    from hjb_drake.control.gains import GAIN_PRESETS

    if controller.gains not in GAIN_PRESETS:
        raise ScenarioError(
            f"controller.gains: unknown preset {controller.gains!r} "
            f"(known: {', '.join(GAIN_PRESETS)})"
        )
    if controller.q_diag is not None:
        _check_vector(controller.q_diag, 6, "controller.q_diag", positive=True)
    if controller.r_diag is not None:
        _check_vector(controller.r_diag, 6, "controller.r_diag", positive=True)
    if not (0.0 <= controller.step_fraction <= 1.0):
        raise ScenarioError(
            f"controller.step_fraction: must be in [0, 1], got {controller.step_fraction}"
        )
    _check_positive(controller.feedback_threshold, "controller.feedback_threshold")
    _check_positive(
        controller.singular_value_threshold, "controller.singular_value_threshold"
    )
    _check_positive(controller.max_damping, "controller.max_damping")


def _validate_faults(faults: FaultConfig) -> None:
    def non_negative(value, name):
        if not (math.isfinite(value) and value >= 0.0):
            raise ScenarioError(f"faults.{name}: must be >= 0, got {value}")

    non_negative(faults.encoder_noise_std, "encoder_noise_std")
    non_negative(faults.controller_jitter_std, "controller_jitter_std")
    if faults.command_latency_steps < 0:
        raise ScenarioError(
            f"faults.command_latency_steps: must be >= 0, got "
            f"{faults.command_latency_steps}"
        )
    p = faults.command_dropout_probability
    if not (0.0 <= p <= 1.0):
        raise ScenarioError(f"faults.command_dropout_probability: not in [0, 1]: {p}")
    if faults.target_freeze_time is not None:
        non_negative(faults.target_freeze_time, "target_freeze_time")
        non_negative(faults.target_freeze_duration, "target_freeze_duration")
    _check_positive(faults.target_timeout, "faults.target_timeout")
    if faults.target_jump_time is not None:
        non_negative(faults.target_jump_time, "target_jump_time")
    _check_vector(faults.target_jump, 3, "faults.target_jump")
