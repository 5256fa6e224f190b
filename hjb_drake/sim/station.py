"""The UR10 station: plant, servo and scene, in either plant mode.

Both drivers load the same arm (``hjb_drake.model.arm``: ``ur10.dmd.yaml``),
weld its ``base`` frame to the world at identity, and add the obstacles as
their own SceneGraph source (``ObstacleGeometry``: drawn, measured, moving;
virtual, as in the paper: the arm is not stopped by them, and the clearance
reports how close it came).

- ``dynamic``: a discrete ``MultibodyPlant`` with gravity; each joint is a
  PD-controlled actuator (Drake's ``desired_state`` input) tracking the
  integral of the velocity command, plus gravity compensation, clamped to the
  UR10's effort limits, as the UR10's internal servo tracks ``speedj``.
- ``kinematic``: an ideal arm, qdot = u (``JointVelocityIntegrator``), whose
  positions drive the plant's geometry in SceneGraph, so visualization and
  distance queries work the same.

Both integrate the command with Drake's own ``Integrator`` (C++), exactly
under the station's ``simulator_config()`` (fixed-step explicit Euler at the
control period, or at the discrete plant's time step).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.multibody.tree import BodyIndex, ModelInstanceIndex, PdControllerGains
from pydrake.systems.analysis import SimulatorConfig
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder, InputPort, OutputPort
from pydrake.systems.primitives import ConstantVectorSource
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from hjb_drake.model.arm import add_ur10_model
from hjb_drake.sim.configs import IdealVelocityDriver, PlantConfig, VelocityServoDriver
from hjb_drake.systems.integrator import JointVelocityIntegrator, integration_config
from hjb_drake.systems.obstacle_geometry import ObstacleGeometry


def add_obstacle_geometry(
    builder: DiagramBuilder, scene_graph: SceneGraph, obstacles: Sequence
) -> ObstacleGeometry:
    """Adds the obstacles' geometry source (system ``obstacles``), wired to
    SceneGraph; call it once every other geometry is registered."""
    geometry = builder.AddNamedSystem(
        "obstacles", ObstacleGeometry(scene_graph, obstacles)
    )
    builder.Connect(
        geometry.get_output_port(), scene_graph.get_source_pose_port(geometry.source_id)
    )
    return geometry


def detached_geometry_ids(scene_graph: SceneGraph, geometry_ids) -> list:
    """`geometry_ids`, in order, as SceneGraph's model inspector returns them.

    A GeometryId a MultibodyPlant method returns keeps the plant alive
    (pydrake 1.58's bindings return it as a reference into the plant); held
    by a system of the plant's diagram, it keeps the whole diagram alive
    after the run (measured: 2.1 MB an episode). The inspector's are values.
    """
    by_value = {
        g.get_value(): g for g in scene_graph.model_inspector().GetAllGeometryIds()
    }
    return [by_value[g.get_value()] for g in geometry_ids]


def arm_geometry_ids(plant: MultibodyPlant, scene_graph: SceneGraph) -> list:
    """The arm's proximity geometries (every collision geometry of the
    plant), body by body, detached from the plant (see
    ``detached_geometry_ids``)."""
    return detached_geometry_ids(
        scene_graph,
        [
            geometry_id
            for index in range(plant.num_bodies())
            for geometry_id in plant.GetCollisionGeometriesForBody(
                plant.get_body(BodyIndex(index))
            )
        ],
    )


@dataclass
class Ur10Station:
    """The station's parts and the ports the rest of the diagram uses."""

    mode: str
    plant: MultibodyPlant
    scene_graph: SceneGraph
    model_instance: ModelInstanceIndex
    # The ideal arm (kinematic) or the servo reference (dynamic).
    integrator: JointVelocityIntegrator
    # Where the joint-velocity command goes (n).
    velocity_command: InputPort
    # The measured arm state [q ; v] (2n).
    estimated_state: OutputPort
    # SceneGraph's query object, for distance queries.
    query_object: OutputPort
    # The obstacles' geometry source.
    obstacles: ObstacleGeometry

    def simulator_config(self) -> SimulatorConfig:
        """The simulator settings that integrate the held command exactly
        (``hjb_drake.systems.integrator.integration_config``)."""
        return integration_config(self.integrator.step)

    def set_initial_positions(self, diagram, root_context, q0) -> None:
        """Sets q(0) = q0 (and zero velocity) in a diagram context."""
        q0 = np.asarray(q0, dtype=float)
        self.integrator.set_initial_positions(
            self.integrator.GetMyMutableContextFromRoot(root_context), q0
        )
        if self.mode == "dynamic":
            plant_context = self.plant.GetMyMutableContextFromRoot(root_context)
            self.plant.SetPositions(plant_context, self.model_instance, q0)
            self.plant.SetVelocities(
                plant_context, self.model_instance, np.zeros(q0.size)
            )


# Adds models to the plant after the arm, before Finalize (a scene, a tool).
AddModels = Callable[[MultibodyPlant], object]


def add_ur10_station(
    builder: DiagramBuilder,
    config: PlantConfig,
    obstacles: Sequence,
    *,
    control_period: float,
    add_models: AddModels | None = None,
) -> Ur10Station:
    """Adds the UR10 station to `builder` (systems named ``ur10.*``).

    `add_models`, when given, is called with the plant once the arm is in
    it, before ``Finalize``: to weld a scene and a tool (e.g.
    ``hjb_drake.apps.warehouse.scene.add_warehouse_scene``). Models it adds must
    have no degrees of freedom (welded), so the plant's positions are the
    arm's.
    """
    if isinstance(config.driver, VelocityServoDriver):
        return _add_dynamic(builder, config, obstacles, control_period, add_models)
    if isinstance(config.driver, IdealVelocityDriver):
        return _add_kinematic(builder, obstacles, control_period, add_models)
    raise TypeError(f"no station for a {type(config.driver).__name__} driver")


def _add_dynamic(
    builder, config: PlantConfig, obstacles, control_period, add_models
) -> Ur10Station:
    driver = config.driver
    plant, scene_graph = AddMultibodyPlant(config.multibody_plant, builder)
    plant.set_name("ur10.plant")
    scene_graph.set_name("scene_graph")
    instance = add_ur10_model(plant)
    if add_models is not None:
        add_models(plant)
    # (Before Finalize, GetJointActuatorIndices(instance) is empty: filter.)
    actuators = [
        plant.get_mutable_joint_actuator(index)
        for index in plant.GetJointActuatorIndices()
        if plant.get_joint_actuator(index).model_instance() == instance
    ]
    for actuator, kp, kd in zip(actuators, driver.kp, driver.kd, strict=True):
        actuator.set_controller_gains(PdControllerGains(p=kp, d=kd))
    plant.Finalize()
    obstacle_source = add_obstacle_geometry(builder, scene_graph, obstacles)

    reference = builder.AddNamedSystem(
        "ur10.servo_reference",
        JointVelocityIntegrator(
            plant.num_positions(instance),
            min(control_period, plant.time_step()),
            position_limits=(
                plant.GetPositionLowerLimits(),
                plant.GetPositionUpperLimits(),
            ),
        ),
    )
    builder.Connect(
        reference.get_output_port(), plant.get_desired_state_input_port(instance)
    )
    if driver.gravity_compensation:
        gravity = builder.AddNamedSystem(
            "ur10.gravity_compensation",
            InverseDynamics(
                plant, InverseDynamics.InverseDynamicsMode.kGravityCompensation
            ),
        )
        builder.Connect(
            plant.get_state_output_port(instance),
            gravity.get_input_port_estimated_state(),
        )
        builder.Connect(
            gravity.get_output_port_generalized_force(),
            plant.get_actuation_input_port(instance),
        )
    else:
        zero = builder.AddNamedSystem(
            "ur10.zero_feedforward",
            ConstantVectorSource(np.zeros(plant.num_actuators())),
        )
        builder.Connect(
            zero.get_output_port(), plant.get_actuation_input_port(instance)
        )
    return Ur10Station(
        mode="dynamic",
        plant=plant,
        scene_graph=scene_graph,
        model_instance=instance,
        integrator=reference,
        velocity_command=reference.get_input_port(),
        estimated_state=plant.get_state_output_port(instance),
        query_object=scene_graph.get_query_output_port(),
        obstacles=obstacle_source,
    )


def _add_kinematic(builder, obstacles, control_period, add_models) -> Ur10Station:
    scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
    plant = MultibodyPlant(time_step=0.0)
    plant.set_name("ur10.plant")
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    instance = add_ur10_model(plant)
    if add_models is not None:
        add_models(plant)
    plant.Finalize()
    obstacle_source = add_obstacle_geometry(builder, scene_graph, obstacles)

    arm = builder.AddNamedSystem(
        "ur10.kinematic_arm",
        JointVelocityIntegrator(
            plant.num_positions(),
            control_period,
            position_limits=(
                plant.GetPositionLowerLimits(),
                plant.GetPositionUpperLimits(),
            ),
        ),
    )
    to_pose = builder.AddNamedSystem(
        "ur10.geometry_pose",
        MultibodyPositionToGeometryPose(plant, input_multibody_state=True),
    )
    builder.Connect(arm.get_output_port(), to_pose.get_input_port())
    builder.Connect(
        to_pose.get_output_port(),
        scene_graph.get_source_pose_port(plant.get_source_id()),
    )
    return Ur10Station(
        mode="kinematic",
        plant=plant,
        scene_graph=scene_graph,
        model_instance=instance,
        integrator=arm,
        velocity_command=arm.get_input_port(),
        estimated_state=arm.get_output_port(),
        query_object=scene_graph.get_query_output_port(),
        obstacles=obstacle_source,
    )
