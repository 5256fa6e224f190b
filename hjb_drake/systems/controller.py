"""The closed-form HJB controller as a discrete Drake system."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from hjb_drake import laws
from hjb_drake.kinematics import ArmKinematics
from hjb_drake.task_space import pose_error


class HjbController(LeafSystem):
    """The paper's closed-form HJB joint-velocity law, sampled at a fixed rate.

    Every ``period`` seconds it reads its inputs, computes
    ``u = -R^{-1/2} Jᵀe/‖Jᵀe‖ sqrt(eᵀQe + C_o) + J⁺ Ẋ_r`` (eq. 16 with the
    collision cost; eq. 17 when a target twist is given), scales it to the
    joint-velocity limits and holds it: every output is discrete state, so
    there is no direct feedthrough and no algebraic loop.

    .. pydrake_system::

        name: HjbController
        input_ports:
        - estimated_state
        - desired_pose
        - desired_twist
        - collision_cost
        output_ports:
        - velocity_command
        - pose_error
        - value
        - hjb_residual
        - saturated
        - fault

    Ports:
        estimated_state (2n): [q ; v] of the arm.
        desired_pose (7): X_r = [p ; q_wxyz] in W; the quaternion is
            normalized; a zero or non-finite one is a fault.
        desired_twist (6): Ẋ_r = [v ; ω] in W; zero when unconnected.
        collision_cost (1): C_o; zero when unconnected.
        velocity_command (n): the saturated joint-velocity command, rad/s.
        pose_error (6): e = X ⊖ X_r at the last update.
        value (1): ½ eᵀQe + C_o at the last update.
        hjb_residual (1): relative residual of the HJB equation (10) for the
            feedback sent; 0 unless the command was saturated or guarded.
        saturated (1): 1 when the command was scaled to the limits.
        fault (1): 1 when an input was non-finite (the command is then zero).

    Args:
        kinematics: pose and Jacobian of the end effector.
        Q: diag(Q), 6-vector.
        R: diag(R), n-vector.
        period: control period, seconds (125 Hz by default).
        velocity_limits: joint-velocity limits (n,), the plant's by default.
        feedback_threshold, singular_value_threshold, max_damping: see
            ``hjb_drake.laws``.
        step_fraction: the sampled-data guard's fraction (see
            ``laws.sampled_data_scale``); None runs the paper's law as
            written.
    """

    def __init__(
        self,
        kinematics: ArmKinematics,
        Q,
        R,
        *,
        period: float = 0.008,
        velocity_limits=None,
        feedback_threshold: float = laws.DEFAULT_FEEDBACK_THRESHOLD,
        singular_value_threshold: float = laws.DEFAULT_SINGULAR_VALUE_THRESHOLD,
        max_damping: float = laws.DEFAULT_MAX_DAMPING,
        step_fraction: float | None = laws.DEFAULT_STEP_FRACTION,
    ):
        super().__init__()
        n = kinematics.num_positions
        self._kinematics = kinematics
        self._n = n
        self._Q = np.asarray(Q, dtype=float).reshape(6)
        self._R = np.asarray(R, dtype=float).reshape(n)
        self._period = float(period)
        self._velocity_limits = np.asarray(
            kinematics.velocity_limits()
            if velocity_limits is None
            else velocity_limits,
            dtype=float,
        ).reshape(n)
        self._law_options = dict(
            period=self._period,
            step_fraction=step_fraction,
            feedback_threshold=feedback_threshold,
            singular_value_threshold=singular_value_threshold,
            max_damping=max_damping,
        )

        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._pose_port = self.DeclareVectorInputPort("desired_pose", 7)
        self._twist_port = self.DeclareVectorInputPort("desired_twist", 6)
        self._cost_port = self.DeclareVectorInputPort("collision_cost", 1)

        self._u_index = self.DeclareDiscreteState(n)
        self._e_index = self.DeclareDiscreteState(6)
        self._value_index = self.DeclareDiscreteState(1)
        self._residual_index = self.DeclareDiscreteState(1)
        self._saturated_index = self.DeclareDiscreteState(1)
        self._fault_index = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._period, offset_sec=0.0, update=self._update
        )
        self.DeclareStateOutputPort("velocity_command", self._u_index)
        self.DeclareStateOutputPort("pose_error", self._e_index)
        self.DeclareStateOutputPort("value", self._value_index)
        self.DeclareStateOutputPort("hjb_residual", self._residual_index)
        self.DeclareStateOutputPort("saturated", self._saturated_index)
        self.DeclareStateOutputPort("fault", self._fault_index)

    @property
    def period(self) -> float:
        return self._period

    @property
    def Q(self) -> np.ndarray:
        return self._Q.copy()

    @property
    def R(self) -> np.ndarray:
        return self._R.copy()

    def _read_optional(self, port, context, size: int) -> np.ndarray:
        return port.Eval(context) if port.HasValue(context) else np.zeros(size)

    def _update(self, context, discrete_state) -> None:
        x = self._state_port.Eval(context)
        X_r = np.array(self._pose_port.Eval(context), dtype=float)
        twist = self._read_optional(self._twist_port, context, 6)
        cost = float(self._read_optional(self._cost_port, context, 1)[0])
        q = x[: self._n]
        quaternion_norm = np.linalg.norm(X_r[3:])
        valid = (
            np.all(np.isfinite(q))
            and np.all(np.isfinite(X_r))
            and np.all(np.isfinite(twist))
            and np.isfinite(cost)
            and quaternion_norm > 1e-9
        )
        if not valid:
            self._write(
                discrete_state, np.zeros(self._n), np.zeros(6), 0.0, 0.0, 0.0, 1.0
            )
            return
        X, J = self._kinematics.pose_and_jacobian(q)
        e = pose_error(X, X_r)
        command = laws.hjb_command(
            J,
            e,
            self._Q,
            self._R,
            self._velocity_limits,
            collision_cost=cost,
            xdot_r=twist,
            **self._law_options,
        )
        if command.fault:
            self._write(discrete_state, np.zeros(self._n), e, 0.0, 0.0, 0.0, 1.0)
            return
        self._write(
            discrete_state,
            command.velocity,
            e,
            command.value,
            command.residual,
            float(command.saturated),
            0.0,
        )

    def _write(self, discrete_state, u, e, value, residual, saturated, fault) -> None:
        discrete_state.get_mutable_vector(self._u_index).SetFromVector(u)
        discrete_state.get_mutable_vector(self._e_index).SetFromVector(e)
        discrete_state.get_mutable_vector(self._value_index).SetAtIndex(0, value)
        discrete_state.get_mutable_vector(self._residual_index).SetAtIndex(0, residual)
        discrete_state.get_mutable_vector(self._saturated_index).SetAtIndex(
            0, saturated
        )
        discrete_state.get_mutable_vector(self._fault_index).SetAtIndex(0, fault)
