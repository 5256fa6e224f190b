"""Drake's differential IK with its collision constraint, as a baseline.

Not one of the paper's baselines: the peer a Drake user reaches for when the
arm must keep clear of obstacles. Each tick the desired end-effector spatial
velocity ``V = -K e + Ẋ_r`` (as in ``drake_diffik``) is handed to Drake's own
``DifferentialInverseKinematicsSystem`` (as in pydrake 1.51.1), built with
the recipe::

    LeastSquaresCost               min |V - J v_next|²
    CollisionConstraint            ϕ_s <= ϕ_j + ∂ϕ_j/∂q v_next Δt   for every
                                   robot pair j with ϕ_j < influence distance
    JointVelocityLimitConstraint   |v_next| <= the plant's velocity limits,
                                   attenuated near the position limits

whose signed distances ϕ_j and gradients come from a
``SceneGraphCollisionChecker`` on a private ``RobotDiagram`` (the UR10 plus
the scenario's obstacles, added to the checker as world-fixed shapes).

How it makes room for obstacle avoidance on a 6-DOF arm with a 6-D task:
plain DiffIK (``DoDifferentialInverseKinematics``) has the equality
``J v = α V``, which leaves no freedom at all on this arm: a collision row
could only shrink α, so it would slow down and stop in front of the obstacle,
never go around. Drake's system instead makes the task a least-squares
*cost*: when a collision row binds, the solution leaves the ray of V and
trades task error for clearance (it slides along the obstacle's tangent
plane in joint space, by whatever motion of the end effector the Jacobian
allows). Nothing makes it progress around the obstacle: it is a one-step
greedy law, so it can also stall at a point where the tangential part of V
vanishes (a local minimum of |V - J v| on the constraint). That is measured,
not hidden (see the tests).

The constraint's horizon: Drake writes the row with the system's time step
Δt. Here the system is built with ``time_step = collision_horizon`` (not the
control period; in this recipe, fed through the velocity input port, Δt
enters nothing else: the velocity limits' attenuation uses position margins
and K_VX / Δt only converts the unused pose input), so the row reads ``ϕ̇_j >= -(ϕ_j - ϕ_s) / horizon``: a
velocity damper with gain 1/horizon. With horizon = period (Drake's intended
use) the arm may approach at (ϕ - ϕ_s)/0.008 s, i.e. runs full speed and
stops in one tick; and a start already closer than ϕ_s (the paper's start
pose touches its sphere) asks for a one-tick escape no velocity limit allows,
so the QP fails and Drake commands zero for ever. The default 0.1 s avoids
both.

Not modelled by Drake's system: joint acceleration limits (there is no such
ingredient). ``acceleration_limits`` (off by default) clips the change of
the command after the solve, which breaks the collision rows: the clipped
command keeps moving toward an obstacle the solve wanted to brake for.
Measured on the benchmark's midway-sphere tasks with a 10 rad/s² clip (as
in ``drake_diffik``): 30 % of the episodes put a link inside the sphere
(task t00s0: −2.3 cm; without the clip +2.4 cm).

When Drake's QP fails it logs a warning and returns zero velocity; such a
tick (a zero command while V is not zero) is counted in the memory.

Measured (kinematic plant, defaults): ``regulation`` converges in 1.86 s
(plain DiffIK 1.89 s); ``regulation_obstacle_clear_goal`` keeps >= 2.3 cm
from 0.3 s on and converges in 1.82 s (plain DiffIK: 0.26 cm, 1.82 s);
``regulation_obstacle`` (goal with the wrist inside the sphere) slides to
the safety distance, holds 1.00 cm and stalls 1.8 cm short of the goal
(plain DiffIK goes through, -4.7 cm, and converges). About 0.5 ms a tick.
"""

import contextlib
import ctypes
import os
import sys
from dataclasses import dataclass

import numpy as np
from pydrake.common import Parallelism
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import DifferentialInverseKinematicsSystem
from pydrake.multibody.math import SpatialVelocity
from pydrake.planning import (
    DofMask,
    JointLimits,
    RobotDiagramBuilder,
    SceneGraphCollisionChecker,
)
from pydrake.systems.framework import BusValue

from hjb_drake.control.baselines.configs import DrakeDiffIkCollisionConfig
from hjb_drake.control.baselines.drake_diffik import (
    desired_spatial_velocity,
    shift_spatial_velocity,
)
from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.geometry import obstacles as obstacle_geometry
from hjb_drake.geometry.arm_spheres import ArmSpheres
from hjb_drake.model.arm import add_ur10_model
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.systems.velocity_controller import (
    ControllerInput,
    ControllerOutput,
    JointVelocityController,
)

_Dik = DifferentialInverseKinematicsSystem
# The checker's groups of added shapes.
_STATIC_GROUP = "static_obstacles"
_MOVING_GROUP = "moving_obstacles"


@dataclass(frozen=True)
class DiffIkCollisionMemory:
    """What the controller carries between ticks."""

    # The command of the previous tick (n,); None before the first.
    previous_velocity: np.ndarray | None = None
    # Ticks at which Drake's QP failed (it then returns zero velocity).
    no_solution: int = 0


def make_collision_checker(obstacles):
    """Returns (checker, ur10 instance) for the UR10 alone in a RobotDiagram;
    the static obstacles are added to the checker as shapes on the world
    body (the moving ones are added per tick by the controller)."""
    builder = RobotDiagramBuilder(time_step=0.0)
    instance = add_ur10_model(builder.plant())
    model = builder.Build()
    checker = SceneGraphCollisionChecker(
        model=model,
        robot_model_instances=[instance],
        edge_step_size=0.05,
        env_collision_padding=0.0,
        self_collision_padding=0.0,
        # One context: the controller calls it from one thread.
        implicit_context_parallelism=Parallelism(False),
    )
    world = checker.plant().world_body()
    for obstacle in obstacles:
        if not obstacle_geometry.is_moving(obstacle):
            checker.AddCollisionShapeToBody(
                _STATIC_GROUP,
                world,
                obstacle_geometry.shape(obstacle),
                obstacle_geometry.pose(obstacle, 0.0),
            )
    return checker, instance


_LIBC = ctypes.CDLL(None)


@contextlib.contextmanager
def silenced_stdout():
    """Points file descriptor 1 at /dev/null for the block (flushing the C
    and Python buffers on both sides, so nothing crosses over)."""
    sys.stdout.flush()
    _LIBC.fflush(None)
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        _LIBC.fflush(None)
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


class DrakeDiffIkCollisionController(JointVelocityController):
    """Drake's ``DifferentialInverseKinematicsSystem`` with its
    ``CollisionConstraint``, fed ``V = -K e + Ẋ_r``.

    The Drake system is not wired into the diagram: it is evaluated each tick
    in a private context whose inputs (q, nominal posture = q, and V shifted
    to the origin of ``end_effector_frame``, in W) are fixed first. Moving
    obstacles are re-placed in the collision checker at the tick's time.

    Ports (inherited from ``JointVelocityController``): value and
    hjb_residual are NaN; collision_cost is unused (the checker measures).

    Args:
        kinematics: end-effector pose and Jacobian.
        config: the parameters.
        obstacles: the scenario's obstacles (sphere, box, cylinder).
    """

    __slots__ = ()

    # (Its memory, a frozen dataclass, is built anew every tick.)
    memory_is_immutable = True

    def __init__(
        self,
        kinematics: ArmKinematics,
        config: DrakeDiffIkCollisionConfig,
        obstacles=(),
        *,
        period: float = DEFAULT_CONTROL_PERIOD,
    ):
        super().__init__(
            kinematics, period=period, initial_memory=DiffIkCollisionMemory()
        )
        if config.collision_horizon < 0.0:
            raise ValueError("collision_horizon must be >= 0")
        self._config = config
        self._obstacles = list(obstacles)
        self._moving = [o for o in self._obstacles if obstacle_geometry.is_moving(o)]
        self._moving_motions = [obstacle_geometry.motion(o) for o in self._moving]
        self._checker, instance = make_collision_checker(self._obstacles)
        plant = self._checker.plant()
        if plant.num_positions() != self._n:
            raise ValueError("the checker's plant does not match the kinematics")
        self._checker_plant = plant
        self._plant_context = plant.CreateDefaultContext()
        self._frame = plant.GetFrameByName(config.end_effector_frame, instance)
        self._frame_name = self._frame.scoped_name().get_full()
        mask = DofMask.MakeFromModel(plant, instance)
        horizon = config.collision_horizon or self.period
        recipe = _Dik.Recipe()
        recipe.AddIngredient(
            _Dik.LeastSquaresCost(
                _Dik.LeastSquaresCost.Config(
                    cartesian_qp_weight=config.cartesian_qp_weight
                )
            )
        )
        recipe.AddIngredient(
            _Dik.CollisionConstraint(
                _Dik.CollisionConstraint.Config(
                    safety_distance=config.safety_distance,
                    influence_distance=config.influence_distance,
                )
            )
        )
        limits = kinematics.velocity_limits()
        lower, upper = kinematics.position_limits()
        joint_limits = JointLimits(
            lower,
            upper,
            -limits,
            limits,
            np.full(self._n, -np.inf),
            np.full(self._n, np.inf),
        )
        recipe.AddIngredient(
            _Dik.JointVelocityLimitConstraint(
                _Dik.JointVelocityLimitConstraint.Config(
                    min_margin=config.joint_limit_min_margin,
                    influence_margin=config.joint_limit_influence_margin,
                ),
                joint_limits,
            )
        )
        self._dik = _Dik(
            recipe=recipe,
            task_frame=plant.world_frame().scoped_name().get_full(),
            collision_checker=self._checker,
            active_dof=mask,
            time_step=horizon,
            K_VX=1.0,
            # Clamping is not applied to the velocity input (Drake's note);
            # set it large so it never would be.
            Vd_TG_limit=SpatialVelocity(np.full(6, 1e6)),
        )
        self._dik_context = self._dik.CreateDefaultContext()
        self._bus = BusValue()
        self._position_gain = config.gain * config.position_gain
        self._orientation_gain = config.gain * config.orientation_gain
        a = np.asarray(config.acceleration_limits, dtype=float)
        self._acceleration = (
            None if a.size == 0 else np.broadcast_to(a, (self._n,)).copy()
        )

    @property
    def differential_ik(self) -> DifferentialInverseKinematicsSystem:
        return self._dik

    @property
    def collision_checker(self) -> SceneGraphCollisionChecker:
        return self._checker

    def _place_moving_obstacles(self, t: float) -> None:
        if not self._moving:
            return
        checker = self._checker
        checker.RemoveAllAddedCollisionShapes(_MOVING_GROUP)
        world = self._checker_plant.world_body()
        for obstacle, motion in zip(self._moving, self._moving_motions, strict=True):
            checker.AddCollisionShapeToBody(
                _MOVING_GROUP,
                world,
                obstacle_geometry.shape(obstacle),
                RigidTransform(obstacle_geometry.rotation(obstacle), motion.center(t)),
            )

    def solve(self, q, X, e, twist, t: float = 0.0) -> np.ndarray:
        """Returns Drake's command for one state (zero when its QP fails).

        Args:
            q: measured joint positions (n,).
            X: end-effector pose (7,) at q.
            e: pose error (6,).
            twist: target twist Ẋ_r = [v ; ω] (6,).
            t: time, s (where the moving obstacles are).
        """
        V_WE = desired_spatial_velocity(
            e, twist, self._position_gain, self._orientation_gain
        )
        return self._solve_for(q, X, V_WE, t)

    def _solve_for(self, q, X, V_WE, t: float) -> np.ndarray:
        """`solve` for the desired spatial velocity V_WE ([ω ; v], at the
        end effector) already formed."""
        q = np.asarray(q, dtype=float)
        self._place_moving_obstacles(t)
        plant, plant_context = self._checker_plant, self._plant_context
        plant.SetPositions(plant_context, q)
        p_WT = self._frame.CalcPoseInWorld(plant_context).translation()
        V_WT = shift_spatial_velocity(V_WE, np.asarray(X, dtype=float)[:3] - p_WT)
        self._bus.Set(self._frame_name, AbstractValue.Make(SpatialVelocity(V_WT)))
        dik, context = self._dik, self._dik_context
        dik.get_input_port_position().FixValue(context, q)
        dik.get_input_port_nominal_posture().FixValue(context, q)
        dik.get_input_port_desired_cartesian_velocities().FixValue(context, self._bus)
        port = dik.get_output_port_commanded_velocity()
        if not self._config.silence_solver_output:
            return np.array(port.Eval(context))
        with silenced_stdout():
            return np.array(port.Eval(context))

    def compute(
        self, step: ControllerInput, memory: DiffIkCollisionMemory
    ) -> ControllerOutput:
        V = desired_spatial_velocity(
            step.e, step.twist, self._position_gain, self._orientation_gain
        )
        velocity = self._solve_for(step.q, step.X, V, step.t)
        failed = bool(np.all(velocity == 0.0) and np.any(V != 0.0))
        if self._acceleration is not None:
            previous = (
                np.zeros(self._n)
                if memory.previous_velocity is None
                else memory.previous_velocity
            )
            step_limit = self._acceleration * self.period
            velocity = np.clip(velocity, previous - step_limit, previous + step_limit)
        memory = DiffIkCollisionMemory(
            previous_velocity=velocity,
            no_solution=memory.no_solution + int(failed),
        )
        return ControllerOutput(velocity=velocity, memory=memory)


def make_controller(
    config: DrakeDiffIkCollisionConfig,
    kinematics: ArmKinematics,
    obstacles,
    spheres: ArmSpheres,
    period: float = DEFAULT_CONTROL_PERIOD,
) -> DrakeDiffIkCollisionController:
    """Returns the baseline; it uses the obstacles' own shapes (not
    `spheres`: Drake's checker measures the arm's collision geometry)."""
    return DrakeDiffIkCollisionController(kinematics, config, obstacles, period=period)
