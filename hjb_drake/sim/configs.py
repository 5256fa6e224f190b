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
from hjb_drake.loading import (
    ScenarioError,
    check_count,
    check_nonnegative,
    check_positive,
    check_vector,
)


@dataclass
class VelocityServoDriver:
    """The arm as the UR10's servo drives it under ``speedj`` ("dynamic"): a
    discrete MultibodyPlant with gravity, each joint a PD-controlled actuator
    (Drake's ``desired_state`` input) tracking the integral of the velocity
    command, plus gravity compensation, within the effort limits."""

    # Joint PD servo gains (N m/rad, N m s/rad).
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
    # period).
    multibody_plant: MultibodyPlantConfig = field(
        default_factory=_default_multibody_plant
    )
    # Standard deviation of Gaussian joint-position measurement noise seen
    # by the controller (rad), sampled at the control period from
    # `random_seed`; 0 for none. The observer and the logs see the truth.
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
    # hjb_drake.control.command_stage.DEFAULT_ACCELERATION).
    acceleration_limits: list[float] = field(default_factory=_default_accelerations)
    # Optional per-joint jerk limits, rad/s³ (null: none); they yield to the
    # velocity, acceleration and position-limit bounds.
    jerk_limits: list[float] | None = None
    # Per-joint velocity limits, rad/s; null: the arm model's (the UR10's
    # 2.09 / 3.14 rad/s).
    velocity_limits: list[float] | None = None
    # The braking stops every joint this far inside its position limits, rad.
    position_margin: float = 0.0
    # The command latency the controller predicts across, control periods:
    # it computes on the positions the arm will have when the command acts
    # (the commands still on their way integrated) and the target that far
    # ahead. null (the default): estimated at every tick from how the arm
    # moved and the commands sent (hjb_drake.control.latency; a UR10 behind
    # RTDE has about 1 to 2 periods, the simulated servo's lag adds about
    # 1); 0: no prediction.
    latency_periods: int | None = None
    # The protective stop, rad (null: none): while any measured joint is
    # farther than this from its commanded position (the integral of the
    # commands sent), the stage ramps the arm to rest and holds it there, as
    # a UR10 stops on a collision. Only a contact holds or pushes the arm
    # that far (the dynamic plant's servo lags by a few mrad at full
    # speed); under command latency the predicted positions are compared.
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


# The control periods a scenario may ask for, s: from a 1 kHz servo loop to
# 10 Hz (past which the sampled laws are no longer the paper's).
MIN_CONTROL_PERIOD = 0.001
MAX_CONTROL_PERIOD = 0.1
# The longest simulated duration a scenario runs without `allow_long_duration`,
# s: an hour of simulated time (minutes of wall time at least).
MAX_DURATION = 3600.0


def validate_control_period(control_period: float) -> None:
    """Raises ScenarioError unless the control period is a number of seconds
    in [MIN_CONTROL_PERIOD, MAX_CONTROL_PERIOD]."""
    check_positive(control_period, "control_period")
    if not MIN_CONTROL_PERIOD <= control_period <= MAX_CONTROL_PERIOD:
        raise ScenarioError(
            f"control_period: must be between {MIN_CONTROL_PERIOD:g} and "
            f"{MAX_CONTROL_PERIOD:g} s, got {control_period:g}"
        )


def validate_duration(
    duration: float, control_period: float, allow_long_duration: bool
) -> None:
    """Raises ScenarioError unless the duration is longer than one control
    period and, without `allow_long_duration`, at most MAX_DURATION."""
    check_positive(duration, "duration")
    if not duration > control_period:
        raise ScenarioError(
            f"duration: must be longer than one control period "
            f"({control_period:g} s), got {duration:g}"
        )
    if duration > MAX_DURATION and not allow_long_duration:
        raise ScenarioError(
            f"duration: {duration:g} s is more than {MAX_DURATION:g} s of "
            "simulated time; set allow_long_duration: true to run it anyway"
        )


def validate_plant(plant: PlantConfig, control_period: float) -> None:
    """Raises ScenarioError naming the first invalid ``plant`` field."""
    driver = plant.driver
    if isinstance(driver, VelocityServoDriver):
        check_vector(driver.kp, 6, "plant.driver.kp", positive=True)
        check_vector(driver.kd, 6, "plant.driver.kd", positive=True)
        time_step = plant.multibody_plant.time_step
        check_positive(time_step, "plant.multibody_plant.time_step")
        steps = control_period / time_step
        if abs(steps - round(steps)) > 1e-9:
            raise ScenarioError(
                "plant.multibody_plant.time_step: must divide control_period "
                f"({control_period} / {time_step} = {steps:.4g})"
            )
    if not (
        math.isfinite(plant.measurement_noise_std) and plant.measurement_noise_std >= 0
    ):
        raise ScenarioError("plant.measurement_noise_std: must be >= 0")


def validate_command_stage(stage: CommandStageConfig) -> None:
    """Raises ScenarioError naming the first invalid ``command_stage``
    field."""
    check_vector(
        stage.acceleration_limits, 6, "command_stage.acceleration_limits", positive=True
    )
    if stage.jerk_limits is not None:
        check_vector(stage.jerk_limits, 6, "command_stage.jerk_limits", positive=True)
    if stage.velocity_limits is not None:
        check_vector(
            stage.velocity_limits, 6, "command_stage.velocity_limits", positive=True
        )
    latency = stage.latency_periods
    if latency is not None and not 0 <= latency <= MAX_PREDICTED_PERIODS - 1:
        raise ScenarioError(
            f"command_stage.latency_periods: must be null or an integer in "
            f"[0, {MAX_PREDICTED_PERIODS - 1}], got {latency}"
        )
    margin = stage.position_margin
    if not (math.isfinite(margin) and 0.0 <= margin <= 0.5):
        raise ScenarioError(
            f"command_stage.position_margin: must be in [0, 0.5] rad, got {margin}"
        )
    if stage.following_error_limit is not None:
        check_positive(
            stage.following_error_limit, "command_stage.following_error_limit"
        )


def validate_collision_cost(cost: CollisionCostConfig) -> None:
    if cost.w < 0.0 or not math.isfinite(cost.w):
        raise ScenarioError("collision_cost.w: must be >= 0")
    check_positive(cost.k, "collision_cost.k")


# The largest coordinate or size of an obstacle, m, and its largest speed,
# m/s: far beyond any scene (the UR10 reaches 1.3 m), a guard against the
# overflow of SceneGraph's distance queries (a 1e300 m sphere fails a Drake
# assertion; 1e10 m still works).
OBSTACLE_LENGTH_LIMIT = 1e6
OBSTACLE_SPEED_LIMIT = 1e3


def _within(values, limit: float, unit: str, path: str) -> None:
    # (Called once the values are known to be finite numbers.)
    if max(abs(float(v)) for v in values) > limit:
        raise ScenarioError(f"{path}: must be within {limit:g} {unit}, got {values}")


def validate_obstacle(obstacle, path: str) -> None:
    check_vector(obstacle.center, 3, f"{path}.center")
    _within(obstacle.center, OBSTACLE_LENGTH_LIMIT, "m", f"{path}.center")
    check_vector(obstacle.velocity, 3, f"{path}.velocity")
    _within(obstacle.velocity, OBSTACLE_SPEED_LIMIT, "m/s", f"{path}.velocity")
    if isinstance(obstacle, BoxObstacle):
        check_vector(obstacle.size, 3, f"{path}.size", positive=True)
        _within(obstacle.size, OBSTACLE_LENGTH_LIMIT, "m", f"{path}.size")
    else:
        check_positive(obstacle.radius, f"{path}.radius")
        _within([obstacle.radius], OBSTACLE_LENGTH_LIMIT, "m", f"{path}.radius")
    if isinstance(obstacle, CylinderObstacle):
        check_positive(obstacle.length, f"{path}.length")
        _within([obstacle.length], OBSTACLE_LENGTH_LIMIT, "m", f"{path}.length")
    if not isinstance(obstacle, SphereObstacle):
        check_vector(obstacle.rpy_deg, 3, f"{path}.rpy_deg")


def validate_faults(faults: FaultConfig) -> None:
    check_nonnegative(faults.encoder_noise_std, "faults.encoder_noise_std")
    check_nonnegative(faults.controller_jitter_std, "faults.controller_jitter_std")
    check_count(faults.command_latency_steps, "faults.command_latency_steps")
    p = faults.command_dropout_probability
    if not (0.0 <= p <= 1.0):
        raise ScenarioError(f"faults.command_dropout_probability: not in [0, 1]: {p}")
    if faults.target_freeze_time is not None:
        check_nonnegative(faults.target_freeze_time, "faults.target_freeze_time")
    # (Checked with no freeze time too: a NaN left there is a mistake.)
    check_nonnegative(faults.target_freeze_duration, "faults.target_freeze_duration")
    check_positive(faults.target_timeout, "faults.target_timeout")
    if faults.target_jump_time is not None:
        check_nonnegative(faults.target_jump_time, "faults.target_jump_time")
    check_vector(faults.target_jump, 3, "faults.target_jump")
