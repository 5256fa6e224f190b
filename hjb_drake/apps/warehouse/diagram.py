"""The warehouse builder: a warehouse scenario in, the pick-and-place
diagram and its named parts out.

    item source ──item_pose──▶ camera ──▶ Kalman filter ──item pose, twist──┐
    (table | conveyor) ◀──done_through── supervisor ◀──────────────────────┘
                                          │ desired_pose, desired_twist,
                                          │ collision_cost (while carrying)
                                          ▼
               control loop (controller ──velocity_command──▶ UR10 station
               + noise, faults, loggers)     (scene + suction gripper, SceneGraph)
    supervisor ──item_poses──▶ item geometry (drawn);  SceneGraph ──▶ clearance

The control loop is the one every application shares (`hjb_drake.sim.loop`):
any controller a scenario names, the scenario's measurement noise and
faults, the same loggers. Systems: ``ur10.*`` (the station, with the scene
and the gripper welded in its plant), ``controller`` (and the loop's fault
systems), ``items`` (the source), ``camera`` and ``item_estimator`` (with
``use_camera``; the rendered camera adds its ``camera.sensor``, an
RgbdSensor, and ``camera.pictures``), ``supervisor``, ``item_geometry``, ``scene_clearance`` and
the loggers ``log.<signal>``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import VectorLogSink
from pydrake.systems.sensors import RgbdSensor

from hjb_drake.apps.warehouse.camera import ConstantVelocityKalmanFilter, ItemCamera
from hjb_drake.apps.warehouse.conveyor import ConveyorTargetSource
from hjb_drake.apps.warehouse.item_detector import DetectionSettings
from hjb_drake.apps.warehouse.item_geometry import ItemGeometry
from hjb_drake.apps.warehouse.items import TableLayout, belt_source_positions
from hjb_drake.apps.warehouse.rendered_camera import (
    CameraPictures,
    ItemFinder,
    RenderedItemCamera,
    add_rgbd_sensor,
    believed_pose,
    intrinsics,
    sensor_config,
    true_pose,
)
from hjb_drake.apps.warehouse.scenario import WarehouseScenario
from hjb_drake.apps.warehouse.scene import (
    BOX_FLOORS,
    NOMINAL_POSITIONS,
    NOMINAL_TCP_POSITIONS,
    PICK_REGIONS,
    TCP_OFFSET,
    add_suction_gripper,
    add_warehouse_scene,
    arm_geometry_ids,
    obstacle_centers,
    scene_geometry_ids,
    scene_obstacles,
)
from hjb_drake.apps.warehouse.supervisor import PickPlaceSupervisor
from hjb_drake.apps.warehouse.table_items import TableItemSource
from hjb_drake.control.registry import ControllerContext, make_controller
from hjb_drake.geometry.arm_spheres import ArmSpheres
from hjb_drake.model.arm import make_arm_model
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.sim.logs import add_loggers
from hjb_drake.sim.loop import add_control_loop
from hjb_drake.sim.station import Ur10Station, add_ur10_station
from hjb_drake.systems.scene_clearance import SceneClearanceObserver
from hjb_drake.systems.velocity_controller import JointVelocityController

# Clearances beyond this are not measured (reported as this), m.
CLEARANCE_CUTOFF = 0.2
# The drawn items' footprint (x, y), m.
ITEM_FOOTPRINT = (0.06, 0.06)
# The reference may go this far below the items' known grasp height, m.
GRASP_HEIGHT_MARGIN = 0.005


@dataclass
class WarehouseDiagram:
    """The built diagram and handles to its named parts."""

    diagram: Diagram
    station: Ur10Station
    kinematics: ArmKinematics
    controller: JointVelocityController
    source: TableItemSource | ConveyorTargetSource
    supervisor: PickPlaceSupervisor
    clearance: SceneClearanceObserver
    camera: ItemCamera | RenderedItemCamera | None = None
    estimator: ConstantVelocityKalmanFilter | None = None
    # The rendered camera's RgbdSensor and picture keeper (camera_kind:
    # rendered; pictures only with rendered_camera.picture_period > 0).
    sensor: RgbdSensor | None = None
    pictures: CameraPictures | None = None
    # Loggers at the control period, by signal name.
    loggers: dict[str, VectorLogSink] = field(default_factory=dict)


@dataclass
class _Items:
    """The item source and what the supervisor is told about the items."""

    source: TableItemSource | ConveyorTargetSource
    grasp_quaternion_wxyz: list[float]
    num_items: int
    item_height: float
    # The lowest grasp height of any item (W z), m.
    grasp_height: float
    # Every item's grasp point on its source at time t, (N, 3).
    source_positions: Callable[[float], np.ndarray]


def _add_items(builder, scenario: WarehouseScenario) -> _Items:
    if scenario.scene == "table":
        layout = TableLayout.from_config(scenario.table)
        source = TableItemSource(layout, scenario.table.grasp_quaternion_wxyz)
        return _Items(
            builder.AddNamedSystem("items", source),
            scenario.table.grasp_quaternion_wxyz,
            layout.num_items,
            scenario.table.item_height,
            float(layout.positions[:, 2].min()),
            layout.source_positions,
        )
    conveyor = scenario.conveyor
    source = builder.AddNamedSystem("items", ConveyorTargetSource(conveyor))
    num_items = conveyor.max_items
    return _Items(
        source,
        conveyor.grasp_quaternion_wxyz,
        num_items,
        conveyor.item_height,
        float(source.belt.grasp_point(0, 0.0)[2]),
        lambda t: belt_source_positions(source.belt, num_items, t),
    )


def build_warehouse_diagram(
    scenario: WarehouseScenario, *, meshcat: Meshcat | None = None
) -> WarehouseDiagram:
    """Builds the pick-and-place diagram of a (validated) warehouse scenario.

    Args:
        scenario: the scene, items, camera, supervisor and controller.
        meshcat: when given, a MeshcatVisualizer draws the scene, the arm
            and the items there.
    """
    builder = DiagramBuilder()
    period = scenario.control_period
    station = add_ur10_station(
        builder,
        scenario.plant,
        [],
        control_period=period,
        add_models=lambda plant: add_warehouse_scene(plant, scenario.scene),
    )
    plant = station.plant
    # The controller and the supervisor compute on the arm's own model (the
    # arm and its gripper), not on the simulated plant with the scene.
    arm = make_arm_model(add_tool=add_suction_gripper)
    kinematics = arm.kinematics(TCP_OFFSET)
    context = ControllerContext(
        kinematics=kinematics,
        obstacles=scene_obstacles(plant, station.scene_graph),
        collision_cost=scenario.collision_cost,
        make_spheres=lambda: ArmSpheres(arm.plant, arm.scene_graph),
        period=period,
        random_seed=scenario.random_seed,
    )
    controller_system = make_controller(scenario.controller, context)
    items = _add_items(builder, scenario)
    source = items.source
    config = scenario.supervisor
    supervisor = builder.AddNamedSystem(
        "supervisor",
        PickPlaceSupervisor(
            kinematics,
            config,
            grasp_quaternion_wxyz=items.grasp_quaternion_wxyz,
            home=config.home or NOMINAL_TCP_POSITIONS[scenario.scene],
            box_floor=config.box_floor or BOX_FLOORS[scenario.scene],
            num_items=items.num_items,
            source_positions=items.source_positions,
            item_height=items.item_height,
            min_tool_height=items.grasp_height - GRASP_HEIGHT_MARGIN,
            obstacle_centers=obstacle_centers(plant, station.scene_graph),
            w=scenario.collision_cost.w,
            k=scenario.collision_cost.k,
            period=period,
        ),
    )
    item_geometry = builder.AddNamedSystem(
        "item_geometry",
        ItemGeometry(
            station.scene_graph, items.num_items, (*ITEM_FOOTPRINT, items.item_height)
        ),
    )
    clearance = builder.AddNamedSystem(
        "scene_clearance",
        SceneClearanceObserver(
            arm_geometry_ids(plant, station.scene_graph),
            scene_geometry_ids(plant, station.scene_graph),
            max_distance=CLEARANCE_CUTOFF,
        ),
    )

    # The source and the supervisor.
    builder.Connect(
        supervisor.GetOutputPort("done_through"), source.GetInputPort("done_through")
    )
    for name in ("target_index", "in_reach"):
        builder.Connect(source.GetOutputPort(name), supervisor.GetInputPort(name))
    builder.Connect(
        source.GetOutputPort("item_pose"), supervisor.GetInputPort("true_item_pose")
    )
    camera = estimator = sensor = pictures = None
    if scenario.use_camera:
        if scenario.camera_kind == "rendered":
            camera, sensor, pictures = _add_rendered_camera(
                builder, scenario, station, items, supervisor
            )
        else:
            camera = builder.AddNamedSystem("camera", ItemCamera(scenario.camera))
            builder.Connect(
                source.GetOutputPort("item_pose"), camera.GetInputPort("true_pose")
            )
            builder.Connect(
                source.GetOutputPort("in_view"), camera.GetInputPort("visible")
            )
        estimator = builder.AddNamedSystem(
            "item_estimator", ConstantVelocityKalmanFilter(scenario.estimator)
        )
        for name in ("measured_pose", "measurement_time", "measurement_valid"):
            builder.Connect(camera.GetOutputPort(name), estimator.GetInputPort(name))
        builder.Connect(
            estimator.GetOutputPort("desired_pose"),
            supervisor.GetInputPort("item_pose"),
        )
        builder.Connect(
            estimator.GetOutputPort("desired_twist"),
            supervisor.GetInputPort("item_twist"),
        )
        builder.Connect(
            estimator.GetOutputPort("stale"), supervisor.GetInputPort("item_stale")
        )
    else:
        builder.Connect(
            source.GetOutputPort("item_pose"), supervisor.GetInputPort("item_pose")
        )
        builder.Connect(
            source.GetOutputPort("item_twist"), supervisor.GetInputPort("item_twist")
        )

    # The supervisor, the control loop and the arm: the supervisor reads what
    # the controller measures.
    loop = add_control_loop(
        builder,
        station,
        controller_system,
        desired_pose=supervisor.GetOutputPort("desired_pose"),
        desired_twist=supervisor.GetOutputPort("desired_twist"),
        collision_cost=supervisor.GetOutputPort("collision_cost"),
        plant=scenario.plant,
        faults=scenario.faults,
        period=period,
        command_stage=scenario.command_stage,
    )
    controller = loop.controller
    builder.Connect(loop.measured_state, supervisor.GetInputPort("estimated_state"))

    # Geometry: the items drawn, the arm's clearance to the scene measured.
    builder.Connect(
        supervisor.GetOutputPort("item_poses"), item_geometry.GetInputPort("item_poses")
    )
    builder.Connect(
        item_geometry.GetOutputPort("geometry_pose"),
        station.scene_graph.get_source_pose_port(item_geometry.source_id),
    )
    builder.Connect(station.query_object, clearance.GetInputPort("query_object"))

    logged = {
        "desired_pose": supervisor.GetOutputPort("desired_pose"),
        "phase": supervisor.GetOutputPort("phase"),
        "carried": supervisor.GetOutputPort("carried"),
        "done_through": supervisor.GetOutputPort("done_through"),
        "target_index": source.GetOutputPort("target_index"),
        "in_view": source.GetOutputPort("in_view"),
        "true_item_pose": source.GetOutputPort("item_pose"),
        "arm_clearance": clearance.GetOutputPort("arm_clearance"),
    }
    if estimator is not None:
        logged["estimated_item_pose"] = estimator.GetOutputPort("desired_pose")
        logged["estimated_item_twist"] = estimator.GetOutputPort("desired_twist")
        logged["item_stale"] = estimator.GetOutputPort("stale")
    if sensor is not None:
        logged["camera_frame_status"] = camera.GetOutputPort("frame_status")
    loggers = {**loop.loggers, **add_loggers(builder, logged, period)}

    if meshcat is not None:
        from hjb_drake.sim.viz import add_visualization

        add_visualization(builder, station.scene_graph, meshcat=meshcat)

    diagram = builder.Build()
    diagram.set_name(f"warehouse_{scenario.name}")
    return WarehouseDiagram(
        diagram=diagram,
        station=station,
        kinematics=kinematics,
        controller=controller,
        source=source,
        supervisor=supervisor,
        clearance=clearance,
        camera=camera,
        estimator=estimator,
        sensor=sensor,
        pictures=pictures,
        loggers=loggers,
    )


def _add_rendered_camera(
    builder, scenario: WarehouseScenario, station, items, supervisor
):
    """The RgbdSensor (rendering from where the camera really is) and the
    detector (believing the scenario's pose), connected to SceneGraph and
    the item source; and the picture keeper when asked for."""
    config = scenario.rendered_camera
    sensor_settings = sensor_config(config, scenario.scene)
    sensor = add_rgbd_sensor(
        builder,
        station.scene_graph,
        sensor_settings,
        true_pose(config, sensor_settings),
    )
    # The depth camera's frame: the detector back-projects its pixels.
    X_BD = sensor_settings.MakeCameras()[1].core().sensor_pose_in_camera_body()
    finder = ItemFinder(
        intrinsics(sensor_settings),
        believed_pose(sensor_settings) @ X_BD,
        DetectionSettings(
            footprint=ITEM_FOOTPRINT,
            pick_region=PICK_REGIONS[scenario.scene],
            grasp_height=items.grasp_height,
            hue_tolerance_deg=config.hue_tolerance_deg,
            footprint_tolerance=config.footprint_tolerance,
            surface_tolerance=config.surface_tolerance,
        ),
        items.grasp_quaternion_wxyz,
    )
    camera = builder.AddNamedSystem(
        "camera", RenderedItemCamera(config, sensor_settings, finder)
    )
    builder.Connect(station.query_object, sensor.query_object_input_port())
    readers = [camera]
    pictures = None
    if config.picture_period > 0:
        pictures = builder.AddNamedSystem(
            "camera.pictures", CameraPictures(finder, config.picture_period)
        )
        readers.append(pictures)
    for reader in readers:
        builder.Connect(
            sensor.color_image_output_port(), reader.GetInputPort("color_image")
        )
        builder.Connect(
            sensor.depth_image_32F_output_port(), reader.GetInputPort("depth_image")
        )
        builder.Connect(
            items.source.GetOutputPort("target_index"),
            reader.GetInputPort("target_index"),
        )
        builder.Connect(
            supervisor.GetOutputPort("carried"), reader.GetInputPort("carried")
        )
    return camera, sensor, pictures


def start_positions(scenario: WarehouseScenario) -> np.ndarray:
    """The arm's start joint positions: the scenario's, or the scene's
    nominal configuration."""
    if scenario.start_positions is not None:
        return np.asarray(scenario.start_positions, dtype=float)
    return np.asarray(NOMINAL_POSITIONS[scenario.scene], dtype=float)
