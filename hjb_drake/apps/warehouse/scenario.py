"""A warehouse scenario as data: the scene, the items, the camera, the
supervisor and the controller (the packaged ``hjb_drake/scenarios/warehouse.yaml`` holds
the shipped ones). Loaded like ``hjb_drake.apps.episode.scenario``: an unknown field or a value of
the wrong type is an error naming the file and the dotted field path.

(``pydrake.common.yaml`` reads the field types at run time: no postponed
annotations in this module.)
"""

from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import RenderEngineVtkParams

from hjb_drake.apps.warehouse.config import (
    CameraConfig,
    ConveyorConfig,
    EstimatorConfig,
    RenderedCameraConfig,
    SensorConfig,
    SupervisorConfig,
    TableConfig,
)
from hjb_drake.apps.warehouse.scene import SCENE_FILES
from hjb_drake.control.configs import HjbReachConfig
from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.control.registry import (
    controller_union,
    declare_controller_field,
    validate_controller,
)
from hjb_drake.loading import (
    ScenarioError,
    check_attributes,
    check_range,
    check_vector,
    load_typed,
    unit_quaternion,
)
from hjb_drake.sim.configs import (
    MAX_ENTRIES,
    MAX_LONG_DURATION,
    QUATERNION_ELEMENT_LIMIT,
    CollisionCostConfig,
    CommandStageConfig,
    FaultConfig,
    IdealVelocityDriver,
    PlantConfig,
    check_joint_angles,
    check_length,
    check_position,
    check_seed,
    check_time,
    validate_collision_cost,
    validate_command_stage,
    validate_control_period,
    validate_duration,
    validate_faults,
    validate_plant,
)


def _kinematic_plant() -> PlantConfig:
    return PlantConfig(driver=IdealVelocityDriver())


@dataclass
class WarehouseScenario:
    # A short name, used for output files.
    name: str = "warehouse"
    # One line saying what this scenario is.
    description: str = ""
    # "table" (case I: static items among clutter into a box) or "conveyor"
    # (case II: moving items off a belt into a box).
    scene: str = "table"
    # The arm: "kinematic" (ideal velocity tracking, the default here: the
    # items are not simulated physically either) or "dynamic".
    plant: PlantConfig = field(default_factory=_kinematic_plant)
    # The controller, by tag as in an episode: hjb_reach by default (the
    # closed-form law with a joint goal from closed-form IK: it reaches
    # every pick and steers around the scene's clutter, masts and box
    # walls), !HjbConfig (the paper's eq. 17, with the collision cost of
    # eq. 16 on while carrying), !HjbAvoidConfig or a baseline.
    controller: controller_union() = field(default_factory=HjbReachConfig)
    # The control period, s (the supervisor runs at it too).
    # Range: [0.001, 0.1] s.
    control_period: float = DEFAULT_CONTROL_PERIOD
    # The command stage between the controller and the arm: acceleration
    # and velocity limits and position-limit braking, smooth stops (on by
    # default with the dynamic plant only; see CommandStageConfig).
    command_stage: CommandStageConfig = field(default_factory=CommandStageConfig)
    collision_cost: CollisionCostConfig = field(default_factory=CollisionCostConfig)
    # Start joint positions, rad; null for the scene's nominal configuration.
    # Range: null or each in [-4π, 4π] rad.
    start_positions: list[float] | None = None
    # The table case's items.
    table: TableConfig = field(default_factory=TableConfig)
    # The conveyor case's belt and items (max_items must be set: > 0).
    conveyor: ConveyorConfig = field(default_factory=ConveyorConfig)
    # Feed the supervisor the camera's filtered estimate of the item (true)
    # or the item's true pose and twist (false: perfect perception).
    use_camera: bool = True
    # Which camera: "rendered" (Drake's RgbdSensor renders the scene and an
    # OpenCV detector finds the item in its colour and depth images:
    # rendered_camera.*) or "pose_noise" (the item's true pose plus noise,
    # late and with dropouts: camera.*; fast, nothing rendered).
    camera_kind: str = "rendered"
    # The pose-noise camera.
    camera: CameraConfig = field(default_factory=CameraConfig)
    # The rendered camera.
    rendered_camera: RenderedCameraConfig = field(default_factory=RenderedCameraConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    supervisor: SupervisorConfig = field(default_factory=SupervisorConfig)
    # Simulated time, s: the run also ends once every item is placed or
    # skipped.
    # Range: (control_period, 3600] s; up to 1e6 s with allow_long_duration.
    duration: float = 60.0
    # Run a duration over an hour of simulated time (refused otherwise).
    allow_long_duration: bool = False
    # Seed of any randomness of the loop (measurement noise, random faults).
    # Range: a whole number in [0, 2147483646].
    random_seed: int = 0
    # Fault injection in the control loop (encoder noise, latency, jitter,
    # dropout, stale or jumping reference), as in an episode; off by default.
    faults: FaultConfig = field(default_factory=FaultConfig)

    def camera_timing(self) -> tuple[float, float]:
        """(frame rate, Hz; latency from capture to measurement, s) of the
        camera ``camera_kind`` names."""
        if self.camera_kind == "rendered":
            from hjb_drake.apps.warehouse.rendered_camera import sensor_config

            sensor = sensor_config(self.rendered_camera, self.scene)
            return sensor.fps, sensor.output_delay
        return self.camera.rate_hz, self.camera.latency

    def set_camera_latency(self, latency: float) -> None:
        """Sets the latency (s) of the camera ``camera_kind`` names (the
        rendered one's ``sensor.output_delay``, the scene's sensor copied
        in when the scenario names none)."""
        if self.camera_kind == "rendered":
            from hjb_drake.apps.warehouse.rendered_camera import sensor_config

            self.rendered_camera.sensor = sensor_config(
                self.rendered_camera, self.scene
            )
            self.rendered_camera.sensor.output_delay = latency
        else:
            self.camera.latency = latency

    def unused_fields(self) -> dict[str, str]:
        """The sections this scenario does not read, each with why (a
        ``--set`` of one would change nothing: `hjb_drake.cli.overrides`
        refuses it)."""
        unused = {}
        if self.scene != "table":
            unused["table"] = (
                f"scene is {self.scene!r} (table.* is read by scene: table)"
            )
        if self.scene != "conveyor":
            unused["conveyor"] = (
                f"scene is {self.scene!r} (conveyor.* is read by scene: conveyor)"
            )
        if not self.use_camera:
            for section in ("camera", "rendered_camera", "estimator"):
                unused[section] = (
                    f"use_camera is false ({section}.* is read with the camera)"
                )
        elif self.camera_kind == "rendered":
            unused["camera"] = (
                "camera_kind is 'rendered' (camera.* is read by camera_kind: "
                "pose_noise)"
            )
        else:
            unused["rendered_camera"] = (
                f"camera_kind is {self.camera_kind!r} (rendered_camera.* is read "
                "by camera_kind: rendered)"
            )
        return unused


# (Its controller field holds every registered config type.)
declare_controller_field(WarehouseScenario)


def validate_warehouse_scenario(scenario: WarehouseScenario) -> None:
    """Raises ScenarioError naming the first invalid field (however the
    scenario was built: from a file, or changed in Python). Every numeric
    field has a range (stated in the comment above it)."""
    check_attributes(scenario)
    if scenario.scene not in SCENE_FILES:
        raise ScenarioError(
            f"scene: unknown scene {scenario.scene!r} (one of {list(SCENE_FILES)})"
        )
    validate_control_period(scenario.control_period)
    validate_controller(scenario.controller)
    validate_plant(scenario.plant, scenario.control_period)
    validate_command_stage(scenario.command_stage)
    validate_collision_cost(scenario.collision_cost)
    validate_faults(scenario.faults)
    check_seed(scenario.random_seed, "random_seed")
    if scenario.start_positions is not None:
        check_joint_angles(scenario.start_positions, "start_positions")
    validate_duration(
        scenario.duration, scenario.control_period, scenario.allow_long_duration
    )
    # Every section is checked whichever scene runs (a value left wrong in
    # the other one is a mistake too); what only one scene needs, for it.
    _validate_table(scenario.table)
    _validate_conveyor(scenario.conveyor)
    if scenario.scene == "table" and not scenario.table.items:
        raise ScenarioError("table.items: no items to pick")
    if scenario.scene == "conveyor" and scenario.conveyor.max_items <= 0:
        raise ScenarioError(
            "conveyor.max_items: a pick scenario needs a finite number of "
            f"items (> 0), got {scenario.conveyor.max_items}"
        )
    if scenario.camera_kind not in CAMERA_KINDS:
        raise ScenarioError(
            f"camera_kind: unknown camera {scenario.camera_kind!r} "
            f"(one of {list(CAMERA_KINDS)})"
        )
    _validate_camera(scenario.camera)
    validate_rendered_camera(scenario.rendered_camera)
    _validate_estimator(scenario.estimator)
    _validate_supervisor(scenario.supervisor)


def _grasp_quaternion(value, path: str) -> None:
    check_vector(
        value, 4, path, lo=-QUATERNION_ELEMENT_LIMIT, hi=QUATERNION_ELEMENT_LIMIT
    )
    # (Not warned of here: the systems that use it warn of its norm.)
    unit_quaternion(value, path, warn=False)


def _validate_table(table) -> None:
    check_length(table.items, MAX_ENTRIES, "table.items")
    for i, item in enumerate(table.items):
        check_position(item.position, f"table.items[{i}].position")
    check_range(table.item_height, 1e-3, 1.0, "table.item_height", unit="m")
    _grasp_quaternion(table.grasp_quaternion_wxyz, "table.grasp_quaternion_wxyz")


def _validate_conveyor(conveyor) -> None:
    check_range(conveyor.max_items, 0, 10_000, "conveyor.max_items", integer=True)
    check_range(conveyor.length, 1e-3, 10.0, "conveyor.length", unit="m")
    check_range(conveyor.speed, 1e-3, 5.0, "conveyor.speed", unit="m/s")
    check_range(conveyor.item_rate, 1e-3, 100.0, "conveyor.item_rate", unit="1/s")
    check_range(conveyor.item_height, 1e-3, 1.0, "conveyor.item_height", unit="m")
    check_time(conveyor.first_spawn_time, "conveyor.first_spawn_time")
    check_range(
        conveyor.approach_height, 0.0, 1.0, "conveyor.approach_height", unit="m"
    )
    check_position(conveyor.start, "conveyor.start")
    check_vector(conveyor.direction, 3, "conveyor.direction", lo=-1e3, hi=1e3)
    if np.linalg.norm(conveyor.direction) < 1e-9:
        raise ScenarioError("conveyor.direction: must be nonzero")
    offsets = conveyor.lateral_offsets
    if not offsets:
        raise ScenarioError(
            "conveyor.lateral_offsets: at least one offset ([0] for none)"
        )
    check_vector(
        offsets,
        tuple(range(1, 101)) if isinstance(offsets, list) else 1,
        "conveyor.lateral_offsets",
        lo=-3.0,
        hi=3.0,
        unit="m",
    )
    check_vector(conveyor.reach_window, 2, "conveyor.reach_window")
    low, high = conveyor.reach_window
    if not 0 <= low <= high <= conveyor.length:
        raise ScenarioError(
            "conveyor.reach_window: must satisfy 0 <= from <= to <= "
            f"conveyor.length ({conveyor.length:g} m), got "
            f"{list(conveyor.reach_window)}"
        )
    _grasp_quaternion(conveyor.grasp_quaternion_wxyz, "conveyor.grasp_quaternion_wxyz")


# The cameras a scenario names by camera_kind.
CAMERA_KINDS = ("rendered", "pose_noise")


def _validate_blackouts(blackouts, path: str) -> None:
    check_length(blackouts, MAX_ENTRIES, path)
    for i, blackout in enumerate(blackouts):
        check_time(blackout.start, f"{path}[{i}].start")
        check_time(blackout.end, f"{path}[{i}].end")
        if blackout.end < blackout.start:
            raise ScenarioError(
                f"{path}[{i}]: ends ({blackout.end}) before it starts "
                f"({blackout.start})"
            )


def _validate_sensor(sensor, path: str) -> None:
    for name in ("width", "height"):
        check_range(getattr(sensor, name), 16, 4096, f"{path}.{name}", integer=True)
    check_range(sensor.fps, 0.1, 1000.0, f"{path}.fps", unit="Hz")
    check_range(sensor.output_delay, 0.0, 10.0, f"{path}.output_delay", unit="s")
    check_time(sensor.capture_offset, f"{path}.capture_offset")
    focal = sensor.focal
    if isinstance(focal, SensorConfig.FovDegrees):
        for axis in ("x", "y"):
            value = getattr(focal, axis)
            if value is not None:
                check_range(
                    value,
                    0.0,
                    180.0,
                    f"{path}.focal.{axis}",
                    lo_open=True,
                    hi_open=True,
                    unit="deg",
                )
    else:
        for axis in ("x", "y"):
            value = getattr(focal, axis)
            if value is not None:
                check_range(
                    value, 0.0, 1e5, f"{path}.focal.{axis}", lo_open=True, unit="px"
                )
    for near, far in (("clipping_near", "clipping_far"), ("z_near", "z_far")):
        lo, hi = getattr(sensor, near), getattr(sensor, far)
        check_range(lo, 0.0, 1e4, f"{path}.{near}", lo_open=True, unit="m")
        check_range(hi, 0.0, 1e4, f"{path}.{far}", lo_open=True, unit="m")
        if not lo < hi:
            raise ScenarioError(f"{path}.{far}: must exceed {near} ({lo:g} m)")
    if sensor.X_PB.base_frame not in (None, "", "world"):
        raise ScenarioError(
            f"{path}.X_PB.base_frame: the warehouse camera is posed in the world "
            f"(null or world), got {sensor.X_PB.base_frame!r}"
        )
    check_position(sensor.X_PB.translation, f"{path}.X_PB.translation")
    renderer = sensor.renderer_class
    if not isinstance(renderer, RenderEngineVtkParams) and renderer not in (
        "",
        "RenderEngineVtk",
    ):
        raise ScenarioError(
            f"{path}.renderer_class: the warehouse camera renders with "
            f"RenderEngineVtk (a !RenderEngineVtkParams), got {renderer!r}"
        )
    try:
        sensor.MakeCameras()
    except RuntimeError as exc:
        raise ScenarioError(f"{path}: {exc}") from None
    if sensor.X_PB.GetDeterministicValue().IsExactlyIdentity():
        raise ScenarioError(
            f"{path}.X_PB: not given (the identity: the camera at the world's "
            "origin, looking up); a sensor replaces the scene's camera whole, "
            "so give its pose"
        )


def validate_rendered_camera(camera, path: str = "rendered_camera") -> None:
    """Raises ScenarioError naming the first invalid field of a
    RenderedCameraConfig."""
    if camera.sensor is not None:
        _validate_sensor(camera.sensor, f"{path}.sensor")
    check_vector(
        camera.mount_error_translation,
        3,
        f"{path}.mount_error_translation",
        lo=-1.0,
        hi=1.0,
        unit="m",
    )
    check_vector(
        camera.mount_error_rpy_deg,
        3,
        f"{path}.mount_error_rpy_deg",
        lo=-45.0,
        hi=45.0,
        unit="deg",
    )
    check_range(camera.dropout_probability, 0.0, 1.0, f"{path}.dropout_probability")
    _validate_blackouts(camera.blackouts, f"{path}.blackouts")
    check_seed(camera.random_seed, f"{path}.random_seed")
    check_range(
        camera.hue_tolerance_deg, 1.0, 90.0, f"{path}.hue_tolerance_deg", unit="deg"
    )
    check_range(
        camera.footprint_tolerance, 1e-3, 0.1, f"{path}.footprint_tolerance", unit="m"
    )
    check_range(
        camera.surface_tolerance, 1e-3, 1.0, f"{path}.surface_tolerance", unit="m"
    )
    check_time(camera.picture_period, f"{path}.picture_period")


def _validate_camera(camera) -> None:
    check_range(camera.rate_hz, 0.1, 1000.0, "camera.rate_hz", unit="Hz")
    check_seed(camera.random_seed, "camera.random_seed")
    check_range(camera.latency, 0.0, 10.0, "camera.latency", unit="s")
    check_range(
        camera.position_noise_std, 0.0, 1.0, "camera.position_noise_std", unit="m"
    )
    check_range(camera.dropout_probability, 0.0, 1.0, "camera.dropout_probability")
    _validate_blackouts(camera.blackouts, "camera.blackouts")


def _validate_estimator(estimator) -> None:
    check_range(estimator.period, 1e-3, 1.0, "estimator.period", unit="s")
    check_range(
        estimator.measurement_noise_std,
        1e-6,
        1.0,
        "estimator.measurement_noise_std",
        unit="m",
    )
    check_range(
        estimator.acceleration_noise_std, 0.0, 100.0, "estimator.acceleration_noise_std"
    )
    check_range(
        estimator.initial_velocity_std,
        0.0,
        10.0,
        "estimator.initial_velocity_std",
        unit="m/s",
    )
    check_range(
        estimator.stale_timeout,
        1e-3,
        MAX_LONG_DURATION,
        "estimator.stale_timeout",
        unit="s",
    )
    check_range(
        estimator.reset_distance, 1e-3, 10.0, "estimator.reset_distance", unit="m"
    )


# The supervisor's ranges: (lo, hi, unit) of each numeric field.
_SUPERVISOR_RANGES = {
    "approach_height": (0.0, 1.0, "m"),
    "carry_height": (0.0, 2.0, "m"),
    "move_speed": (1e-3, 5.0, "m/s"),
    "descend_speed": (1e-3, 5.0, "m/s"),
    "approach_tolerance": (1e-4, 1.0, "m"),
    "position_tolerance": (1e-4, 1.0, "m"),
    "orientation_tolerance_deg": (1e-3, 180.0, "deg"),
    "relative_speed_tolerance": (1e-4, 5.0, "m/s"),
    "capture_radius": (1e-4, 1.0, "m"),
    "max_item_time": (1e-3, MAX_LONG_DURATION, "s"),
    "max_stale_time": (1e-3, MAX_LONG_DURATION, "s"),
    "reach_radius": (1e-3, 10.0, "m"),
    "release_gap": (0.0, 1.0, "m"),
}


def _validate_supervisor(supervisor) -> None:
    for name, (lo, hi, unit) in _SUPERVISOR_RANGES.items():
        check_range(getattr(supervisor, name), lo, hi, f"supervisor.{name}", unit=unit)
    check_range(
        supervisor.max_grasp_attempts,
        1,
        100,
        "supervisor.max_grasp_attempts",
        integer=True,
    )
    if supervisor.box_floor is not None:
        check_position(supervisor.box_floor, "supervisor.box_floor")
    slots = supervisor.box_slots
    if not slots:
        raise ScenarioError("supervisor.box_slots: at least one place is needed")
    check_length(slots, MAX_ENTRIES, "supervisor.box_slots")
    for i, slot in enumerate(slots):
        check_vector(slot, 2, f"supervisor.box_slots[{i}]", lo=-2.0, hi=2.0, unit="m")
    if supervisor.home is not None:
        check_position(supervisor.home, "supervisor.home")


def load_warehouse_scenario(path, name: str | None = None) -> WarehouseScenario:
    """Loads and validates a warehouse scenario (``FILE:NAME`` accepted).

    Raises:
        ScenarioError: naming the file and field of the first problem.
    """
    return load_typed(
        path,
        name,
        schema=WarehouseScenario,
        validate=validate_warehouse_scenario,
        root="warehouse",
        kind="warehouse",
    )
