"""The closed-form HJB controller as a discrete Drake system."""

from __future__ import annotations

import time

import numpy as np

from hjb_drake.control import hjb_kernel, laws
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.systems.velocity_controller import (
    ControllerInput,
    ControllerOutput,
    JointVelocityController,
)


class HjbController(JointVelocityController):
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
        - target_stamp
        output_ports:
        - velocity_command
        - pose_error
        - diagnostics
        - value
        - hjb_residual
        - saturated
        - fault
        - compute_time
        - command_limited
        - target_stale
        - protective_stop

    Ports (see ``JointVelocityController``):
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
        compute_time (1): wall-clock seconds of the law at the last update.
        diagnostics (6): value, hjb_residual, saturated, fault, compute_time
            and command_limited in one vector (``DIAGNOSTICS``).
        target_stamp (1), command_limited (1), target_stale (1),
            protective_stop (1): the command stage's (see
            ``JointVelocityController``).

    Args:
        kinematics: pose and Jacobian of the end effector.
        Q: diag(Q), 6-vector.
        R: diag(R), n-vector.
        period: control period, seconds (125 Hz by default).
        velocity_limits: joint-velocity limits (n,), the plant's by default.
        feedback_threshold, singular_value_threshold, max_damping: see
            ``hjb_drake.control.laws``.
        step_fraction: the sampled-data guard's fraction (see
            ``laws.sampled_data_scale``); None runs the paper's law as
            written.
    """

    __slots__ = ()

    carries_memory = False
    saturates_itself = True

    def __init__(
        self,
        kinematics: ArmKinematics,
        Q,
        R,
        *,
        period: float = laws.DEFAULT_CONTROL_PERIOD,
        velocity_limits=None,
        feedback_threshold: float = laws.DEFAULT_FEEDBACK_THRESHOLD,
        singular_value_threshold: float = laws.DEFAULT_SINGULAR_VALUE_THRESHOLD,
        max_damping: float = laws.DEFAULT_MAX_DAMPING,
        step_fraction: float | None = laws.DEFAULT_STEP_FRACTION,
    ):
        super().__init__(kinematics, period=period, velocity_limits=velocity_limits)
        n = kinematics.num_positions
        self._law = laws.HjbLaw(
            np.asarray(Q, dtype=float).reshape(6),
            np.asarray(R, dtype=float).reshape(n),
            self._velocity_limits,
            period=self.period,
            step_fraction=step_fraction,
            feedback_threshold=feedback_threshold,
            singular_value_threshold=singular_value_threshold,
            max_damping=max_damping,
        )

        # The regulation tick's arrays (``hjb_kernel.regulation_tick``): the
        # arm's chain and the law's weights, limits and options; None when
        # the chain is not one the kernel takes (the general update then).
        try:
            chain = kinematics.serial_chain()
        except ValueError:
            self._tick_arrays = None
        else:
            law = self._law
            self._tick_arrays = (
                chain.fixed,
                chain.axes,
                chain.velocity,
                chain.X_CE,
                np.array(law.Q),
                np.sqrt(law.R),
                law.R**-0.25,
                np.array(law.R),
                np.array(law.velocity_limits),
                np.array(
                    [
                        float(law.period is not None and law.step_fraction is not None),
                        law.period or 0.0,
                        law.step_fraction or 0.0,
                        law.feedback_threshold,
                    ]
                ),
            )

    @property
    def law(self) -> laws.HjbLaw:
        return self._law

    @property
    def Q(self) -> np.ndarray:
        return self._law.Q.copy()

    @property
    def R(self) -> np.ndarray:
        return self._law.R.copy()

    def _update(self, context, state) -> None:
        # A regulation tick is one compiled call (the input check, the pose
        # and Jacobian, the pose error and the law: ``hjb_kernel``), then
        # the command stage if any; tracking (a nonzero target twist),
        # latency compensation, non-finite weights and a chain the kernel
        # does not take run the general update (``compute``).
        if (
            self._tick_arrays is None
            or self._latency_periods != 0
            or not self._law.has_finite_weights
            or (
                self._twist_port.HasValue(context)
                and any(self._twist_port.Eval(context).tolist())
            )
        ):
            super()._update(context, state)
            return
        n = self._n
        x = self._state_port.Eval(context)
        X_r = self._pose_port.Eval(context)
        cost = (
            float(self._cost_port.Eval(context)[0])
            if self._cost_port.HasValue(context)
            else 0.0
        )
        # (A buffer of its own per call: contexts may be updated on threads.)
        out = np.empty(n + 9)
        start = time.perf_counter()
        code = hjb_kernel.regulation_tick(x, X_r, cost, *self._tick_arrays, out)
        elapsed = time.perf_counter() - start
        discrete = state.get_mutable_discrete_state()
        if code != hjb_kernel.TICK_OK:
            u, limited = self._fault_command(context, discrete)
            if code == hjb_kernel.TICK_BAD_INPUT:
                e, elapsed = np.zeros(6), 0.0
            else:
                e = out[n : n + 6]
            self._write(discrete, u, e, (0.0, 0.0, 0.0, 1.0, elapsed, limited))
            return
        u = out[:n]
        limited = 0.0
        if self._stage is not None:
            u, limited = self._limit(context, discrete, u.copy(), x[:n])
        self._write(
            discrete,
            u,
            out[n : n + 6],
            (out[n + 6], out[n + 7], out[n + 8], 0.0, elapsed, limited),
        )

    def compute(self, step: ControllerInput, memory) -> ControllerOutput:
        # (The base class checked the measurements: J and e are finite.)
        command = self._law.command_from_finite(
            step.J, step.e, step.collision_cost, step.twist
        )
        if command.fault:
            # (The base class turns it into a zero command and a fault flag.)
            return ControllerOutput(np.full(self._n, np.nan))
        return ControllerOutput(
            command.velocity, None, command.value, command.residual, command.saturated
        )
