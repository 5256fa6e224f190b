"""A warehouse scenario as data: the scene, the items, the camera, the
supervisor and the controller (the packaged ``hjb_drake/scenarios/warehouse.yaml`` holds
the shipped ones). Loaded like ``hjb_drake.apps.episode.scenario``: an unknown field or a value of
the wrong type is an error naming the file and the dotted field path.

(``pydrake.common.yaml`` reads the field types at run time: no postponed
annotations in this module.)
"""

from dataclasses import dataclass, field

from hjb_drake.apps.warehouse.config import (
    CameraConfig,
    ConveyorConfig,
    EstimatorConfig,
    SupervisorConfig,
    TableConfig,
)
from hjb_drake.apps.warehouse.scene import SCENE_FILES
from hjb_drake.control.configs import (
    ControllerConfig,
    HjbReachConfig,
    validate_any_controller,
)
from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.loading import (
    ScenarioError,
    check_attributes,
    check_nonnegative,
    check_positive,
    check_vector,
    load_typed,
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
    controller: ControllerConfig = field(default_factory=HjbReachConfig)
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


def validate_warehouse_scenario(scenario: WarehouseScenario) -> None:
    """Raises ScenarioError naming the first invalid field (however the
    scenario was built: from a file, or changed in Python)."""
    check_attributes(scenario)
    if scenario.scene not in SCENE_FILES:
        raise ScenarioError(
            f"scene: unknown scene {scenario.scene!r} (one of {list(SCENE_FILES)})"
        )
    validate_control_period(scenario.control_period)
    validate_any_controller(scenario.controller)
    validate_plant(scenario.plant, scenario.control_period)
    validate_command_stage(scenario.command_stage)
    validate_collision_cost(scenario.collision_cost)
    validate_faults(scenario.faults)
    if scenario.start_positions is not None:
        check_vector(scenario.start_positions, 6, "start_positions")
    validate_duration(
        scenario.duration, scenario.control_period, scenario.allow_long_duration
    )
    if scenario.scene == "table":
        if not scenario.table.items:
            raise ScenarioError("table.items: no items to pick")
        for i, item in enumerate(scenario.table.items):
            check_vector(item.position, 3, f"table.items[{i}].position")
        check_positive(scenario.table.item_height, "table.item_height")
    else:
        conveyor = scenario.conveyor
        if conveyor.max_items <= 0:
            raise ScenarioError(
                "conveyor.max_items: a pick scenario needs a finite number of "
                f"items (> 0), got {conveyor.max_items}"
            )
        for name in ("speed", "item_rate", "length", "item_height"):
            check_positive(getattr(conveyor, name), f"conveyor.{name}")
        check_vector(conveyor.start, 3, "conveyor.start")
        check_vector(conveyor.direction, 3, "conveyor.direction")
        low, high = conveyor.reach_window
        if not 0 <= low <= high <= conveyor.length:
            raise ScenarioError(
                "conveyor.reach_window: must satisfy 0 <= from <= to <= length"
            )
    camera = scenario.camera
    check_positive(camera.rate_hz, "camera.rate_hz")
    check_nonnegative(camera.latency, "camera.latency")
    check_nonnegative(camera.position_noise_std, "camera.position_noise_std")
    if not 0.0 <= camera.dropout_probability <= 1.0:
        raise ScenarioError("camera.dropout_probability: must be in [0, 1]")
    check_positive(scenario.estimator.period, "estimator.period")
    supervisor = scenario.supervisor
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
    check_nonnegative(supervisor.approach_height, "supervisor.approach_height")
    if supervisor.max_grasp_attempts < 1:
        raise ScenarioError("supervisor.max_grasp_attempts: must be >= 1")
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
