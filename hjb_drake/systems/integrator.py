"""Exact integration of a zero-order-held joint-velocity command."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class JointVelocityIntegrator(LeafSystem):
    """Integrates a joint-velocity command held constant between updates.

    It is the ideal arm of the ``kinematic`` plant mode (qdot = u) and, in
    the ``dynamic`` mode, the reference of the joint servos (as the UR10's
    servo tracks the integral of a ``speedj`` command).

    The state is the position at the last update and that update's time;
    the output is exact for a piecewise-constant command:
    ``q(t) = q_k + (t - t_k) u(t)``, so sampling it at the control instants
    gives ``q_{k+1} = q_k + T u_k`` with no extra delay.

    .. pydrake_system::

        name: JointVelocityIntegrator
        input_ports:
        - velocity_command
        output_ports:
        - state

    With position limits, q is held inside them (as the dynamic plant's
    joint limits hold the real joints) and the velocity output of a joint
    at its limit, pushed outward, is zero.

    Ports:
        velocity_command (n): u, rad/s (piecewise constant).
        state (2n): [q ; v], the integrated position and its velocity (u
            where no limit is active).

    Args:
        num_positions: n.
        period: the update period, seconds; the command must be constant
            between updates (the controller's period or a divisor of it).
        initial_positions: q at t = 0 (defaults to zeros).
        position_limits: optional (lower, upper) joint limits.
    """

    def __init__(
        self,
        num_positions: int,
        period: float,
        initial_positions=None,
        position_limits=None,
    ):
        super().__init__()
        n = int(num_positions)
        self._n = n
        if position_limits is None:
            self._lower = np.full(n, -np.inf)
            self._upper = np.full(n, np.inf)
        else:
            self._lower = np.asarray(position_limits[0], dtype=float).reshape(n)
            self._upper = np.asarray(position_limits[1], dtype=float).reshape(n)
        self._limited = bool(
            np.isfinite(self._lower).any() or np.isfinite(self._upper).any()
        )
        q0 = (
            np.zeros(n)
            if initial_positions is None
            else np.asarray(initial_positions, float)
        )
        self._command_port = self.DeclareVectorInputPort("velocity_command", n)
        self._state_index = self.DeclareDiscreteState(np.concatenate([q0, [0.0]]))
        # An unrestricted update, like the controllers': Drake applies all
        # unrestricted updates of one instant from the same pre-update
        # context (and before any discrete update), so this one integrates
        # the command held over the period that just ended.
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period_sec=period, offset_sec=0.0, update=self._update
        )
        self.DeclareVectorOutputPort("state", BasicVector(2 * n), self._calc_state)

    def set_initial_positions(self, context, q0) -> None:
        """Sets q(0) = q0 in this system's context."""
        context.SetDiscreteState(
            self._state_index,
            np.concatenate([np.asarray(q0, float), [context.get_time()]]),
        )

    def _positions(self, context) -> tuple[np.ndarray, np.ndarray]:
        """Returns (q(t), u) for the context's time."""
        held = context.get_discrete_state(self._state_index).get_value()
        u = np.array(self._command_port.Eval(context))
        q = held[: self._n] + (context.get_time() - held[self._n]) * u
        if self._limited:
            np.clip(q, self._lower, self._upper, out=q)
        return q, u

    def _update(self, context, state) -> None:
        q, _ = self._positions(context)
        held = np.empty(self._n + 1)
        held[: self._n] = q
        held[self._n] = context.get_time()
        state.get_mutable_discrete_state(self._state_index).SetFromVector(held)

    def _calc_state(self, context, output) -> None:
        q, u = self._positions(context)
        if self._limited:
            u[((q <= self._lower) & (u < 0.0)) | ((q >= self._upper) & (u > 0.0))] = 0.0
        x = output.get_mutable_value()
        x[: self._n] = q
        x[self._n :] = u
