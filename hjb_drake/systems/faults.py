"""Fault injection between the controller, the target and the plant.

Each system here is wired by ``hjb_drake.apps.episode.diagram.build_diagram`` only when
the scenario's ``faults`` section asks for it, so the default diagram is
unchanged. The random ones read a ``RandomSource`` on an input port (seeded
through the diagram's random context), never ``np.random``. Encoder noise is
the diagram's measurement-noise chain and needs no system of its own.

Timing: the controller updates at t_k with an unrestricted update, and Drake
applies every unrestricted update of one instant from the same pre-update
context (before any discrete update). The systems here that keep memory use
unrestricted updates too, so at t_k they see the controller's previous
command u_{k-1}, as the kinematic arm does; the others are feedthrough, so
the chain adds no delay of its own.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from hjb_drake.systems.callbacks import weak_method


class TargetFault(LeafSystem):
    """A target stream that stops updating for a while, and/or jumps.

    From ``freeze_time`` for ``freeze_duration`` seconds the outputs hold the
    last pose and twist received before the freeze (the stream stopped:
    that is all a controller has); ``target_stamp`` holds the time of the
    last fresh sample (the current time while the stream is live). From
    ``jump_time`` on, ``jump`` (m, in W) is added to the target position.

    .. pydrake_system::

        name: TargetFault
        input_ports:
        - desired_pose
        - desired_twist
        output_ports:
        - desired_pose
        - desired_twist
        - target_stamp

    Ports:
        desired_pose (7), desired_twist (6): from the target source.
        desired_pose (7), desired_twist (6): what the controller receives.
        target_stamp (1): time of the last fresh target sample, s.

    Args:
        freeze_time: when the stream stops, s (None: never).
        freeze_duration: for how long, s.
        jump_time: when the position steps, s (None: never).
        jump: the step (3,), m.
    """

    __slots__ = ()

    def __init__(
        self,
        *,
        freeze_time: float | None = None,
        freeze_duration: float = 0.0,
        jump_time: float | None = None,
        jump=(0.0, 0.0, 0.0),
    ):
        super().__init__()
        self._freeze = (
            None
            if freeze_time is None
            else (float(freeze_time), float(freeze_time) + float(freeze_duration))
        )
        self._jump_time = None if jump_time is None else float(jump_time)
        self._jump = np.asarray(jump, dtype=float).reshape(3)
        self._pose_port = self.DeclareVectorInputPort("desired_pose", 7)
        self._twist_port = self.DeclareVectorInputPort("desired_twist", 6)
        self.DeclareVectorOutputPort(
            "desired_pose", BasicVector(7), weak_method(self._calc_pose)
        )
        self.DeclareVectorOutputPort(
            "desired_twist", BasicVector(6), weak_method(self._calc_twist)
        )
        self.DeclareVectorOutputPort(
            "target_stamp", BasicVector(1), weak_method(self._calc_stamp)
        )
        # The input at the freeze instant, kept by an event at that instant.
        self._held_index = self.DeclareDiscreteState(13)
        if self._freeze is not None:
            self.DeclarePeriodicUnrestrictedUpdateEvent(
                period_sec=1e6,
                offset_sec=self._freeze[0],
                update=weak_method(self._hold),
            )

    def stale(self, t: float) -> bool:
        """Whether the stream is frozen at time t."""
        return self._freeze is not None and self._freeze[0] <= t < self._freeze[1]

    def _hold(self, context, state) -> None:
        held = np.concatenate(
            [self._pose_port.Eval(context), self._twist_port.Eval(context)]
        )
        state.get_mutable_discrete_state(self._held_index).SetFromVector(held)

    def _current(self, context) -> np.ndarray:
        t = context.get_time()
        if self.stale(t) and t > self._freeze[0]:
            value = np.array(context.get_discrete_state(self._held_index).get_value())
        else:
            value = np.concatenate(
                [self._pose_port.Eval(context), self._twist_port.Eval(context)]
            )
        if self._jump_time is not None and t >= self._jump_time:
            value[:3] += self._jump
        return value

    def _calc_pose(self, context, output) -> None:
        output.SetFromVector(self._current(context)[:7])

    def _calc_twist(self, context, output) -> None:
        output.SetFromVector(self._current(context)[7:])

    def _calc_stamp(self, context, output) -> None:
        t = context.get_time()
        output.SetAtIndex(0, self._freeze[0] if self.stale(t) else t)


class StaleTargetGuard(LeafSystem):
    """Stops the arm when the target has gone stale, as MoveIt Servo does
    after its incoming-command timeout, and resumes when it is fresh again.

    It checks at every control instant t_k, as a servo checks its command
    stream at each tick: the command held over [t_k, t_k+1) passes through
    while ``t_k - target_stamp <= timeout`` and is zero otherwise;
    ``target_stale`` says which. (So the stop starts within one control
    period of the timeout.)

    .. pydrake_system::

        name: StaleTargetGuard
        input_ports:
        - velocity_command
        - target_stamp
        output_ports:
        - velocity_command
        - target_stale

    Ports:
        velocity_command (n): from the controller.
        target_stamp (1): time of the last fresh target sample, s.
        velocity_command (n): the command, or zero while stale.
        target_stale (1): 1 while the target was older than the timeout at
            the last control instant.

    Args:
        num_positions: n.
        timeout: the stale-target timeout, s.
        period: the control period, s.
    """

    __slots__ = ()

    def __init__(self, num_positions: int, timeout: float, period: float):
        super().__init__()
        self._n = int(num_positions)
        self._timeout = float(timeout)
        self._command_port = self.DeclareVectorInputPort("velocity_command", self._n)
        self._stamp_port = self.DeclareVectorInputPort("target_stamp", 1)
        self._stale_index = self.DeclareDiscreteState(1)
        # Unrestricted (see CommandJitter): reads the pre-update context.
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period_sec=float(period), offset_sec=0.0, update=weak_method(self._check)
        )
        self.DeclareVectorOutputPort(
            "velocity_command", BasicVector(self._n), weak_method(self._calc_command)
        )
        self.DeclareStateOutputPort("target_stale", self._stale_index)

    def _check(self, context, state) -> None:
        age = context.get_time() - self._stamp_port.Eval(context)[0]
        state.get_mutable_discrete_state().set_value(
            self._stale_index, [float(age > self._timeout)]
        )

    def _calc_command(self, context, output) -> None:
        if context.get_discrete_state(self._stale_index).GetAtIndex(0):
            output.SetFromVector(np.zeros(self._n))
        else:
            output.SetFromVector(self._command_port.Eval(context))


class CommandJitter(LeafSystem):
    """Controller timing jitter: each tick's command reaches the plant a
    random fraction of the period late, the previous one held meanwhile.

    At tick k the delay is ``δ_k = min(|σ z_k|, T)`` with z_k the standard
    normal sample on ``jitter_sample``; over the period the plant receives
    the time average ``(δ_k/T) u_{k-1} + (1 − δ_k/T) u_k``. For the kinematic
    plant (exact integration of a held command) this gives the positions
    at the control instants exactly; for the dynamic plant it is an
    approximation (the servo sees the average, not the step at δ_k).

    .. pydrake_system::

        name: CommandJitter
        input_ports:
        - velocity_command
        - jitter_sample
        output_ports:
        - velocity_command

    Ports:
        velocity_command (n): u_k from the controller (held over the period).
        jitter_sample (1): a standard normal sample per period.
        velocity_command (n): what the plant receives.

    Args:
        num_positions: n.
        period: the control period T, s.
        std: σ, s.
    """

    __slots__ = ()

    def __init__(self, num_positions: int, period: float, std: float):
        super().__init__()
        self._n = int(num_positions)
        self._period = float(period)
        self._std = float(std)
        self._command_port = self.DeclareVectorInputPort("velocity_command", self._n)
        self._sample_port = self.DeclareVectorInputPort("jitter_sample", 1)
        self._previous_index = self.DeclareDiscreteState(self._n)
        # Unrestricted, like the controller's and the kinematic arm's: all of
        # one instant read the same pre-update context, so this one sees the
        # controller's previous command u_{k-1}.
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period_sec=self._period, offset_sec=0.0, update=weak_method(self._remember)
        )
        self.DeclareVectorOutputPort(
            "velocity_command", BasicVector(self._n), weak_method(self._calc_command)
        )

    def _remember(self, context, state) -> None:
        # Before the controller's update at t_k its output is still u_{k-1}.
        state.get_mutable_discrete_state(self._previous_index).SetFromVector(
            self._command_port.Eval(context)
        )

    def _calc_command(self, context, output) -> None:
        late = min(abs(self._std * self._sample_port.Eval(context)[0]), self._period)
        alpha = late / self._period
        previous = context.get_discrete_state(self._previous_index).get_value()
        output.SetFromVector(
            alpha * previous + (1.0 - alpha) * self._command_port.Eval(context)
        )


class CommandDropout(LeafSystem):
    """Lost commands: with probability p a tick's command never reaches the
    plant, which keeps the last command it received (``hold``, as a UR
    controller keeps executing the last ``speedj``) or gets zero.

    .. pydrake_system::

        name: CommandDropout
        input_ports:
        - velocity_command
        - dropout_sample
        output_ports:
        - velocity_command
        - dropped

    Ports:
        velocity_command (n): u_k from the controller.
        dropout_sample (1): a uniform [0, 1) sample per period; the tick's
            command is lost when it is below p.
        velocity_command (n): what the plant receives.
        dropped (1): 1 for a lost tick.

    Args:
        num_positions: n.
        period: the control period, s.
        probability: p.
        hold: keep the last received command (True) or send zero.
    """

    __slots__ = ()

    def __init__(
        self, num_positions: int, period: float, probability: float, hold: bool = True
    ):
        super().__init__()
        self._n = int(num_positions)
        self._probability = float(probability)
        self._hold = bool(hold)
        self._command_port = self.DeclareVectorInputPort("velocity_command", self._n)
        self._sample_port = self.DeclareVectorInputPort("dropout_sample", 1)
        self._last_index = self.DeclareDiscreteState(self._n)
        # Unrestricted (see CommandJitter): reads the pre-update context.
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period_sec=float(period), offset_sec=0.0, update=weak_method(self._remember)
        )
        self.DeclareVectorOutputPort(
            "velocity_command", BasicVector(self._n), weak_method(self._calc_command)
        )
        self.DeclareVectorOutputPort(
            "dropped", BasicVector(1), weak_method(self._calc_dropped)
        )

    def _dropped(self, context) -> bool:
        return self._sample_port.Eval(context)[0] < self._probability

    def _remember(self, context, state) -> None:
        # What the plant received over the period that just ended.
        state.get_mutable_discrete_state(self._last_index).SetFromVector(
            self._received(context)
        )

    def _received(self, context) -> np.ndarray:
        if not self._dropped(context):
            return np.array(self._command_port.Eval(context))
        if self._hold:
            return np.array(context.get_discrete_state(self._last_index).get_value())
        return np.zeros(self._n)

    def _calc_command(self, context, output) -> None:
        output.SetFromVector(self._received(context))

    def _calc_dropped(self, context, output) -> None:
        output.SetAtIndex(0, float(self._dropped(context)))


class CommandLatency(LeafSystem):
    """Command latency of k control periods: the plant receives over
    [t_j, t_{j+1}) the command the controller computed at t_{j-k}
    (zero before any).

    (Drake's ``DiscreteTimeDelay`` is a discrete update, which runs after
    the controller's unrestricted update of the same instant and so would
    delay by k - 1 periods; this one is unrestricted, like the controller.)

    .. pydrake_system::

        name: CommandLatency
        input_ports:
        - velocity_command
        output_ports:
        - velocity_command

    Args:
        num_positions: n.
        period: the control period, s.
        steps: k >= 1.
    """

    __slots__ = ()

    def __init__(self, num_positions: int, period: float, steps: int):
        super().__init__()
        self._n = int(num_positions)
        self._steps = int(steps)
        if self._steps < 1:
            raise ValueError(f"steps must be >= 1, got {steps}")
        self._command_port = self.DeclareVectorInputPort("velocity_command", self._n)
        self._buffer_index = self.DeclareDiscreteState(self._steps * self._n)
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period_sec=float(period), offset_sec=0.0, update=weak_method(self._push)
        )
        self.DeclareVectorOutputPort(
            "velocity_command",
            BasicVector(self._n),
            weak_method(self._calc_command),
            prerequisites_of_calc={self.xd_ticket()},
        )

    def _push(self, context, state) -> None:
        # The pre-update input is the command held over the period that ended.
        buffer = context.get_discrete_state(self._buffer_index).get_value()
        shifted = np.concatenate([buffer[self._n :], self._command_port.Eval(context)])
        state.get_mutable_discrete_state(self._buffer_index).SetFromVector(shifted)

    def _calc_command(self, context, output) -> None:
        buffer = context.get_discrete_state(self._buffer_index).get_value()
        output.SetFromVector(buffer[: self._n])
