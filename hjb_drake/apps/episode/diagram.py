"""The episode's diagram: a scenario in, the diagram and its named parts out.

The station, the target source and the collision-cost observer are this
application's; the controller, its noise, faults and loggers are the shared
control loop (`hjb_drake.sim.loop`)."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.lcm import DrakeLcmInterface
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from hjb_drake.apps.episode.scenario import Scenario
from hjb_drake.apps.episode.targets import TargetSource, make_target_source
from hjb_drake.control.registry import (
    ControllerContext,
    check_controller_period,
    make_controller,
)
from hjb_drake.geometry.arm_spheres import ArmSpheres
from hjb_drake.geometry.reach import geometry_reach
from hjb_drake.model.arm import make_arm_model
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.sim.logs import add_loggers
from hjb_drake.sim.loop import add_control_loop
from hjb_drake.sim.station import (
    Ur10Station,
    add_ur10_station,
    arm_geometry_ids,
)
from hjb_drake.systems import CollisionCostObserver
from hjb_drake.systems.velocity_controller import JointVelocityController

# Builds a controller from what it is built against (the kinematics, the
# obstacles, the spheres, the control period: a ControllerContext), to run
# a controller no scenario names.
ControllerFactory = Callable[[ControllerContext], JointVelocityController]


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

    def clearances(self, times, q) -> tuple[np.ndarray, np.ndarray]:
        """The observer's clearances at logged samples: the whole arm's
        (N,) and the end effector's to each obstacle (N, O), for joint
        positions `q` (N, n) at `times` (N,).

        Nothing in the loop reads them, so the run does not compute them at
        every tick: this evaluates the observer's arm_clearance port on a
        scratch context after the run, and its end-effector clearances
        (``CollisionCostObserver.end_effector_clearances``, all samples at
        once), exactly as a logger at t_k would have (the arm's geometry at
        q_k, a moving obstacle at t_k)."""
        times = np.asarray(times, dtype=float)
        q = np.asarray(q, dtype=float)
        if self.observer.num_obstacles == 0:
            return np.full(times.size, np.inf), np.zeros((times.size, 0))
        arm_clearance = self._arm_clearance_evaluator()
        arm = np.array(
            [arm_clearance(t, q_k) for t, q_k in zip(times, q, strict=True)]
        ).reshape(times.size)
        return arm, self.observer.end_effector_clearances(times, q)

    def arm_clearance_minimum(self, times, q) -> tuple[float, np.ndarray]:
        """The minimum over the samples of the whole arm's clearance (the
        first of ``clearances``), the same number, and the samples it
        evaluated (N,; NaN at the others).

        Between two samples no point of the arm moves farther than
        ``Σ_j ρ_gj |Δq_j|`` (``hjb_drake.geometry.reach``) and no obstacle
        farther than its speed times Δt, so no clearance changes by more
        than their sum. Every `_SURVEY_STRIDE`-th sample is evaluated first
        (a minimum to beat); then a sample whose bounds from the evaluated
        samples around it stay above the smallest clearance found, by more
        than the distance queries' tolerance, cannot hold the minimum and is
        not evaluated. (Every sample is, when the arm has a shape or joint
        the bound does not cover.) The last sample is in the survey."""
        times = np.asarray(times, dtype=float)
        q = np.asarray(q, dtype=float)
        evaluated = np.full(times.size, np.nan)
        if self.observer.num_obstacles == 0:
            evaluated[:] = np.inf
            return math.inf, evaluated
        if times.size == 0:
            return math.inf, evaluated
        reach = self._arm_reach
        speed = self.observer.obstacle_speed
        arm_clearance = self._arm_clearance_evaluator()
        # (The last sample too: every sample then has an evaluated one after.)
        stride = _SURVEY_STRIDE if reach is not None else 1
        survey = [*range(0, times.size - 1, stride), times.size - 1]
        for k in survey:
            evaluated[k] = arm_clearance(times[k], q[k])
        minimum = float(np.min(evaluated[survey]))

        def lowest(k: int, a: int) -> float:
            # The least clearance sample k can have, from sample a's.
            moved = float((reach @ np.abs(q[k] - q[a])).max())
            return evaluated[a] - moved - speed * abs(times[k] - times[a])

        previous = 0
        for k in range(times.size):
            if not math.isnan(evaluated[k]):
                previous = k
                continue
            following = min(k - k % _SURVEY_STRIDE + _SURVEY_STRIDE, times.size - 1)
            bound = max(lowest(k, previous), lowest(k, following))
            if bound > minimum + _DISTANCE_QUERY_TOLERANCE:
                continue
            evaluated[k] = arm_clearance(times[k], q[k])
            minimum = min(minimum, float(evaluated[k]))
            previous = k
        return minimum, evaluated

    @functools.cached_property
    def _arm_reach(self) -> np.ndarray | None:
        plant = self.station.plant
        return geometry_reach(
            plant,
            self.station.scene_graph.model_inspector(),
            arm_geometry_ids(plant, self.station.scene_graph),
        )

    def _arm_clearance_evaluator(self) -> Callable[[float, np.ndarray], float]:
        """The observer's arm_clearance port at (t, q), on a scratch
        context of its own."""
        context = self.diagram.CreateDefaultContext()
        observer_context = self.observer.GetMyContextFromRoot(context)
        port = self.observer.GetOutputPort("arm_clearance")

        def arm_clearance(t: float, q: np.ndarray) -> float:
            context.SetTime(t)
            self.station.set_initial_positions(self.diagram, context, q)
            return float(port.Eval(observer_context)[0])

        return arm_clearance


# The tolerance of SceneGraph's signed distances, m: far above the rounding
# of the analytic pairs, and above the convex solvers' (GJK/EPA) between a
# box or a cylinder and the arm's cylinders.
_DISTANCE_QUERY_TOLERANCE = 1e-4
# HjbDiagram.arm_clearance_minimum evaluates every this many samples first.
_SURVEY_STRIDE = 16


def build_diagram(
    scenario: Scenario,
    *,
    meshcat: Meshcat | None = None,
    meldis: bool | str | DrakeLcmInterface = False,
    controller_factory: ControllerFactory | None = None,
) -> HjbDiagram:
    """Builds the diagram of an episode scenario.

    Systems: ``ur10.*`` (the station), ``target``, ``collision_observer``,
    the control loop's ``controller`` (with ``scenario.faults`` on, also
    ``faults.*`` and ``stale_target_guard``; with measurement noise,
    ``measurement_noise``) and the loggers ``log.<signal>``, all at the
    control period (``collision_cost`` is logged when there are obstacles;
    the clearances come from ``HjbDiagram.clearances`` after the run).

    Args:
        scenario: a validated scenario.
        meshcat: when given, a MeshcatVisualizer draws the scene there and a
            ``meshcat_overlay`` (``hjb_drake.sim.viz.MeshcatOverlay``) the
            target frame, the end-effector trail, the value and the clearance.
        meldis: when true, a DrakeVisualizer publishes the scene over LCM
            (run ``python -m pydrake.visualization.meldis -w`` to see it);
            an LCM URL or a DrakeLcm publishes there instead (see
            ``hjb_drake.sim.viz.meldis_lcm``).
        controller_factory: when given, builds the controller instead of the
            scenario's ``controller`` entry: ``controller_factory(context)``
            with a `hjb_drake.control.registry.ControllerContext` (the
            end-effector kinematics, the scenario's obstacles, the arm's
            collision spheres, the control period); the controller must run
            at ``context.period`` (ValueError otherwise).
    """
    builder = DiagramBuilder()
    period = scenario.control_period
    station = add_ur10_station(
        builder, scenario.plant, scenario.obstacles, control_period=period
    )
    # The controller and the observer compute on the arm's own model.
    arm = make_arm_model()
    kinematics = arm.kinematics(scenario.tool_offset)
    context = ControllerContext(
        kinematics=kinematics,
        obstacles=scenario.obstacles,
        collision_cost=scenario.collision_cost,
        make_spheres=lambda: ArmSpheres(arm.plant, arm.scene_graph),
        period=period,
        random_seed=scenario.random_seed,
    )
    if controller_factory is None:
        controller_system = make_controller(scenario.controller, context)
    else:
        controller_system = controller_factory(context)
        check_controller_period(controller_system, period, "controller_factory")
    target = builder.AddNamedSystem("target", make_target_source(scenario.target))
    observer = builder.AddNamedSystem(
        "collision_observer",
        CollisionCostObserver(
            kinematics,
            scenario.obstacles,
            w=scenario.collision_cost.w,
            k=scenario.collision_cost.k,
            obstacle_geometry_ids=station.obstacles.geometry_ids,
            arm_geometry_ids=arm_geometry_ids(station.plant, station.scene_graph),
        ),
    )
    builder.Connect(station.estimated_state, observer.GetInputPort("estimated_state"))
    builder.Connect(station.query_object, observer.GetInputPort("query_object"))
    # With no obstacles C_o is zero: the controller's unconnected input says
    # so without a Python call at every tick.
    has_obstacles = bool(observer.num_obstacles)
    loop = add_control_loop(
        builder,
        station,
        controller_system,
        desired_pose=target.GetOutputPort("desired_pose"),
        desired_twist=target.GetOutputPort("desired_twist"),
        collision_cost=(
            observer.GetOutputPort("collision_cost") if has_obstacles else None
        ),
        plant=scenario.plant,
        faults=scenario.faults,
        period=period,
        command_stage=scenario.command_stage,
    )
    controller = loop.controller
    # (The clearances are not logged: `HjbDiagram.clearances` computes them
    # from the logged q after the run.)
    logged = {"desired_pose": target.GetOutputPort("desired_pose")}
    if has_obstacles:
        logged["collision_cost"] = observer.GetOutputPort("collision_cost")
    loggers = {**loop.loggers, **add_loggers(builder, logged, period)}

    if meshcat is not None or meldis:
        from hjb_drake.apps.episode.drawing import influence_halos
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
                halos=influence_halos(scenario),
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
