"""A warehouse scenario as data: the scene, the items, the camera, the
supervisor and the controller (the packaged ``hjb_drake/scenarios/warehouse.yaml`` holds
the shipped ones). Loaded like ``hjb_drake.apps.episode.scenario``: an unknown field or a value of
the wrong type is an error naming the file and the dotted field path.

(``pydrake.common.yaml`` reads the field types at run time: no postponed
annotations in this module.)
"""

from dataclasses import dataclass, field

import numpy as np

from hjb_drake.apps.warehouse.config import (
    CameraConfig,
    ConveyorConfig,
    EstimatorConfig,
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
    check_count,
    check_nonnegative,
    check_positive,
    check_vector,
    load_typed,
    unit_quaternion,
)
from hjb_drake.sim.configs import (
    CollisionCostConfig,
    CommandStageConfig,
    FaultConfig,
    IdealVelocityDriver,
    PlantConfig,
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
    control_period: float = DEFAULT_CONTROL_PERIOD
    # The command stage between the controller and the arm: acceleration
    # and velocity limits and position-limit braking, smooth stops (on by
    # default with the dynamic plant only; see CommandStageConfig).
    command_stage: CommandStageConfig = field(default_factory=CommandStageConfig)
    collision_cost: CollisionCostConfig = field(default_factory=CollisionCostConfig)
    # Start joint positions, rad; null for the scene's nominal configuration.
    start_positions: list[float] | None = None
    # The table case's items.
    table: TableConfig = field(default_factory=TableConfig)
    # The conveyor case's belt and items (max_items must be set: > 0).
    conveyor: ConveyorConfig = field(default_factory=ConveyorConfig)
    # Feed the supervisor the camera's filtered estimate of the item (true)
    # or the item's true pose and twist (false: perfect perception).
    use_camera: bool = True
    camera: CameraConfig = field(default_factory=CameraConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    supervisor: SupervisorConfig = field(default_factory=SupervisorConfig)
    # Simulated time, s: the run also ends once every item is placed or
    # skipped.
    duration: float = 60.0
    # Run a duration over an hour of simulated time (refused otherwise).
    allow_long_duration: bool = False
    # Seed of any randomness of the loop (measurement noise, random faults).
    random_seed: int = 0
    # Fault injection in the control loop (encoder noise, latency, jitter,
    # dropout, stale or jumping reference), as in an episode; off by default.
    faults: FaultConfig = field(default_factory=FaultConfig)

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
            for section in ("camera", "estimator"):
                unused[section] = (
                    f"use_camera is false ({section}.* is read with the camera)"
                )
        return unused


# (Its controller field holds every registered config type.)
declare_controller_field(WarehouseScenario)


def validate_warehouse_scenario(scenario: WarehouseScenario) -> None:
    """Raises ScenarioError naming the first invalid field (however the
    scenario was built: from a file, or changed in Python)."""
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
    check_count(scenario.random_seed, "random_seed")
    if scenario.start_positions is not None:
        check_vector(scenario.start_positions, 6, "start_positions")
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
    _validate_camera(scenario.camera)
    _validate_estimator(scenario.estimator)
    _validate_supervisor(scenario.supervisor)


def _validate_table(table) -> None:
    for i, item in enumerate(table.items):
        check_vector(item.position, 3, f"table.items[{i}].position")
    check_positive(table.item_height, "table.item_height")
    # (Not warned of here: the systems that use it warn of its norm.)
    unit_quaternion(
        table.grasp_quaternion_wxyz, "table.grasp_quaternion_wxyz", warn=False
    )


def _validate_conveyor(conveyor) -> None:
    check_count(conveyor.max_items, "conveyor.max_items")
    for name in ("speed", "item_rate", "length", "item_height"):
        check_positive(getattr(conveyor, name), f"conveyor.{name}")
    check_nonnegative(conveyor.first_spawn_time, "conveyor.first_spawn_time")
    check_nonnegative(conveyor.approach_height, "conveyor.approach_height")
    check_vector(conveyor.start, 3, "conveyor.start")
    check_vector(conveyor.direction, 3, "conveyor.direction")
    if np.linalg.norm(conveyor.direction) < 1e-9:
        raise ScenarioError("conveyor.direction: must be nonzero")
    if not conveyor.lateral_offsets:
        raise ScenarioError(
            "conveyor.lateral_offsets: at least one offset ([0] for none)"
        )
    check_vector(
        conveyor.lateral_offsets,
        len(conveyor.lateral_offsets),
        "conveyor.lateral_offsets",
    )
    check_vector(conveyor.reach_window, 2, "conveyor.reach_window")
    low, high = conveyor.reach_window
    if not 0 <= low <= high <= conveyor.length:
        raise ScenarioError(
            "conveyor.reach_window: must satisfy 0 <= from <= to <= length"
        )
    unit_quaternion(
        conveyor.grasp_quaternion_wxyz, "conveyor.grasp_quaternion_wxyz", warn=False
    )


def _validate_camera(camera) -> None:
    check_positive(camera.rate_hz, "camera.rate_hz")
    check_count(camera.random_seed, "camera.random_seed")
    check_nonnegative(camera.latency, "camera.latency")
    check_nonnegative(camera.position_noise_std, "camera.position_noise_std")
    if not 0.0 <= camera.dropout_probability <= 1.0:
        raise ScenarioError("camera.dropout_probability: must be in [0, 1]")
    for i, blackout in enumerate(camera.blackouts):
        check_nonnegative(blackout.start, f"camera.blackouts[{i}].start")
        check_nonnegative(blackout.end, f"camera.blackouts[{i}].end")
        if blackout.end < blackout.start:
            raise ScenarioError(
                f"camera.blackouts[{i}]: ends ({blackout.end}) before it starts "
                f"({blackout.start})"
            )


def _validate_estimator(estimator) -> None:
    for name in ("period", "measurement_noise_std", "stale_timeout", "reset_distance"):
        check_positive(getattr(estimator, name), f"estimator.{name}")
    for name in ("acceleration_noise_std", "initial_velocity_std"):
        check_nonnegative(getattr(estimator, name), f"estimator.{name}")


def _validate_supervisor(supervisor) -> None:
    for name in (
        "move_speed",
        "descend_speed",
        "position_tolerance",
        "orientation_tolerance_deg",
        "relative_speed_tolerance",
        "capture_radius",
        "max_item_time",
        "max_stale_time",
        "reach_radius",
        "approach_tolerance",
    ):
        check_positive(getattr(supervisor, name), f"supervisor.{name}")
    for name in ("approach_height", "carry_height", "release_gap"):
        check_nonnegative(getattr(supervisor, name), f"supervisor.{name}")
    check_count(supervisor.max_grasp_attempts, "supervisor.max_grasp_attempts", 1)
    if supervisor.box_floor is not None:
        check_vector(supervisor.box_floor, 3, "supervisor.box_floor")
    if not supervisor.box_slots:
        raise ScenarioError("supervisor.box_slots: at least one place is needed")
    for i, slot in enumerate(supervisor.box_slots):
        check_vector(slot, 2, f"supervisor.box_slots[{i}]")
    if supervisor.home is not None:
        check_vector(supervisor.home, 3, "supervisor.home")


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
