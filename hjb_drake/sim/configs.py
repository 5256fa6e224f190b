"""What the simulated world is made of, as scenario data shared by every
application: the plant, the command stage, the obstacles, the paper's
collision cost and the injected faults, each with its validator.

(No ``from __future__ import annotations``: pydrake.common.yaml reads the
dataclass field types at run time.)"""

import math
from dataclasses import dataclass, field
from typing import ClassVar

from pydrake.multibody.plant import MultibodyPlantConfig

from hjb_drake.control.command_stage import (
    DEFAULT_ACCELERATION,
    MAX_PREDICTED_PERIODS,
    CommandLimits,
    command_limits,
)
from hjb_drake.geometry.motion import INTERPOLATIONS, waypoint_motion
from hjb_drake.loading import (
    ScenarioError,
    check_range,
    check_vector,
)


@dataclass
class VelocityServoDriver:
    """The arm as the UR10's servo drives it under ``speedj`` ("dynamic"): a
    discrete MultibodyPlant with gravity, each joint a PD-controlled actuator
    (Drake's ``desired_state`` input) tracking the integral of the velocity
    command, plus gravity compensation, within the effort limits."""

    # Joint PD servo gains (N m/rad, N m s/rad). Range: each of kp in
    # (0, 1e6], of kd in (0, 1e5].
    kp: list[float] = field(
        default_factory=lambda: [8000.0, 8000.0, 4000.0, 500.0, 500.0, 200.0]
    )
    kd: list[float] = field(
        default_factory=lambda: [400.0, 400.0, 200.0, 20.0, 20.0, 8.0]
    )
    # Gravity compensation feed-forward in the servo (the UR's does this).
    gravity_compensation: bool = True


@dataclass
class IdealVelocityDriver:
    """Ideal velocity tracking, q̇ = u, held inside the joint limits
    ("kinematic"); still in Drake systems (SceneGraph, Meshcat and distance
    queries work)."""


# The drivers by plant mode (the names summaries and --plant use).
DRIVERS = {"dynamic": VelocityServoDriver, "kinematic": IdealVelocityDriver}
PLANT_MODES = tuple(DRIVERS)


def _default_multibody_plant() -> MultibodyPlantConfig:
    return MultibodyPlantConfig(time_step=0.001)


@dataclass
class PlantConfig:
    moved_fields: ClassVar[dict] = {
        "mode": "the plant mode is its driver: driver: !VelocityServoDriver {...} "
        "(dynamic, the default) or driver: !IdealVelocityDriver {} (kinematic)",
        "time_step": "it is multibody_plant.time_step (Drake's MultibodyPlantConfig)",
        "servo_kp": "it is driver.kp (!VelocityServoDriver)",
        "servo_kd": "it is driver.kd (!VelocityServoDriver)",
        "gravity_compensation": "it is driver.gravity_compensation "
        "(!VelocityServoDriver)",
    }

    # How the arm follows the velocity command: !VelocityServoDriver (the
    # default, like the real UR10) or !IdealVelocityDriver.
    driver: VelocityServoDriver | IdealVelocityDriver = field(
        default_factory=VelocityServoDriver
    )
    # Drake's MultibodyPlantConfig of the simulated plant; its time_step is
    # the servo-driven plant's discrete step, s (it must divide the control
    # period). Range: time_step [1e-5, control_period], penetration_allowance
    # and stiction_tolerance (0, 1], sap_near_rigid_threshold [0, 1e3]; the
    # names one of Drake's (sim.configs.MULTIBODY_PLANT_CHOICES).
    multibody_plant: MultibodyPlantConfig = field(
        default_factory=_default_multibody_plant
    )
    # Standard deviation of Gaussian joint-position measurement noise seen
    # by the controller (rad), sampled at the control period from
    # `random_seed`; 0 for none. The observer and the logs see the truth.
    # Range: [0, 1].
    measurement_noise_std: float = 0.0

    @property
    def mode(self) -> str:
        """``dynamic`` or ``kinematic``: the driver's name."""
        return next(m for m, kind in DRIVERS.items() if isinstance(self.driver, kind))

    @mode.setter
    def mode(self, mode: str) -> None:
        """Switches the driver (a new one with its defaults) unless it is of
        that mode already."""
        if mode not in DRIVERS:
            raise ScenarioError(f"plant mode: {mode!r} is not one of {PLANT_MODES}")
        if not isinstance(self.driver, DRIVERS[mode]):
            self.driver = DRIVERS[mode]()


def _default_accelerations() -> list[float]:
    return [DEFAULT_ACCELERATION] * 6


@dataclass
class CommandStageConfig:
    """The command stage between the controller and the arm
    (``hjb_drake.control.command_stage``): what a real UR10 under
    ``speedj`` needs. It applies to every controller alike."""

    # Whether the stage is on; null: on for the dynamic plant
    # (!VelocityServoDriver), off for the kinematic one (the Table I
    # protocol's plant).
    enabled: bool | None = None
    # Per-joint acceleration limits, rad/s²; the command's change is scaled
    # as a whole to them (speedj's a, of the leading axis). Default: 1.4,
    # URScript's default joint acceleration (see
    # hjb_drake.control.command_stage.DEFAULT_ACCELERATION). Range: each in
    # [1e-3, 1e3].
    acceleration_limits: list[float] = field(default_factory=_default_accelerations)
    # Optional per-joint jerk limits, rad/s³ (null: none); they yield to the
    # velocity, acceleration and position-limit bounds. Range: each in
    # [1e-3, 1e5].
    jerk_limits: list[float] | None = None
    # Per-joint velocity limits, rad/s; null: the arm model's (the UR10's
    # 2.09 / 3.14 rad/s). Range: each in [1e-3, 10].
    velocity_limits: list[float] | None = None
    # The braking stops every joint this far inside its position limits, rad.
    # Range: [0, 0.5].
    position_margin: float = 0.0
    # The command latency the controller predicts across, control periods:
    # it computes on the positions the arm will have when the command acts
    # (the commands still on their way integrated) and the target that far
    # ahead. null (the default): estimated at every tick from how the arm
    # moved and the commands sent (hjb_drake.control.latency; a UR10 behind
    # RTDE has about 1 to 2 periods, the simulated servo's lag adds about
    # 1); 0: no prediction. Range: null or a whole number in [0, 7].
    latency_periods: int | None = None
    # The protective stop, rad (null: none): while any measured joint is
    # farther than this from its commanded position (the integral of the
    # commands sent), the stage ramps the arm to rest and holds it there, as
    # a UR10 stops on a collision. Only a contact holds or pushes the arm
    # that far (the dynamic plant's servo lags by a few mrad at full
    # speed); under command latency the predicted positions are compared.
    # Range: null or [1e-4, 6.3].
    following_error_limit: float | None = None

    def is_on(self, plant: "PlantConfig") -> bool:
        """Whether the stage runs with `plant`."""
        if self.enabled is None:
            return isinstance(plant.driver, VelocityServoDriver)
        return bool(self.enabled)

    def limits(self, velocity_limits, position_limits, period: float) -> CommandLimits:
        """The stage's limits for an arm with these model limits."""
        return command_limits(
            velocity_limits if self.velocity_limits is None else self.velocity_limits,
            self.acceleration_limits,
            position_limits,
            period,
            jerk=self.jerk_limits,
            position_margin=self.position_margin,
            following_error=self.following_error_limit,
        )


@dataclass
class ObstacleWaypoint:
    """Where an obstacle's centre is at a time (an entry of its
    ``waypoints``): scripted motion, ``hjb_drake.geometry.motion``."""

    # Time, s. Range: [0, 1e6]; the waypoints' times increase strictly.
    time: float = 0.0
    # The centre's offset from the obstacle's `center` at `time`, metres (a
    # position in W when `center` is left at [0, 0, 0]). Range: each
    # coordinate in [-100, 100].
    offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class SphereObstacle:
    """A sphere (untagged obstacle entries are spheres)."""

    # Name used in visualization and reports.
    name: str = "obstacle"
    # Centre in W at t = 0, metres: the paper's virtual collision point p_j.
    # Range: each coordinate in [-100, 100].
    center: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Radius, metres (for clearance and visualization; the paper's C_o uses
    # the distance to the centre). Range: [1e-4, 100].
    radius: float = 0.05
    # Constant velocity in W, m/s: the centre is center + velocity * t.
    # Range: each component in [-10, 10].
    velocity: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Scripted motion: two or more timed waypoints the centre passes (added
    # to center + velocity * t; none by default). Range: see
    # ObstacleWaypoint; the script's speed at most 10 m/s.
    waypoints: list[ObstacleWaypoint] = field(default_factory=list)
    # How the waypoints are joined: "linear" (constant velocity from one to
    # the next) or "cubic" (C2, from rest to rest).
    interpolation: str = "linear"


@dataclass
class BoxObstacle:
    """A box (``!BoxObstacle``), its sides along its own frame's axes."""

    name: str = "box"
    # Centre in W at t = 0, metres. Range: each coordinate in [-100, 100].
    center: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Full side lengths along the box frame's x, y, z, metres. Range: each
    # in [1e-4, 100].
    size: list[float] = field(default_factory=lambda: [0.1, 0.1, 0.1])
    # Orientation of the box frame in W, roll-pitch-yaw, degrees. Range:
    # each in [-360, 360].
    rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Constant velocity in W, m/s. Range: each component in [-10, 10].
    velocity: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Scripted motion: two or more timed waypoints the centre passes (added
    # to center + velocity * t; none by default). Range: see
    # ObstacleWaypoint; the script's speed at most 10 m/s.
    waypoints: list[ObstacleWaypoint] = field(default_factory=list)
    # How the waypoints are joined: "linear" (constant velocity from one to
    # the next) or "cubic" (C2, from rest to rest).
    interpolation: str = "linear"


@dataclass
class CylinderObstacle:
    """A solid cylinder (``!CylinderObstacle``) along its frame's z axis."""

    name: str = "cylinder"
    # Centre in W at t = 0, metres. Range: each coordinate in [-100, 100].
    center: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Radius, metres. Range: [1e-4, 100].
    radius: float = 0.05
    # Full length along the axis, metres. Range: [1e-4, 100].
    length: float = 0.2
    # Orientation of the cylinder frame in W, roll-pitch-yaw, degrees.
    # Range: each in [-360, 360].
    rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Constant velocity in W, m/s. Range: each component in [-10, 10].
    velocity: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Scripted motion: two or more timed waypoints the centre passes (added
    # to center + velocity * t; none by default). Range: see
    # ObstacleWaypoint; the script's speed at most 10 m/s.
    waypoints: list[ObstacleWaypoint] = field(default_factory=list)
    # How the waypoints are joined: "linear" (constant velocity from one to
    # the next) or "cubic" (C2, from rest to rest).
    interpolation: str = "linear"


# Any obstacle a scenario may hold.
Obstacle = SphereObstacle | BoxObstacle | CylinderObstacle


@dataclass
class CollisionCostConfig:
    # C_o = Σ w exp(-k ‖p - p_j‖); the paper uses w = 5, k = 50. Range: w
    # in [0, 1e3], k in [1e-3, 1e3] 1/m.
    w: float = 5.0
    k: float = 50.0


@dataclass
class FaultConfig:
    """Faults injected into the loop (all off by default; a diagram gets the
    fault systems only when one is on). See hjb_drake/systems/faults.py."""

    # Joint-position encoder noise, rad (std of a Gaussian per control
    # period on what the controller measures). The same mechanism as
    # plant.measurement_noise_std; when both are set their variances add.
    # Range: [0, 1].
    encoder_noise_std: float = 0.0
    # Command latency: k control periods between the controller's output
    # and the plant. Range: a whole number in [0, 1000].
    command_latency_steps: int = 0
    # Controller timing jitter, s: each tick's command arrives |N(0, σ²)|
    # late (at most one period), the previous command held meanwhile; the
    # plant gets the time average over the period (exact for the kinematic
    # plant at the control instants, an approximation for the dynamic one).
    # Range: [0, 1].
    controller_jitter_std: float = 0.0
    # Probability that a tick's command is lost. Range: [0, 1].
    command_dropout_probability: float = 0.0
    # A lost tick: the plant keeps the last command it received (true, as a
    # UR controller keeps the last speedj) or gets zero (false).
    dropout_holds_last_command: bool = True
    # Stale target: from this time (s) the target stops updating for
    # target_freeze_duration seconds (the controller sees the last pose and
    # twist received); null for never. Range: null or [0, 1e6].
    target_freeze_time: float | None = None
    # How long the target stays stale, s. Range: [0, 1e6].
    target_freeze_duration: float = 0.0
    # With a stale target, the arm is stopped (zero command) once the target
    # is older than this, s (MoveIt Servo's incoming-command timeout is
    # 0.1 s), and resumes when it is fresh again. Range: [1e-3, 1e6].
    target_timeout: float = 0.1
    # Target jump: from this time (s) the target position is offset by
    # target_jump (m, in W); null for never. Range: null or [0, 1e6].
    target_jump_time: float | None = None
    # The jump, m in W. Range: each component in [-10, 10].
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


# The control periods a scenario may ask for, s: from a 1 kHz servo loop to
# 10 Hz (past which the sampled laws are no longer the paper's).
MIN_CONTROL_PERIOD = 0.001
MAX_CONTROL_PERIOD = 0.1
# The longest simulated duration a scenario runs without `allow_long_duration`,
# s: an hour of simulated time (minutes of wall time at least).
MAX_DURATION = 3600.0
# The longest with it, s (about 11.6 days): the bound of every time field
# too (a fault's start, a timeout).
MAX_LONG_DURATION = 1e6
# The seeds a scenario may give: what every random generator (Drake's, the
# controllers', OMPL's after +1) takes.
MAX_SEED = 2**31 - 2
# Joint angles a scenario may give, rad: two turns either way (the UR10's
# limits are ±2π; preflight names a joint outside them).
JOINT_ANGLE_LIMIT = 4.0 * math.pi
# Positions a scenario may give in W, m: far beyond the UR10's 1.3 m reach
# (a target out there is refused as unreachable).
WORKSPACE_LIMIT = 10.0
# Roll-pitch-yaw angles, degrees; quaternion elements (normalized on use).
ANGLE_LIMIT_DEG = 360.0
QUATERNION_ELEMENT_LIMIT = 2.0


# The most entries a scenario's list may hold (obstacles, items, blackouts,
# places in the box).
MAX_ENTRIES = 1000


def check_length(entries, limit: int, path: str) -> None:
    if len(entries) > limit:
        raise ScenarioError(f"{path}: at most {limit} entries, got {len(entries)}")


def check_seed(value, path: str) -> None:
    check_range(value, 0, MAX_SEED, path, integer=True)


def check_time(value, path: str, *, positive: bool = False) -> None:
    """A time (s) in [0, MAX_LONG_DURATION] ((0, ...] when `positive`)."""
    check_range(value, 0.0, MAX_LONG_DURATION, path, lo_open=positive, unit="s")


def check_position(value, path: str, size: int = 3) -> None:
    """A point in W within WORKSPACE_LIMIT m in every coordinate."""
    check_vector(value, size, path, lo=-WORKSPACE_LIMIT, hi=WORKSPACE_LIMIT, unit="m")


def check_joint_angles(value, path: str) -> None:
    check_vector(
        value, 6, path, lo=-JOINT_ANGLE_LIMIT, hi=JOINT_ANGLE_LIMIT, unit="rad"
    )


def check_rpy_deg(value, path: str) -> None:
    check_vector(value, 3, path, lo=-ANGLE_LIMIT_DEG, hi=ANGLE_LIMIT_DEG, unit="deg")


def check_quaternion_elements(value, path: str) -> None:
    check_vector(
        value, 4, path, lo=-QUATERNION_ELEMENT_LIMIT, hi=QUATERNION_ELEMENT_LIMIT
    )


def validate_control_period(control_period: float) -> None:
    """Raises ScenarioError unless the control period is a number of seconds
    in [MIN_CONTROL_PERIOD, MAX_CONTROL_PERIOD]."""
    check_range(
        control_period,
        MIN_CONTROL_PERIOD,
        MAX_CONTROL_PERIOD,
        "control_period",
        unit="s",
    )


def validate_duration(
    duration: float, control_period: float, allow_long_duration: bool
) -> None:
    """Raises ScenarioError unless the duration is longer than one control
    period and at most MAX_DURATION (MAX_LONG_DURATION with
    `allow_long_duration`)."""
    long = isinstance(duration, int | float) and MAX_DURATION < duration
    if long and duration <= MAX_LONG_DURATION and not allow_long_duration:
        raise ScenarioError(
            f"duration: {duration:g} s is more than {MAX_DURATION:g} s of "
            "simulated time; set allow_long_duration: true to run it anyway"
        )
    check_time(duration, "duration", positive=True)
    if not duration > control_period:
        raise ScenarioError(
            f"duration: must be longer than one control_period "
            f"({control_period:g} s), got {duration:g}"
        )


# The discrete plant's smallest time step, s.
MIN_TIME_STEP = 1e-5
# What Drake's MultibodyPlantConfig's names may be (another is a
# RuntimeError from AddMultibodyPlant, after loading; "tamsi", deprecated in
# drake 1.51, is gone from 1.58).
MULTIBODY_PLANT_CHOICES = {
    "contact_model": ("point", "hydroelastic", "hydroelastic_with_fallback"),
    "discrete_contact_approximation": ("", "sap", "similar", "lagged"),
    "contact_surface_representation": ("triangle", "polygon"),
}


def validate_plant(plant: PlantConfig, control_period: float) -> None:
    """Raises ScenarioError naming the first invalid ``plant`` field."""
    driver = plant.driver
    time_step = plant.multibody_plant.time_step
    check_range(
        time_step,
        MIN_TIME_STEP,
        control_period,
        "plant.multibody_plant.time_step",
        unit="s (at most control_period)",
    )
    if isinstance(driver, VelocityServoDriver):
        check_vector(driver.kp, 6, "plant.driver.kp", lo=0.0, hi=1e6, lo_open=True)
        check_vector(driver.kd, 6, "plant.driver.kd", lo=0.0, hi=1e5, lo_open=True)
        steps = control_period / time_step
        if abs(steps - round(steps)) > 1e-9:
            raise ScenarioError(
                "plant.multibody_plant.time_step: must divide control_period "
                f"({control_period} / {time_step} = {steps:.4g})"
            )
    multibody = plant.multibody_plant
    for name, choices in MULTIBODY_PLANT_CHOICES.items():
        if getattr(multibody, name) not in choices:
            raise ScenarioError(
                f"plant.multibody_plant.{name}: must be one of "
                f"{', '.join(repr(c) for c in choices)}, got "
                f"{getattr(multibody, name)!r}"
            )
    for name in ("penetration_allowance", "stiction_tolerance"):
        check_range(
            getattr(multibody, name),
            0.0,
            1.0,
            f"plant.multibody_plant.{name}",
            lo_open=True,
        )
    check_range(
        multibody.sap_near_rigid_threshold,
        0.0,
        1e3,
        "plant.multibody_plant.sap_near_rigid_threshold",
    )
    check_range(
        plant.measurement_noise_std, 0.0, 1.0, "plant.measurement_noise_std", unit="rad"
    )


def validate_command_stage(stage: CommandStageConfig) -> None:
    """Raises ScenarioError naming the first invalid ``command_stage``
    field."""
    check_vector(
        stage.acceleration_limits,
        6,
        "command_stage.acceleration_limits",
        lo=1e-3,
        hi=1e3,
        unit="rad/s²",
    )
    if stage.jerk_limits is not None:
        check_vector(
            stage.jerk_limits,
            6,
            "command_stage.jerk_limits",
            lo=1e-3,
            hi=1e5,
            unit="rad/s³",
        )
    if stage.velocity_limits is not None:
        check_vector(
            stage.velocity_limits,
            6,
            "command_stage.velocity_limits",
            lo=1e-3,
            hi=10.0,
            unit="rad/s",
        )
    if stage.latency_periods is not None:
        check_range(
            stage.latency_periods,
            0,
            MAX_PREDICTED_PERIODS - 1,
            "command_stage.latency_periods",
            integer=True,
        )
    check_range(
        stage.position_margin, 0.0, 0.5, "command_stage.position_margin", unit="rad"
    )
    if stage.following_error_limit is not None:
        check_range(
            stage.following_error_limit,
            1e-4,
            6.3,
            "command_stage.following_error_limit",
            unit="rad",
        )


def validate_collision_cost(cost: CollisionCostConfig) -> None:
    check_range(cost.w, 0.0, 1e3, "collision_cost.w")
    check_range(cost.k, 1e-3, 1e3, "collision_cost.k", unit="1/m")


# The largest coordinate or size of an obstacle, m, and its largest speed,
# m/s: far beyond any scene (the UR10 reaches 1.3 m); an obstacle at its
# largest speed for the longest run stays within what SceneGraph's distance
# queries compute (a 1e300 m sphere fails a Drake assertion).
OBSTACLE_LENGTH_LIMIT = 100.0
OBSTACLE_SPEED_LIMIT = 10.0
# The smallest size of an obstacle, m.
MIN_OBSTACLE_SIZE = 1e-4


def validate_obstacle(obstacle, path: str) -> None:
    limit = OBSTACLE_LENGTH_LIMIT
    check_vector(obstacle.center, 3, f"{path}.center", lo=-limit, hi=limit, unit="m")
    speed = OBSTACLE_SPEED_LIMIT
    check_vector(
        obstacle.velocity, 3, f"{path}.velocity", lo=-speed, hi=speed, unit="m/s"
    )
    validate_waypoints(obstacle, path)
    if isinstance(obstacle, BoxObstacle):
        check_vector(
            obstacle.size, 3, f"{path}.size", lo=MIN_OBSTACLE_SIZE, hi=limit, unit="m"
        )
    else:
        check_range(
            obstacle.radius, MIN_OBSTACLE_SIZE, limit, f"{path}.radius", unit="m"
        )
    if isinstance(obstacle, CylinderObstacle):
        check_range(
            obstacle.length, MIN_OBSTACLE_SIZE, limit, f"{path}.length", unit="m"
        )
    if not isinstance(obstacle, SphereObstacle):
        check_rpy_deg(obstacle.rpy_deg, f"{path}.rpy_deg")


def validate_waypoints(obstacle, path: str) -> None:
    """An obstacle's script: its interpolation, each waypoint's time and
    offset, the times strictly increasing, its speed within the limit."""
    if obstacle.interpolation not in INTERPOLATIONS:
        raise ScenarioError(
            f"{path}.interpolation: must be one of {', '.join(INTERPOLATIONS)}, "
            f"got {obstacle.interpolation!r}"
        )
    waypoints = obstacle.waypoints
    if not waypoints:
        return
    if len(waypoints) < 2:
        raise ScenarioError(
            f"{path}.waypoints: a script needs two or more waypoints, got one "
            "(a fixed obstacle needs none: give its center)"
        )
    limit = OBSTACLE_LENGTH_LIMIT
    for i, waypoint in enumerate(waypoints):
        check_time(waypoint.time, f"{path}.waypoints[{i}].time")
        check_vector(
            waypoint.offset,
            3,
            f"{path}.waypoints[{i}].offset",
            lo=-limit,
            hi=limit,
            unit="m",
        )
        if i and waypoint.time <= waypoints[i - 1].time:
            raise ScenarioError(
                f"{path}.waypoints[{i}].time: the waypoints' times must increase "
                f"strictly, got {waypoint.time:g} s after {waypoints[i - 1].time:g} s"
            )
    motion = waypoint_motion(waypoints, obstacle.interpolation)
    speed = motion.max_speed()
    if speed > OBSTACLE_SPEED_LIMIT:
        raise ScenarioError(
            f"{path}.waypoints: the script moves at up to {speed:.3g} m/s; at most "
            f"{OBSTACLE_SPEED_LIMIT:g} m/s (space the waypoints' times further apart)"
        )
    if motion.extent() > limit:
        raise ScenarioError(
            f"{path}.waypoints: the cubic script overshoots its waypoints beyond "
            f"{limit:g} m (space the waypoints' times, or use linear interpolation)"
        )


def validate_faults(faults: FaultConfig) -> None:
    check_range(
        faults.encoder_noise_std, 0.0, 1.0, "faults.encoder_noise_std", unit="rad"
    )
    check_range(
        faults.controller_jitter_std, 0.0, 1.0, "faults.controller_jitter_std", unit="s"
    )
    check_range(
        faults.command_latency_steps,
        0,
        1000,
        "faults.command_latency_steps",
        integer=True,
    )
    check_range(
        faults.command_dropout_probability,
        0.0,
        1.0,
        "faults.command_dropout_probability",
    )
    if faults.target_freeze_time is not None:
        check_time(faults.target_freeze_time, "faults.target_freeze_time")
    # (Checked with no freeze time too: a NaN left there is a mistake.)
    check_time(faults.target_freeze_duration, "faults.target_freeze_duration")
    check_range(
        faults.target_timeout,
        1e-3,
        MAX_LONG_DURATION,
        "faults.target_timeout",
        unit="s",
    )
    if faults.target_jump_time is not None:
        check_time(faults.target_jump_time, "faults.target_jump_time")
    check_vector(
        faults.target_jump,
        3,
        "faults.target_jump",
        lo=-WORKSPACE_LIMIT,
        hi=WORKSPACE_LIMIT,
        unit="m",
    )
