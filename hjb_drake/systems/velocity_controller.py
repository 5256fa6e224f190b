"""The shape every joint-velocity controller in hjb_drake shares.

``JointVelocityController`` declares the ports, the fixed-rate zero-order hold
and the guards once; a controller (the HJB law or a baseline) supplies only
``compute``: the command for one tick from the measured state and the target,
and the memory it carries to the next tick (a plan, critic weights, ...).

The memory lives in the context (an abstract state), never in the system, so
one diagram can run many episodes, one context each.
"""

from __future__ import annotations

import functools
import math
import time
from typing import Any, NamedTuple

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from hjb_drake.control import laws
from hjb_drake.control.command_stage import (
    MAX_PREDICTED_PERIODS,
    CommandLimits,
    limit_command,
)
from hjb_drake.control.hjb_kernel import pose_jacobian_and_error
from hjb_drake.control.latency import update_latency_estimate
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.systems.callbacks import weak_method
from hjb_drake.task_space import advance_pose, pose_error

# The controller's scalar diagnostics, one output port each, held together
# in the order of the ``diagnostics`` port (which the loops log).
DIAGNOSTICS = (
    "value",
    "hjb_residual",
    "saturated",
    "fault",
    "compute_time",
    "command_limited",
)


class ControllerInput(NamedTuple):
    """What a controller sees at one tick (a named tuple: it is built at
    every tick, and a tuple is the cheapest immutable record to build)."""

    # Time of the tick, s.
    t: float
    # Measured joint positions and velocities (n,).
    q: np.ndarray
    v: np.ndarray
    # End-effector pose X (7,) and Jacobian J_WE (6, n) at q.
    X: np.ndarray
    J: np.ndarray
    # Target pose X_r (7, unit quaternion) and twist Ẋ_r = [v ; ω] (6,).
    X_r: np.ndarray
    twist: np.ndarray
    # Pose error e = X ⊖ X_r (6,).
    e: np.ndarray
    # The paper's collision cost C_o from the observer.
    collision_cost: float


class ControllerOutput(NamedTuple):
    """What a controller returns for one tick."""

    # The joint-velocity command before the common saturation (n,).
    velocity: np.ndarray
    # The memory to carry to the next tick (None when it carries none).
    memory: Any = None
    # The controller's value / Lyapunov function at this tick.
    value: float = float("nan")
    # Its HJB residual, where it has one (NaN otherwise).
    residual: float = float("nan")
    # Whether the controller already scaled `velocity` to the limits itself.
    saturated: bool = False


class JointVelocityController(LeafSystem):
    """Base of the controllers: ports, a zero-order hold at ``period``, the
    non-finite-input guard, the velocity saturation and the command stage.

    Every ``period`` seconds it reads its inputs, calls ``compute`` and holds
    the result; every output is discrete state (or, for the six scalar
    diagnostics, a slice of it), so there is no direct feedthrough and no
    algebraic loop.

    With a command stage (``set_command_stage``, before the system joins a
    diagram) the command then goes through
    ``hjb_drake.control.command_stage.limit_command`` in the same update
    (no second Python call per tick): acceleration-limited, within the
    velocity limits, braking before the position limits (both the measured
    joints' and the commanded positions', the integral of the commands sent,
    which a servo tracks ahead of the measurement); a fault, a stale
    target (``target_stamp`` older than the timeout) or a stop request
    (``request_stop``) ramp the arm to rest at the acceleration limit, and
    it ramps back when they clear. Without one the command is the
    saturated law's, and a fault gives zero at once.

    Ports:
        estimated_state (2n): [q ; v] of the arm.
        desired_pose (7): X_r = [p ; q_wxyz] in W; the quaternion is
            normalized; a zero or non-finite one is a fault.
        desired_twist (6): Ẋ_r = [v ; ω] in W; zero when unconnected.
        collision_cost (1): C_o; zero when unconnected.
        target_stamp (1): time of the last fresh target sample, s; read
            only with a command stage and a target timeout (unconnected:
            the target is always fresh).
        velocity_command (n): the joint-velocity command sent, rad/s
            (saturated; through the command stage when there is one).
        pose_error (6): e = X ⊖ X_r at the last update.
        value (1): the controller's value function at the last update.
        hjb_residual (1): its HJB residual (NaN for non-HJB controllers).
        saturated (1): 1 when the command was scaled to the limits.
        fault (1): 1 when an input (or the computed command) was non-finite;
            the command is then zero.
        compute_time (1): wall-clock seconds ``compute`` took at the last
            update (a measurement, not part of the dynamics).
        command_limited (1): 1 when the command stage changed the command
            (always 0 without a stage).
        diagnostics (6): the six above, from value to command_limited, in
            the order of ``DIAGNOSTICS`` (one port to log them by).
        target_stale (1): 1 when the stage was stopping the arm for a
            stale target (always 0 without a stage or a timeout).
        protective_stop (1): 1 when the stage was stopping the arm because
            a measured joint was farther than the stage's following-error
            limit from its commanded position (always 0 without one).

    Args:
        kinematics: pose and Jacobian of the end effector.
        period: control period, s.
        velocity_limits: joint-velocity limits (n,), the plant's by default.
        initial_memory: the memory ``compute`` gets at the first tick.

    A subclass whose ``compute`` never returns memory sets
    ``carries_memory = False``: its context then holds no abstract state
    (which the simulator would copy at every tick).
    """

    __slots__ = ()

    # Whether `compute` carries memory from tick to tick.
    carries_memory = True
    # Whether `compute` never changes a memory in place (it returns new
    # values, as NamedTuples and frozen dataclasses do): the context then
    # shares it where Drake would copy it. (Drake clones a Python abstract
    # state with copy.deepcopy whenever it copies the state: twice a tick
    # for the unrestricted update; a deep memory made that 40 % of an
    # hjb_reach episode.)
    memory_is_immutable = False
    # Whether `compute` already scales its command to `velocity_limits`
    # (and says so in ``ControllerOutput.saturated``): the common
    # saturation is then not repeated.
    saturates_itself = False
    # Whether the tick's pose, Jacobian and pose error come from the arm's
    # compiled chain (``hjb_kernel.pose_jacobian_and_error``: the same
    # numbers as Drake's to rounding, in one call; Drake's where the chain
    # is not one the kernel takes). The baselines keep Drake's queries, so
    # that their episodes stay the reference set's to the last digit.
    compiled_kinematics = False

    def __init__(
        self,
        kinematics: ArmKinematics,
        *,
        period: float = laws.DEFAULT_CONTROL_PERIOD,
        velocity_limits=None,
        initial_memory: Any = None,
    ):
        super().__init__()
        n = kinematics.num_positions
        self._kinematics = kinematics
        self._n = n
        self._period = float(period)
        self._velocity_limits = np.asarray(
            kinematics.velocity_limits()
            if velocity_limits is None
            else velocity_limits,
            dtype=float,
        ).reshape(n)
        self._kinematics_chain = None
        if self.compiled_kinematics:
            try:
                self._kinematics_chain = kinematics.serial_chain()
            except ValueError:
                pass

        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._pose_port = self.DeclareVectorInputPort("desired_pose", 7)
        self._twist_port = self.DeclareVectorInputPort("desired_twist", 6)
        self._cost_port = self.DeclareVectorInputPort("collision_cost", 1)
        self._stamp_port = self.DeclareVectorInputPort("target_stamp", 1)

        self._u_index = self.DeclareDiscreteState(n)
        self._e_index = self.DeclareDiscreteState(6)
        # The scalar diagnostics of every tick, in the order of DIAGNOSTICS
        # (one state group, one write and one logger a tick, not six).
        self._diagnostics_index = self.DeclareDiscreteState(len(DIAGNOSTICS))
        # The command stage's: the stale flag, the acceleration of the
        # command sent (the jerk limit's memory) and a stop request.
        self._stale_index = self.DeclareDiscreteState(1)
        self._acceleration_index = self.DeclareDiscreteState(n)
        self._stop_index = self.DeclareDiscreteState(1)
        # The commanded positions, the integral of the commands sent (NaN
        # until the first tick sets them to the measured positions): the
        # servo's reference, which the position braking keeps inside the
        # limits as well as the measured joints.
        self._reference_index = self.DeclareDiscreteState(np.full(n, np.nan))
        # 1 while the protective stop (a following-error limit) was stopping
        # the arm.
        self._off_track_index = self.DeclareDiscreteState(1)
        # The last commands sent, oldest first (the latency predictor's).
        self._sent_index = self.DeclareDiscreteState(MAX_PREDICTED_PERIODS * n)
        # The latency estimate: [periods, mismatch of each candidate], and
        # the positions measured at the previous tick.
        self._latency_index = self.DeclareDiscreteState(MAX_PREDICTED_PERIODS + 1)
        self._previous_q_index = self.DeclareDiscreteState(n)
        # The target twist at the previous tick (the predictor's estimate of
        # the target's acceleration).
        self._previous_twist_index = self.DeclareDiscreteState(6)
        self._stage: CommandLimits | None = None
        self._target_timeout: float | None = None
        # The latency predicted across: a fixed number of periods, or None
        # (estimated); 0: no prediction.
        self._latency_periods: int | None = 0
        # The memory is held boxed (a 1-tuple, or a _SharedMemory):
        # pydrake's nanobind bindings (drake >= 1.58) refuse None as a
        # Value[object], and a controller without memory carries None.
        self._memory_index = None
        if self.carries_memory:
            self._memory_index = self.DeclareAbstractState(
                AbstractValue.Make(self._boxed(initial_memory))
            )
        # An unrestricted update, also without memory: the Simulator handles
        # those before the discrete updates of the same instant, so a
        # discrete plant steps from t_k with the command computed at t_k,
        # and every controller sees the noise sample of the measurement
        # source (itself updated as an unrestricted update) alike. (A
        # discrete update is about 5 µs a tick cheaper, and changes the
        # dynamic plant's and the noisy runs' numbers: measured with
        # `benchmarks/reproduce.py check`.)
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period_sec=self._period, offset_sec=0.0, update=weak_method(self._update)
        )
        self.DeclareStateOutputPort("velocity_command", self._u_index)
        self.DeclareStateOutputPort("pose_error", self._e_index)
        self.DeclareStateOutputPort("diagnostics", self._diagnostics_index)
        ticket = {self.discrete_state_ticket(self._diagnostics_index)}
        for column, name in enumerate(DIAGNOSTICS):
            self.DeclareVectorOutputPort(
                name,
                1,
                functools.partial(weak_method(self._calc_diagnostic), column=column),
                prerequisites_of_calc=ticket,
            )
        self.DeclareStateOutputPort("target_stale", self._stale_index)
        self.DeclareStateOutputPort("protective_stop", self._off_track_index)

    @property
    def period(self) -> float:
        return self._period

    @property
    def kinematics(self) -> ArmKinematics:
        return self._kinematics

    @property
    def velocity_limits(self) -> np.ndarray:
        return self._velocity_limits.copy()

    @property
    def command_stage(self) -> CommandLimits | None:
        """The command stage's limits (None: no stage)."""
        return self._stage

    def set_command_stage(
        self,
        limits: CommandLimits | None,
        *,
        target_timeout: float | None = None,
        latency_periods: int | None = 0,
    ) -> None:
        """Puts the command stage with `limits` on this controller's output
        (None: none); with a `target_timeout`, s, it also stops the arm (a
        ramp) while ``target_stamp`` is older than that. Call it before the
        system is added to a diagram (``hjb_drake.sim.loop`` does).

        With `latency_periods` k > 0 the controller computes on the state
        predicted for when its command acts, k periods on: the measured
        positions plus T times the last k commands sent (still on their
        way), the target advanced k T along its twist. The law and the
        position braking then see where the arm will be (a Smith-style
        predictor of a known command latency). With `latency_periods` None
        the latency is estimated at every tick from the measured joint
        velocities and the commands sent
        (``hjb_drake.control.latency.update_latency_estimate``)."""
        if latency_periods is not None and not (
            0 <= latency_periods <= MAX_PREDICTED_PERIODS - 1
        ):
            raise ValueError(
                f"latency_periods must be in [0, {MAX_PREDICTED_PERIODS - 1}] "
                f"or None, got {latency_periods}"
            )
        if limits is None and latency_periods != 0:
            raise ValueError("latency_periods needs a command stage")
        self._latency_periods = (
            None if latency_periods is None else int(latency_periods)
        )
        if limits is not None and limits.velocity.shape != (self._n,):
            raise ValueError(
                f"command stage for {limits.velocity.size} joints on a "
                f"{self._n}-joint controller"
            )
        if limits is not None and limits.period != self._period:
            raise ValueError(
                f"command stage period {limits.period} s is not the "
                f"controller's {self._period} s"
            )
        self._stage = limits
        self._target_timeout = None if target_timeout is None else float(target_timeout)

    def request_stop(self, context, stop: bool = True) -> None:
        """Asks the command stage in this system's `context` to bring the
        arm to rest from the next tick on (a ramp at the acceleration
        limit), or to resume (`stop` False). Ctrl-C does this
        (``hjb_drake.sim.run.simulate``)."""
        if self._stage is None:
            raise RuntimeError("request_stop needs a command stage")
        context.SetDiscreteState(self._stop_index, [float(stop)])

    def latency_estimate(self, context) -> int | None:
        """The command latency the controller predicts across in `context`,
        periods (its estimate when it estimates one)."""
        if self._latency_periods is None:
            return int(context.get_discrete_state(self._latency_index).GetAtIndex(0))
        return self._latency_periods

    def commanded_positions(self, context) -> np.ndarray | None:
        """The commanded positions in `context`: the measured positions at
        the first tick plus T times every command sent since (what the
        position braking keeps inside the limits with the measurement);
        None without a stage or before the first tick."""
        if self._stage is None:
            return None
        reference = context.get_discrete_state(self._reference_index).get_value()
        return reference.copy() if np.isfinite(reference).all() else None

    def stopping_time(self, context) -> float:
        """How long a stop from the command held in `context` takes, s
        (zero without a stage: the command is zeroed at once)."""
        if self._stage is None:
            return 0.0
        u = context.get_discrete_state(self._u_index).get_value()
        return self._stage.stopping_time(u)

    def memory(self, context) -> Any:
        """The memory held in this system's `context` (use
        ``GetMyContextFromRoot`` on a diagram context); None for a
        controller that carries none."""
        if self._memory_index is None:
            return None
        (memory,) = context.get_abstract_state(self._memory_index).get_value()
        return memory

    def _boxed(self, memory):
        return _SharedMemory(memory) if self.memory_is_immutable else (memory,)

    def status_text(self, context) -> str | None:
        """One line on the controller's own state in `context` for a run's
        summary (a law with modes says which it ended in); None when there
        is nothing to say."""
        return None

    def compute(self, step: ControllerInput, memory: Any) -> ControllerOutput:
        """The controller's law for one tick (subclasses implement it)."""
        raise NotImplementedError

    def _calc_diagnostic(self, context, output, column: int) -> None:
        diagnostics = context.get_discrete_state(self._diagnostics_index)
        output.SetAtIndex(0, diagnostics.GetAtIndex(column))

    def _update(self, context, state) -> None:
        # (The hot path of every simulation: one call per control period.
        # Few, whole-array numpy calls; scalars in plain floats.)
        n = self._n
        x = self._state_port.Eval(context)
        X_r = self._pose_port.Eval(context)
        cost = (
            float(self._cost_port.Eval(context)[0])
            if self._cost_port.HasValue(context)
            else 0.0
        )
        # A sum is finite exactly when every term is (NaN and ±inf propagate;
        # Python's sum of a list: a third of numpy's per-call cost here).
        total = sum(x.tolist()) + sum(X_r.tolist()) + cost
        if self._twist_port.HasValue(context):
            twist = self._twist_port.Eval(context)
            total += sum(twist.tolist())
        else:
            twist = _ZERO_TWIST
        discrete = state.get_mutable_discrete_state()
        quaternion = X_r[3:]
        quaternion_norm = math.sqrt(float(quaternion @ quaternion))
        if not (math.isfinite(total) and quaternion_norm > 1e-9):
            u, limited = self._fault_command(context, discrete)
            self._write(discrete, u, _zeros(6), (0.0, 0.0, 0.0, 1.0, 0.0, limited))
            return
        if quaternion_norm != 1.0:
            X_r[3:] = quaternion / quaternion_norm
        q = x[:n]
        if self._latency_periods != 0:
            # The law acts on the prediction; the error reported is the
            # measured one.
            measured_error = pose_error(self._kinematics.pose(q), X_r)
            q, X_r, twist = self._predicted(context, discrete, q, X_r, twist)
        if self._kinematics_chain is not None:
            X, J, e = self._chain_pose_and_error(q, X_r)
        else:
            X, J = self._kinematics.pose_and_jacobian(q)
            e = pose_error(X, X_r)
        step = ControllerInput(context.get_time(), q, x[n:], X, J, X_r, twist, e, cost)
        if self._latency_periods != 0:
            e = measured_error
        start = time.perf_counter()
        result = self.compute(step, self.memory(context))
        elapsed = time.perf_counter() - start
        u = np.asarray(result.velocity, dtype=float).reshape(n)
        if not math.isfinite(sum(u.tolist())):
            u, limited = self._fault_command(context, discrete)
            self._write(discrete, u, e, (0.0, 0.0, 0.0, 1.0, elapsed, limited))
            return
        scale = 1.0
        if not self.saturates_itself:
            u, scale = laws.saturate_velocity(u, self._velocity_limits)
        limited = 0.0
        if self._stage is not None:
            u, limited = self._limit(context, discrete, u, q)
        if self._memory_index is not None:
            state.get_mutable_abstract_state(self._memory_index).set_value(
                self._boxed(result.memory)
            )
        self._write(
            discrete,
            u,
            e,
            (
                result.value,
                result.residual,
                float(scale < 1.0 or result.saturated),
                0.0,
                elapsed,
                limited,
            ),
        )

    def _chain_pose_and_error(self, q, X_r):
        chain = self._kinematics_chain
        X = np.empty(7)
        J = np.zeros((6, self._n))
        e = np.empty(6)
        pose_jacobian_and_error(
            q, X_r, chain.fixed, chain.axes, chain.velocity, chain.X_CE, X, J, e
        )
        return X, J, e

    def _predicted(self, context, discrete, q, X_r, twist):
        """The positions, the target and its twist the latency's ticks on
        (the latency fixed, or estimated from how far the arm moved over
        the last period: the servo's lag shows in the positions, not in the
        velocities). The target moves on with its twist and the twist's
        change over the last period (second order: a circle's turn is
        followed, not only its tangent)."""
        n = self._n
        sent = context.get_discrete_state(self._sent_index).get_value()
        first_tick = context.get_time() < 0.5 * self._period
        twist_rate = None
        if twist is not _ZERO_TWIST:
            previous_twist = context.get_discrete_state(
                self._previous_twist_index
            ).get_value()
            discrete.set_value(self._previous_twist_index, twist)
            if not first_tick:
                twist_rate = (twist - previous_twist) / self._period
        k = self._latency_periods
        if k is None:
            held = context.get_discrete_state(self._latency_index).get_value()
            previous_q = context.get_discrete_state(self._previous_q_index).get_value()
            discrete.set_value(self._previous_q_index, q)
            moved = (q - previous_q) / self._period
            if first_tick:
                moved = np.zeros(n)  # (no previous tick)
            estimate = update_latency_estimate(
                sent.reshape(MAX_PREDICTED_PERIODS, n), moved, held[1:], int(held[0])
            )
            discrete.set_value(
                self._latency_index,
                np.concatenate([[estimate.periods], estimate.mismatch]),
            )
            k = estimate.fractional
            if k <= 0.0:
                return q, X_r, twist
        whole = int(k)
        pending = sent[len(sent) - whole * n :].reshape(whole, n).sum(axis=0)
        if k > whole:
            # The fraction of the oldest command still on its way.
            start = len(sent) - (whole + 1) * n
            pending = pending + (k - whole) * sent[start : start + n]
        q = q + self._period * pending
        if twist is not _ZERO_TWIST:
            ahead = k * self._period
            if twist_rate is None:
                X_r = advance_pose(X_r, twist, ahead)
            else:
                # Over the latency the twist is on average its value half
                # way.
                X_r = advance_pose(X_r, twist + 0.5 * ahead * twist_rate, ahead)
                twist = twist + ahead * twist_rate
        return q, X_r, twist

    def _limit(self, context, discrete, u, q) -> tuple[np.ndarray, float]:
        """The command stage on the law's command `u` at positions `q`: the
        command sent, and 1.0 when the stage changed it (else 0.0)."""
        stop = bool(context.get_discrete_state(self._stop_index).GetAtIndex(0))
        if self._target_timeout is not None and self._stamp_port.HasValue(context):
            age = context.get_time() - float(self._stamp_port.Eval(context)[0])
            stale = age > self._target_timeout
            discrete.set_value(self._stale_index, _scalar(float(stale)))
            stop = stop or stale
        return self._send(context, discrete, u, q, stop)

    def _fault_command(self, context, discrete) -> tuple[np.ndarray, float]:
        """The command at a fault, and whether the stage changed it: the
        command stage ramping the arm to rest (the measurement is not
        used), or zero at once without a stage."""
        if self._stage is None:
            return _zeros(self._n), 0.0
        return self._send(context, discrete, _zeros(self._n), None, True)

    def _send(self, context, discrete, u, q, stop) -> tuple[np.ndarray, float]:
        reference = context.get_discrete_state(self._reference_index).get_value()
        if not math.isfinite(sum(reference.tolist())):
            # The first tick (or one after a fault at the first): the arm
            # starts where it is measured.
            reference = None if q is None else q
        sent = limit_command(
            u,
            context.get_discrete_state(self._u_index).get_value(),
            self._stage,
            q=q,
            reference=reference,
            previous_acceleration=(
                context.get_discrete_state(self._acceleration_index).get_value()
                if self._stage.jerk is not None
                else None
            ),
            stop=stop,
        )
        if sent.acceleration is not None:
            discrete.set_value(self._acceleration_index, sent.acceleration)
        if self._stage.following_error is not None:
            discrete.set_value(self._off_track_index, _scalar(float(sent.off_track)))
        if reference is not None:
            discrete.set_value(
                self._reference_index, reference + self._period * sent.velocity
            )
        if self._latency_periods != 0:
            history = context.get_discrete_state(self._sent_index).get_value()
            discrete.set_value(
                self._sent_index, np.concatenate([history[self._n :], sent.velocity])
            )
        return sent.velocity, float(sent.limited)

    def _write(self, discrete, u, e, diagnostics) -> None:
        """Holds the command `u`, the pose error `e` and the `diagnostics`
        (in the order of DIAGNOSTICS) until the next tick."""
        discrete.set_value(self._u_index, u)
        discrete.set_value(self._e_index, e)
        discrete.set_value(self._diagnostics_index, np.array(diagnostics))


class _SharedMemory(tuple):
    """A memory in a 1-tuple that copies (deep or not) as itself: for a
    memory never changed in place, sharing it is copying it."""

    __slots__ = ()

    def __new__(cls, memory):
        return super().__new__(cls, (memory,))

    def __copy__(self):
        return self

    def __deepcopy__(self, memo):
        return self


_ZERO_TWIST = np.zeros(6)
_ZERO_TWIST.setflags(write=False)


def _zeros(size: int) -> np.ndarray:
    return np.zeros(size)


def _scalar(value: float) -> np.ndarray:
    return np.array((value,))
