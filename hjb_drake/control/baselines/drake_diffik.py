"""Drake's differential IK as a baseline: the peer a Drake user reaches for.

Not one of the paper's baselines. Each tick the desired end-effector spatial
velocity ``V = -K e + Ẋ_r`` (our [v ; ω] order; e = X ⊖ X_r) is handed to
``pydrake.multibody.inverse_kinematics.DoDifferentialInverseKinematics``,
which solves the QP::

    min  -100 α + |P (v_next - ...)|²   s.t.  J v_next = α V,  0 <= α <= 1,
         joint position, velocity and acceleration limits,

i.e. it keeps the direction of V and shrinks it until every limit holds. On a
6-DOF arm with a 6-D task the null-space term P is empty, so the nominal
posture and the joint-centering gain play no role and are not set.

Drake also offers ``DifferentialInverseKinematicsSystem`` (pydrake 1.51.1 has
it, with ``CollisionConstraint``, ``CartesianVelocityLimitConstraint``, ... as
recipe ingredients). Its collision constraint needs a ``CollisionChecker``
(a ``RobotDiagram`` with its own SceneGraph); it is not used here.
"""

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsParameters,
    DifferentialInverseKinematicsStatus,
    DoDifferentialInverseKinematics,
)

from hjb_drake.control.baselines.configs import DrakeDiffIkConfig
from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.geometry.arm_spheres import ArmSpheres
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.sim.configs import SphereObstacle
from hjb_drake.systems.velocity_controller import (
    ControllerInput,
    ControllerOutput,
    JointVelocityController,
)


@dataclass(frozen=True)
class DiffIkMemory:
    """What DiffIK carries between ticks: the last command and counts of the
    ticks at which it did not find a full solution."""

    # The command of the previous tick (n,); None before the first (at rest).
    previous_velocity: np.ndarray | None = None
    # Ticks with status kStuck (α below stuck_scaling).
    stuck: int = 0
    # Ticks with status kNoSolutionFound: zero was commanded.
    no_solution: int = 0


def desired_spatial_velocity(e, twist, position_gain: float, orientation_gain: float):
    """Returns the desired end-effector spatial velocity in Drake's order.

    ``V = -K e + Ẋ_r`` in our [v ; ω] order, returned as [ω ; v].

    Args:
        e: pose error X ⊖ X_r (6,), [position ; rotation vector].
        twist: target twist Ẋ_r = [v ; ω] (6,).
        position_gain, orientation_gain: K on the two halves, 1/s.
    """
    # (In Python floats, as numpy would form them, −K times each component
    # plus the twist's: this runs once or twice a tick, where numpy's
    # per-call cost on 3-vectors is most of the work.)
    e0, e1, e2, e3, e4, e5 = np.asarray(e, dtype=float).reshape(6).tolist()
    t0, t1, t2, t3, t4, t5 = np.asarray(twist, dtype=float).reshape(6).tolist()
    kp, kw = -float(position_gain), -float(orientation_gain)
    return np.array(
        (
            kw * e3 + t3,
            kw * e4 + t4,
            kw * e5 + t5,
            kp * e0 + t0,
            kp * e1 + t1,
            kp * e2 + t2,
        )
    )


def shift_spatial_velocity(V_WE, p_TE_W) -> np.ndarray:
    """Returns the spatial velocity [ω ; v] of a point T given that of E,
    with ``p_TE_W`` the vector from T to E in W: ``v_T = v_E - ω × p_TE``."""
    # (ω × p in Python floats, the products and differences np.cross forms,
    # in its order: a tenth of its cost on one pair of 3-vectors, every tick.)
    wx, wy, wz, vx, vy, vz = np.asarray(V_WE, dtype=float).reshape(6).tolist()
    px, py, pz = np.asarray(p_TE_W, dtype=float).reshape(3).tolist()
    return np.array(
        (
            wx,
            wy,
            wz,
            vx - (wy * pz - wz * py),
            vy - (wz * px - wx * pz),
            vz - (wx * py - wy * px),
        )
    )


def make_parameters(
    config: DrakeDiffIkConfig,
    kinematics: ArmKinematics,
    period: float = DEFAULT_CONTROL_PERIOD,
) -> DifferentialInverseKinematicsParameters:
    """Returns DiffIK's parameters: time step = the control period, the plant's position
    limits (optional), the plant's velocity limits and the config's
    acceleration limits."""
    n = kinematics.num_positions
    parameters = DifferentialInverseKinematicsParameters(n, n)
    parameters.set_time_step(period)
    if config.use_position_limits:
        parameters.set_joint_position_limits(kinematics.position_limits())
    limits = kinematics.velocity_limits()
    parameters.set_joint_velocity_limits((-limits, limits))
    if len(config.acceleration_limits) > 0:
        a = np.broadcast_to(np.asarray(config.acceleration_limits, dtype=float), (n,))
        parameters.set_joint_acceleration_limits((-a.copy(), a.copy()))
    parameters.set_maximum_scaling_to_report_stuck(config.stuck_scaling)
    return parameters


class DrakeDiffIkController(JointVelocityController):
    """Drake's ``DoDifferentialInverseKinematics`` fed ``V = -K e + Ẋ_r``.

    Every tick: V in [ω ; v] order is shifted from the controlled point E to
    the origin of ``end_effector_frame`` (E may carry a tool offset), and
    Drake's (plant, context, V_WE, frame, parameters) overload solves for the
    joint velocity with a private plant context (fully overwritten every
    call) holding the measured q and, as v, the previous command (or the
    measured v, see ``velocity_reference``). When the status is not
    kSolutionFound (kStuck or kNoSolutionFound) the command is zero (on kStuck
    optionally DiffIK's scaled-down solution, see ``command_stuck_solution``)
    and the tick is counted in the memory (``DiffIkMemory``), which also
    carries the previous command. A zero command after kNoSolutionFound is a
    velocity jump the acceleration limits do not see.

    Ports (inherited from ``JointVelocityController``):
        estimated_state, desired_pose, desired_twist, collision_cost (unused)
        in; velocity_command, pose_error, value and hjb_residual (NaN: DiffIK
        has no value function), saturated, fault, compute_time out.

    Redundancy caveat and obstacles: plain DiffIK has no obstacle term. The
    6-D pose task leaves no null space on the 6-DOF arm, and the equality
    ``J v = α V`` admits only slowing down along V, never going around: this
    baseline ignores the obstacles (the observer still measures clearance).

    Args:
        kinematics: end-effector pose and Jacobian (its plant is used).
        config: the parameters.
    """

    __slots__ = ()

    # (Its memory, a frozen dataclass, is built anew every tick.)
    memory_is_immutable = True

    def __init__(
        self,
        kinematics: ArmKinematics,
        config: DrakeDiffIkConfig,
        *,
        period: float = DEFAULT_CONTROL_PERIOD,
    ):
        super().__init__(kinematics, period=period, initial_memory=DiffIkMemory())
        self._config = config
        self._plant = kinematics.plant
        self._context = self._plant.CreateDefaultContext()
        self._frame = self._plant.GetFrameByName(config.end_effector_frame)
        self._parameters = make_parameters(config, kinematics, self.period)
        if config.velocity_reference not in ("command", "measured"):
            raise ValueError(
                f"velocity_reference must be 'command' or 'measured', got "
                f"{config.velocity_reference!r}"
            )
        self._measured_reference = config.velocity_reference == "measured"
        self._position_gain = config.gain * config.position_gain
        self._orientation_gain = config.gain * config.orientation_gain

    @property
    def parameters(self) -> DifferentialInverseKinematicsParameters:
        return self._parameters

    def solve(self, q, v, X, e, twist):
        """Returns Drake's DiffIK result for one state.

        Args:
            q: measured joint positions (n,).
            v: the current joint velocities DiffIK starts from (n,).
            X: end-effector pose (7,) at q.
            e: pose error (6,).
            twist: target twist Ẋ_r = [v ; ω] (6,).
        """
        plant, context = self._plant, self._context
        plant.SetPositions(context, np.asarray(q, dtype=float))
        plant.SetVelocities(context, np.asarray(v, dtype=float))
        V_WE = desired_spatial_velocity(
            e, twist, self._position_gain, self._orientation_gain
        )
        p_WT = self._frame.CalcPoseInWorld(context).translation()
        V_WT = shift_spatial_velocity(V_WE, np.asarray(X, dtype=float)[:3] - p_WT)
        return DoDifferentialInverseKinematics(
            plant, context, V_WT, self._frame, self._parameters
        )

    def compute(self, step: ControllerInput, memory: DiffIkMemory) -> ControllerOutput:
        if self._measured_reference or memory.previous_velocity is None:
            v_current = step.v if self._measured_reference else np.zeros(self._n)
        else:
            v_current = memory.previous_velocity
        result = self.solve(step.q, v_current, step.X, step.e, step.twist)
        status = result.status
        stuck = status == DifferentialInverseKinematicsStatus.kStuck
        found = status == DifferentialInverseKinematicsStatus.kSolutionFound
        if found or (stuck and self._config.command_stuck_solution):
            velocity = np.asarray(result.joint_velocities, dtype=float)
        else:
            velocity = np.zeros(self._n)
        memory = DiffIkMemory(
            previous_velocity=velocity,
            stuck=memory.stuck + int(stuck),
            no_solution=memory.no_solution + int(not (found or stuck)),
        )
        return ControllerOutput(velocity=velocity, memory=memory)


def make_controller(
    config: DrakeDiffIkConfig,
    kinematics: ArmKinematics,
    obstacles: list[SphereObstacle],
    spheres: ArmSpheres,
    period: float = DEFAULT_CONTROL_PERIOD,
) -> DrakeDiffIkController:
    """Returns the DiffIK baseline; it ignores `obstacles` and `spheres`."""
    return DrakeDiffIkController(kinematics, config, period=period)
