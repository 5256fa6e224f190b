"""Exact integration of a zero-order-held joint-velocity command, in Drake's
C++ primitives (nothing here runs Python during a simulation)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.analysis import SimulatorConfig
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Adder, Gain, Integrator, Multiplexer, Saturation


def integration_config(step: float) -> SimulatorConfig:
    """The simulator settings under which ``JointVelocityIntegrator`` is
    exact: fixed-step explicit Euler with steps no longer than `step` (the
    held command is constant over a step, so one Euler step is its exact
    integral)."""
    return SimulatorConfig(
        integration_scheme="explicit_euler",
        max_step_size=float(step),
        use_error_control=False,
    )


class JointVelocityIntegrator(Diagram):
    """Integrates a joint-velocity command held constant between updates.

    It is the ideal arm of the ``kinematic`` plant mode (qdot = u) and, in
    the ``dynamic`` mode, the reference of the joint servos (as the UR10's
    servo tracks the integral of a ``speedj`` command).

    The position is Drake's ``Integrator``, a continuous state: simulated
    with ``integration_config(step)`` (explicit Euler, steps of at most
    `step`), each step integrates the held command exactly, so sampling it
    at the control instants gives ``q_{k+1} = q_k + T u_k``.

    .. pydrake_system::

        name: JointVelocityIntegrator
        input_ports:
        - velocity_command
        output_ports:
        - state

    With position limits, q is held inside them (as the dynamic plant's
    joint limits hold the real joints): the rate integrated is
    ``clip(u, (lower - q)/step, (upper - q)/step)``, which brings a joint
    driven outward exactly to its limit at the end of the step and then
    keeps it there, and is ``u`` elsewhere. It is computed as
    ``clip(u + q/step, lower/step, upper/step) - q/step``, a constant
    ``Saturation`` between two gains, which rounds ``u`` to about
    ``1e-16 |q|/step`` rad/s. A step shorter than `step` (an event between
    two updates) brings a joint more slowly to its limit, never past it.

    Ports:
        velocity_command (n): u, rad/s (piecewise constant).
        state (2n): [q ; v], the integrated position and the rate
            integrated (u where no limit is active; zero for a joint held
            at its limit).

    Args:
        num_positions: n.
        step: the simulator's integration step, s (the control period, or
            a divisor of it: the discrete plant's time step).
        initial_positions: q at t = 0 (defaults to zeros).
        position_limits: optional (lower, upper) joint limits.
    """

    __slots__ = ()

    def __init__(
        self,
        num_positions: int,
        step: float,
        initial_positions=None,
        position_limits=None,
    ):
        super().__init__()
        n = int(num_positions)
        self._n = n
        self._step = float(step)
        builder = DiagramBuilder()
        q0 = (
            np.zeros(n)
            if initial_positions is None
            else np.asarray(initial_positions, float).reshape(n)
        )
        self._integrator = builder.AddNamedSystem("positions", Integrator(q0))
        state = builder.AddNamedSystem("state", Multiplexer([n, n]))
        builder.Connect(self._integrator.get_output_port(), state.get_input_port(0))
        limited = position_limits is not None and (
            np.isfinite(position_limits[0]).any()
            or np.isfinite(position_limits[1]).any()
        )
        if limited:
            lower = np.asarray(position_limits[0], dtype=float).reshape(n)
            upper = np.asarray(position_limits[1], dtype=float).reshape(n)
            rate = 1.0 / self._step
            q_rate = builder.AddNamedSystem("position_rate", Gain(rate, n))
            shifted = builder.AddNamedSystem("shifted_command", Adder(2, n))
            clipped = builder.AddNamedSystem(
                "limits", Saturation(lower * rate, upper * rate)
            )
            minus_q_rate = builder.AddNamedSystem("minus_position_rate", Gain(-rate, n))
            velocity = builder.AddNamedSystem("limited_velocity", Adder(2, n))
            positions = self._integrator.get_output_port()
            builder.Connect(positions, q_rate.get_input_port())
            builder.Connect(positions, minus_q_rate.get_input_port())
            builder.Connect(q_rate.get_output_port(), shifted.get_input_port(1))
            builder.Connect(shifted.get_output_port(), clipped.get_input_port())
            builder.Connect(clipped.get_output_port(), velocity.get_input_port(0))
            builder.Connect(minus_q_rate.get_output_port(), velocity.get_input_port(1))
            builder.Connect(
                velocity.get_output_port(), self._integrator.get_input_port()
            )
            builder.Connect(velocity.get_output_port(), state.get_input_port(1))
            builder.ExportInput(shifted.get_input_port(0), "velocity_command")
        else:
            builder.ExportInput(self._integrator.get_input_port(), "velocity_command")
            builder.ConnectInput("velocity_command", state.get_input_port(1))
        builder.ExportOutput(state.get_output_port(), "state")
        builder.BuildInto(self)

    @property
    def step(self) -> float:
        return self._step

    def set_initial_positions(self, context, q0) -> None:
        """Sets q = q0 in this system's context."""
        self._integrator.set_integral_value(
            self.GetMutableSubsystemContext(self._integrator, context),
            np.asarray(q0, dtype=float).reshape(self._n),
        )
