"""The command stage between every controller and the arm, as a pure function.

What a real UR10 under ``speedj`` needs and a simulated velocity loop forgives:
the command reaches a new speed at a bounded acceleration, never exceeds the
joint-velocity limits, and never drives a joint past its position limit.
``limit_command`` maps the controller's command for one tick to the command
sent, from the previous one:

1. the velocity limit (the whole vector scaled, direction kept);
2. position-limit braking: toward a limit at distance d a joint may move at
   most ``brake_speed(d, a, T)``, the speed from which decelerating at a
   every period stops it by the limit (the sampled, exact form of
   sqrt(2 a d); MoveIt Servo halts motion toward a joint limit inside its
   margin in the same spirit);
3. the acceleration limit: the change from the previous command is scaled
   as a whole so that no joint changes by more than a_i T (URScript's
   ``speedj(qd, a)``: a is the acceleration of the leading axis, the others
   follow in proportion);
4. optionally a jerk limit, per joint, that yields to 1-3;
5. a last per-joint projection onto [u_prev - a T, u_prev + a T] and the
   braking bounds, so 1-3 hold exactly whatever 4 did.

Guarantees (property-tested in tests/test_guarantees.py): |u_i| <= v_i and
|u_i - u_prev_i| <= a_i T always; and when the previous command obeyed the
braking bound of the position it started from, a joint integrated exactly
(q_{k+1} = q_k + T u_k) never passes its limit: the bound is recursively
feasible (from speed u at distance d with u <= brake_speed(d), the next
distance d - T u still allows u - a T, and from below a T a stop). The
commanded positions (`reference`, the integral of the commands sent) are
such a joint whatever the plant: a servo tracking them (the dynamic plant,
a UR10 under ``speedj``) is given a reference that comes to rest by the
limit, never one cut off there at speed, which is what drove the measured
joint past it when the braking saw only the lagging measurement. A stop
(``stop=True``: a stale target, a fault, Ctrl-C) is the same stage with a
zero target: a ramp at the acceleration limit, never a step, and so is the
resume. So is the optional protective stop (``following_error``): while a
measured joint is farther than that from its commanded position, which only
a contact holding or pushing the arm does, the arm is brought to rest (a
command cannot keep a pushed joint inside its limits; stopping it from
driving on against the contact does, measured on the dynamic plant).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

# The default acceleration limit, rad/s² (per joint; of the leading axis,
# as speedj's a). URScript's speedj(qd, a, t) has no default for a: it is a
# required argument (the URScript manual's example is speedj([0.2, 0.3, 0.1,
# 0.05, 0, 0], 0.5, 0.5); ur_rtde's RTDEControlInterface::speedJ defaults
# it to 0.5). The only joint acceleration URScript does default is movej's,
# a = 1.4 rad/s² (movej(q, a=1.4, v=1.05, t=0, r=0)): the value here. With
# 0.5 the paper's tracking circle (1.5 rad/s, r = 0.2 m) needs more
# acceleration than it allows and is lost, and regulation takes longer than
# the packaged 5 s (measured: README, "Running on a real UR10").
DEFAULT_ACCELERATION = 1.4
# The longest command latency a controller predicts across, control periods.
MAX_PREDICTED_PERIODS = 8


@dataclass(frozen=True)
class CommandLimits:
    """The stage's limits, resolved to arrays of one arm (n joints).

    Attributes:
        velocity: |u_i| <= velocity_i, rad/s (n,).
        acceleration: |u_i - u_prev_i| <= acceleration_i T, rad/s² (n,).
        lower, upper: the joint-position limits the braking keeps, rad (n,).
        period: T, the control period, s.
        jerk: the optional jerk limit, rad/s³ (n,), or None.
        following_error: the protective stop's limit, rad, or None (none):
            while any measured joint is farther than this from its commanded
            position (a contact holding or pushing the arm), the stage
            stops the arm as for ``stop``.
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    period: float
    jerk: np.ndarray | None = None
    following_error: float | None = None

    def __post_init__(self):
        # Derived once (the stage runs at every tick): reciprocals, the
        # centre and half range of the position limits, and the terms of
        # the quadratic bound S(u) <= u (u + aT) / (2a) + aT² / 8 on the
        # stopping distance (see `stopping_distance`), which tells cheaply
        # where the braking cannot bind.
        step = self.acceleration * self.period
        derived = {
            "_inverse_velocity": 1.0 / self.velocity,
            "_step": step,
            "_inverse_step": 1.0 / step,
            "_centre": 0.5 * (self.lower + self.upper),
            "_half_range": 0.5 * (self.upper - self.lower),
            "_inverse_twice_acceleration": 0.5 / self.acceleration,
            "_stop_slack": step * self.period / 8.0,
        }
        for name, value in derived.items():
            object.__setattr__(self, name, value)

    def stopping_time(self, u) -> float:
        """How long a stop from command `u` takes at the acceleration limit,
        s (a whole number of periods)."""
        ticks = np.abs(np.asarray(u, dtype=float)) / (self.acceleration * self.period)
        return float(np.ceil(ticks.max(initial=0.0))) * self.period


class StageOutput(NamedTuple):
    """What the stage sends for one tick."""

    # The command sent, rad/s (n,).
    velocity: np.ndarray
    # Whether the stage changed the command it was given.
    limited: bool
    # Its acceleration (u - u_prev) / T, rad/s² (n,), the jerk limit's
    # memory: computed only with a jerk limit (None otherwise).
    acceleration: np.ndarray | None = None
    # Whether the protective stop was stopping the arm (a measured joint
    # farther than the following-error limit from its commanded position).
    off_track: bool = False


def brake_speed(distance, rate, period):
    """The largest speed from which decelerating by ``rate * period`` every
    period (each speed held over a period, never reversing) stops within
    `distance`; about sqrt(2 rate distance) for a short period.

    From u = (M + r) aT (M whole, 0 <= r < 1) the stop takes the speeds
    u, u - aT, ..., u - M aT: a distance ``S(u) = T ((M + 1) u - aT M (M + 1)
    / 2)``, piecewise linear in u, equal to ``u (u + aT) / (2a)`` at the
    whole multiples of aT and above it between them. This returns the exact
    inverse of S (so the guarantee holds to the last step: from S(u) <= d,
    the next distance d - T u >= S(u - aT), and below aT it is >= 0).

    The same bound serves the position (speed toward a limit, rate the
    acceleration) and the jerk limit (acceleration toward a target speed,
    rate the jerk). Element-wise; `distance` is clipped at 0."""
    distance = np.maximum(distance, 0.0)
    step = rate * period
    # The whole multiple of aT at or below the quadratic's root.
    whole = np.floor(0.5 * (np.sqrt(step * step + 8.0 * rate * distance) - step) / step)
    return (distance / period + 0.5 * step * whole * (whole + 1.0)) / (whole + 1.0)


def stopping_distance(speed, rate, period):
    """The distance a stop from `speed` takes, decelerating by ``rate *
    period`` every period and never reversing: ``S(u)`` of `brake_speed`,
    whose inverse it is. Element-wise."""
    speed = np.maximum(speed, 0.0)
    step = rate * period
    whole = np.floor(speed / step)
    return period * ((whole + 1.0) * speed - 0.5 * step * whole * (whole + 1.0))


def limit_command(
    u,
    previous_velocity,
    limits: CommandLimits,
    *,
    q=None,
    reference=None,
    previous_acceleration=None,
    stop: bool = False,
) -> StageOutput:
    """The command sent for one tick (see the module docstring).

    Args:
        u: the controller's command (n,), rad/s.
        previous_velocity: the command sent at the previous tick (n,),
            within the velocity limits.
        limits: the stage's limits.
        q: the joint positions the command starts from (n,), or None (a
            non-finite measurement: braking on `reference` alone, or none).
        reference: the commanded positions (n,), the integral of the
            commands sent (what a servo tracking ``speedj`` follows, ahead
            of the measured `q` while the arm moves), or None. With both,
            each joint brakes on whichever of the two is nearer the limit
            it moves toward, so neither the servo's reference nor the
            measured joint is driven past it.
        previous_acceleration: the previous tick's acceleration (n,), for
            the jerk limit (zero when None).
        stop: bring the arm to rest (the target is zero).

    Returns:
        The command, whether the stage changed `u`, (with a jerk limit) its
        acceleration, and whether the protective stop was on.
    """
    # (The hot path: one call per control tick. Whole-array numpy calls,
    # and the per-joint bounds only where they can bind.)
    u = np.asarray(u, dtype=float)
    u_prev = np.asarray(previous_velocity, dtype=float)
    limited = False
    off_track = False
    if (
        limits.following_error is not None
        and q is not None
        and reference is not None
        and float(np.max(np.abs(np.subtract(q, reference)))) > limits.following_error
    ):
        # The protective stop: the arm is not where it was commanded to be
        # (the UR10 stops on a collision; a contact is what holds or pushes
        # a servo's joint this far off its reference).
        off_track = True
        stop = True
    if stop:
        limited = bool(u.any())
        target = np.zeros_like(u)
    else:
        target = u
    # 1. The velocity limit, direction kept.
    peak = float((np.abs(target) * limits._inverse_velocity).max())
    if peak > 1.0:
        target = target / peak
        limited = True
    # 2. The braking bounds of the position limits, where they can bind:
    # the command is between u_prev and the target, so no faster than w;
    # the bound is above w wherever the distance to the nearer limit is at
    # least the stopping distance from w.
    bounds = None
    if q is None:
        q = reference
        reference = None
    if q is not None:
        if reference is None:
            q_low = q_high = np.asarray(q, dtype=float)
            distance = limits._half_range - np.abs(q_low - limits._centre)
        else:
            q_low = np.minimum(q, reference)
            q_high = np.maximum(q, reference)
            distance = np.minimum(q_low - limits.lower, limits.upper - q_high)
        w = np.maximum(np.abs(target), np.abs(u_prev))
        stop_distance = (
            w * (w + limits._step) * limits._inverse_twice_acceleration
            + limits._stop_slack
        )
        if not (distance >= stop_distance).all():
            bounds = _braking_bounds(q_low, q_high, limits)
            braked = np.clip(target, *bounds)
            limited = limited or not np.array_equal(braked, target)
            target = braked
    # 3. The acceleration limit, the change scaled as a whole.
    change = target - u_prev
    ratio = float((np.abs(change) * limits._inverse_step).max())
    if ratio > 1.0:
        command = u_prev + change / ratio
        limited = True
    else:
        command = target
    if limits.jerk is None and bounds is None:
        # Within the velocity and acceleration limits by construction (a
        # convex combination of u_prev and a target within them).
        return StageOutput(command, limited, None, off_track)
    if bounds is None:
        bounds = (-limits.velocity, limits.velocity)
    # 4. The jerk limit (soft: the hard bounds below win).
    T = limits.period
    if limits.jerk is not None:
        a_prev = (
            np.zeros_like(u)
            if previous_acceleration is None
            else np.asarray(previous_acceleration, dtype=float)
        )
        jerk_step = limits.jerk * T
        # Toward the target speed, no faster than can be eased off in time.
        ease = brake_speed(np.abs(target - u_prev), limits.jerk, T)
        wanted = np.clip((command - u_prev) / T, -ease, ease)
        a = np.clip(wanted, a_prev - jerk_step, a_prev + jerk_step)
        command = u_prev + a * T
    # 5. The hard bounds, per joint.
    step = limits._step
    low = np.maximum(bounds[0], u_prev - step)
    high = np.minimum(bounds[1], u_prev + step)
    stuck = low > high
    if stuck.any():
        # The previous command is beyond a bound by more than one step (a
        # joint pushed past the braking curve by something else: the servo,
        # a changed limit): decelerate at the limit toward it.
        toward = np.where(u_prev > high, u_prev - step, u_prev + step)
        low = np.where(stuck, toward, low)
        high = np.where(stuck, toward, high)
    command = np.clip(command, low, high)
    limited = not np.array_equal(command, u)
    acceleration = (command - u_prev) / T if limits.jerk is not None else None
    return StageOutput(command, limited, acceleration, off_track)


def _braking_bounds(q_low, q_high, limits: CommandLimits):
    """The per-joint speed interval the position braking allows with the
    joint at `q_high` as seen from its upper limit and at `q_low` from its
    lower one (the same positions, or the nearer of two to each limit)."""
    a, T, velocity = limits.acceleration, limits.period, limits.velocity
    upper = np.minimum(velocity, brake_speed(limits.upper - q_high, a, T))
    lower = -np.minimum(velocity, brake_speed(q_low - limits.lower, a, T))
    return lower, upper


def command_limits(
    velocity,
    acceleration,
    position_limits,
    period: float,
    *,
    jerk=None,
    position_margin: float = 0.0,
    following_error: float | None = None,
) -> CommandLimits:
    """`CommandLimits` from per-joint arrays (or scalars broadcast to n):
    the velocity limits set n; the braking keeps `position_margin` rad inside
    the `position_limits` pair (lower, upper); `following_error` (rad, or
    None) is the protective stop's limit."""
    velocity = np.asarray(velocity, dtype=float).reshape(-1)
    n = velocity.size

    def per_joint(value):
        return np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()

    lower, upper = (per_joint(limit) for limit in position_limits)
    return CommandLimits(
        velocity=velocity.copy(),
        acceleration=per_joint(acceleration),
        lower=lower + position_margin,
        upper=upper - position_margin,
        period=float(period),
        jerk=None if jerk is None else per_joint(jerk),
        following_error=None if following_error is None else float(following_error),
    )


__all__ = [
    "DEFAULT_ACCELERATION",
    "MAX_PREDICTED_PERIODS",
    "CommandLimits",
    "StageOutput",
    "brake_speed",
    "command_limits",
    "limit_command",
    "stopping_distance",
]
