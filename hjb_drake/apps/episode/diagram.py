"""The one builder: a scenario in, the HJB diagram and its named parts out."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.geometry import Meshcat
from pydrake.lcm import DrakeLcmInterface
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    Adder,
    LogVectorOutput,
    MatrixGain,
    RandomSource,
    VectorLogSink,
)

from hjb_drake.apps.episode.scenario import Scenario
from hjb_drake.apps.episode.targets import TargetSource, make_target_source
from hjb_drake.control.baselines import make_baseline_controller
from hjb_drake.control.configs import HjbControllerConfig
from hjb_drake.control.gains import resolve_gains
from hjb_drake.geometry.arm_spheres import ArmSpheres
from hjb_drake.geometry.obstacles import law_obstacle
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.sim.configs import FaultConfig, SphereObstacle
from hjb_drake.sim.station import (
    Ur10Station,
    add_ur10_station,
    arm_geometry_ids,
    arm_kinematics,
)
from hjb_drake.systems import (
    CollisionCostObserver,
    HjbController,
)
from hjb_drake.systems.avoid_controller import HjbAvoidController
from hjb_drake.systems.faults import (
    CommandDropout,
    CommandJitter,
    CommandLatency,
    StaleTargetGuard,
    TargetFault,
)
from hjb_drake.systems.velocity_controller import JointVelocityController

# Builds a controller from the end-effector kinematics, the obstacles and the
# arm's collision spheres.
ControllerFactory = Callable[
    [ArmKinematics, list[SphereObstacle], ArmSpheres], JointVelocityController
]


def make_hjb_controller(
    config: HjbControllerConfig, kinematics: ArmKinematics
) -> HjbController:
    """Returns the HJB controller a scenario's ``controller`` entry describes."""
    Q, R = resolve_gains(config.gains, config.q_diag, config.r_diag)
    return HjbController(
        kinematics,
        Q * config.gain**2,
        R,
        period=config.period,
        feedback_threshold=config.feedback_threshold,
        singular_value_threshold=config.singular_value_threshold,
        max_damping=config.max_damping,
        step_fraction=config.step_fraction or None,
    )


def _add_measurement_noise(builder, station: Ur10Station, std: float, period: float):
    """Adds Gaussian noise of `std` to the measured joint positions; returns
    the noisy state port. Seeded through the diagram's random context."""
    n = station.plant.num_positions()
    noise = builder.AddNamedSystem(
        "ur10.measurement_noise",
        RandomSource(RandomDistribution.kGaussian, n, sampling_interval_sec=period),
    )
    scale = builder.AddNamedSystem(
        "ur10.measurement_noise_gain",
        MatrixGain(np.vstack([std * np.eye(n), np.zeros((n, n))])),
    )
    adder = builder.AddNamedSystem("ur10.measured_state", Adder(2, 2 * n))
    builder.Connect(noise.get_output_port(), scale.get_input_port())
    builder.Connect(scale.get_output_port(), adder.get_input_port(0))
    builder.Connect(station.estimated_state, adder.get_input_port(1))
    return adder.get_output_port()


def make_hjb_avoid_from_config(
    config: HjbControllerConfig, scenario: Scenario, kinematics: ArmKinematics, spheres
) -> HjbAvoidController:
    """Returns the obstacle-aware HJB controller (``law: hjb_avoid``)."""
    Q, R = resolve_gains(config.gains, config.q_diag, config.r_diag)
    return HjbAvoidController(
        kinematics,
        Q * config.gain**2,
        R,
        [law_obstacle(o) for o in scenario.obstacles],
        spheres,
        w=scenario.collision_cost.w,
        k=scenario.collision_cost.k,
        influence_distance=config.influence_distance,
        joint_limit_margin=config.joint_limit_margin,
        period=config.period,
        step_fraction=config.step_fraction or None,
        escape=config.escape,
        clearance_margin=config.clearance_margin,
        goal_fade_radius=config.goal_fade_radius,
        approach_speed_limit=config.approach_speed_limit or None,
    )


def measurement_noise_std(scenario: Scenario) -> float:
    """The joint-position noise the controller sees: plant's and fault's
    standard deviations combined (their variances add)."""
    return float(
        np.hypot(
            scenario.plant.measurement_noise_std, scenario.faults.encoder_noise_std
        )
    )


def _add_random_source(builder, name: str, distribution, period: float):
    return builder.AddNamedSystem(
        name, RandomSource(distribution, 1, sampling_interval_sec=period)
    )


def _add_command_faults(
    builder, faults: FaultConfig, command, n: int, period: float, target_stamp
) -> tuple[object, dict]:
    """Adds the command-path fault systems in the order controller → stale
    target guard → jitter → dropout → latency; returns the port the plant
    reads and the fault signals to log."""
    signals = {}
    if target_stamp is not None:
        guard = builder.AddNamedSystem(
            "ur10.stale_target_guard", StaleTargetGuard(n, faults.target_timeout)
        )
        builder.Connect(command, guard.GetInputPort("velocity_command"))
        builder.Connect(target_stamp, guard.GetInputPort("target_stamp"))
        command = guard.GetOutputPort("velocity_command")
        signals["target_stale"] = guard.GetOutputPort("target_stale")
    if faults.controller_jitter_std > 0.0:
        jitter = builder.AddNamedSystem(
            "faults.jitter", CommandJitter(n, period, faults.controller_jitter_std)
        )
        noise = _add_random_source(
            builder, "faults.jitter_sample", RandomDistribution.kGaussian, period
        )
        builder.Connect(command, jitter.GetInputPort("velocity_command"))
        builder.Connect(noise.get_output_port(), jitter.GetInputPort("jitter_sample"))
        command = jitter.GetOutputPort("velocity_command")
    if faults.command_dropout_probability > 0.0:
        dropout = builder.AddNamedSystem(
            "faults.dropout",
            CommandDropout(
                n,
                period,
                faults.command_dropout_probability,
                hold=faults.dropout_holds_last_command,
            ),
        )
        sample = _add_random_source(
            builder, "faults.dropout_sample", RandomDistribution.kUniform, period
        )
        builder.Connect(command, dropout.GetInputPort("velocity_command"))
        builder.Connect(
            sample.get_output_port(), dropout.GetInputPort("dropout_sample")
        )
        command = dropout.GetOutputPort("velocity_command")
        signals["command_dropped"] = dropout.GetOutputPort("dropped")
    if faults.command_latency_steps > 0:
        delay = builder.AddNamedSystem(
            "faults.command_latency",
            CommandLatency(n, period, faults.command_latency_steps),
        )
        builder.Connect(command, delay.get_input_port())
        command = delay.get_output_port()
    return command, signals


@dataclass
class HjbDiagram:
    """The built diagram and handles to its named parts."""

    diagram: Diagram
    station: Ur10Station
    kinematics: ArmKinematics
    controller: JointVelocityController
    target: TargetSource
    observer: CollisionCostObserver
    # Loggers at the control period, by signal name.
    loggers: dict[str, VectorLogSink] = field(default_factory=dict)


def build_diagram(
    scenario: Scenario,
    *,
    meshcat: Meshcat | None = None,
    meldis: bool | str | DrakeLcmInterface = False,
    controller_factory: ControllerFactory | None = None,
) -> HjbDiagram:
    """Builds the HJB diagram of a scenario.

    Systems: ``ur10.*`` (the station), ``ur10.controller``, ``target``,
    ``collision_observer`` and the loggers ``log.<signal>``, all at the
    control period. With ``scenario.faults`` on, also ``faults.target``
    (stale or jumping target, between the target and the controller),
    ``ur10.stale_target_guard`` (stops the arm on a stale target),
    ``faults.jitter``, ``faults.dropout`` and ``faults.command_latency``
    (between the controller and the plant, in that order) and their random
    sources; encoder noise goes through ``ur10.measurement_noise``.

    Args:
        scenario: a validated scenario.
        meshcat: when given, a MeshcatVisualizer draws the scene there and a
            ``meshcat_overlay`` (``hjb_drake.sim.viz.MeshcatOverlay``) the target
            frame, the end-effector trail, the value and the clearance.
        meldis: when true, a DrakeVisualizer publishes the scene over LCM
            (run ``python -m pydrake.visualization.meldis -w`` to see it);
            an LCM URL or a DrakeLcm publishes there instead (see
            ``hjb_drake.sim.viz.meldis_lcm``).
        controller_factory: when given, builds the controller instead of the
            scenario's ``controller`` entry, from the end-effector kinematics,
            the scenario's obstacles and the arm's collision spheres. (A
            baseline named in the scenario is built the same way.)
    """
    builder = DiagramBuilder()
    period = scenario.controller.period
    station = add_ur10_station(
        builder, scenario.plant, scenario.obstacles, control_period=period
    )
    kinematics = arm_kinematics(station, scenario.tool_offset)

    config = scenario.controller
    if controller_factory is None and isinstance(config, HjbControllerConfig):
        if config.law == "hjb_avoid":
            spheres = ArmSpheres(station.plant, station.scene_graph)
            controller_system = make_hjb_avoid_from_config(
                config, scenario, kinematics, spheres
            )
        else:
            controller_system = make_hjb_controller(config, kinematics)
    else:
        if controller_factory is None:
            config = scenario.controller

            def controller_factory(kinematics, obstacles, spheres):
                return make_baseline_controller(config, kinematics, obstacles, spheres)

        spheres = ArmSpheres(station.plant, station.scene_graph)
        controller_system = controller_factory(kinematics, scenario.obstacles, spheres)
    controller = builder.AddNamedSystem("ur10.controller", controller_system)
    target = builder.AddNamedSystem("target", make_target_source(scenario.target))
    observer = builder.AddNamedSystem(
        "collision_observer",
        CollisionCostObserver(
            kinematics,
            scenario.obstacles,
            w=scenario.collision_cost.w,
            k=scenario.collision_cost.k,
            obstacle_geometry_ids=station.obstacles.geometry_ids,
            arm_geometry_ids=arm_geometry_ids(station.plant),
        ),
    )

    measured_state = station.estimated_state
    noise_std = measurement_noise_std(scenario)
    if noise_std > 0.0:
        measured_state = _add_measurement_noise(builder, station, noise_std, period)
    builder.Connect(measured_state, controller.GetInputPort("estimated_state"))
    faults = scenario.faults
    received = target
    target_stamp = None
    if faults.target_freeze_time is not None or faults.target_jump_time is not None:
        received = builder.AddNamedSystem(
            "faults.target",
            TargetFault(
                freeze_time=faults.target_freeze_time,
                freeze_duration=faults.target_freeze_duration,
                jump_time=faults.target_jump_time,
                jump=faults.target_jump,
            ),
        )
        for signal in ("desired_pose", "desired_twist"):
            builder.Connect(target.GetOutputPort(signal), received.GetInputPort(signal))
        if faults.target_freeze_time is not None:
            target_stamp = received.GetOutputPort("target_stamp")
    builder.Connect(
        received.GetOutputPort("desired_pose"), controller.GetInputPort("desired_pose")
    )
    builder.Connect(
        received.GetOutputPort("desired_twist"),
        controller.GetInputPort("desired_twist"),
    )
    builder.Connect(station.estimated_state, observer.GetInputPort("estimated_state"))
    builder.Connect(station.query_object, observer.GetInputPort("query_object"))
    builder.Connect(
        observer.GetOutputPort("collision_cost"),
        controller.GetInputPort("collision_cost"),
    )
    applied_command, fault_signals = _add_command_faults(
        builder,
        faults,
        controller.GetOutputPort("velocity_command"),
        station.plant.num_positions(),
        period,
        target_stamp,
    )
    builder.Connect(applied_command, station.velocity_command)

    logged = {
        "velocity_command": controller.GetOutputPort("velocity_command"),
        "pose_error": controller.GetOutputPort("pose_error"),
        "value": controller.GetOutputPort("value"),
        "hjb_residual": controller.GetOutputPort("hjb_residual"),
        "saturated": controller.GetOutputPort("saturated"),
        "fault": controller.GetOutputPort("fault"),
        "compute_time": controller.GetOutputPort("compute_time"),
        "estimated_state": station.estimated_state,
        "desired_pose": target.GetOutputPort("desired_pose"),
        "collision_cost": observer.GetOutputPort("collision_cost"),
        "arm_clearance": observer.GetOutputPort("arm_clearance"),
        **fault_signals,
    }
    if observer.num_obstacles:
        logged["end_effector_clearance"] = observer.GetOutputPort(
            "end_effector_clearance"
        )
    loggers = {}
    for signal, port in logged.items():
        logger = LogVectorOutput(port, builder, publish_period=period)
        logger.set_name(f"log.{signal}")
        loggers[signal] = logger

    if meshcat is not None or meldis:
        from hjb_drake.sim.viz import add_meshcat_overlay, add_visualization

        add_visualization(builder, station.scene_graph, meshcat=meshcat, meldis=meldis)
        if meshcat is not None:
            add_meshcat_overlay(
                builder,
                meshcat,
                {
                    "desired_pose": target.GetOutputPort("desired_pose"),
                    "pose_error": controller.GetOutputPort("pose_error"),
                    "value": controller.GetOutputPort("value"),
                    "arm_clearance": observer.GetOutputPort("arm_clearance"),
                },
            )

    diagram = builder.Build()
    diagram.set_name(f"hjb_{scenario.name}")
    return HjbDiagram(
        diagram=diagram,
        station=station,
        kinematics=kinematics,
        controller=controller,
        target=target,
        observer=observer,
        loggers=loggers,
    )
