"""Local minima of the avoidance law: detection, escape side, status.

The memory carried from tick to tick (``EscapeMemory``), the indicators κ
and ρ (``local_minimum_indicators``), the tangential escape side σ
(``escape_direction``), the status machine (``next_memory``) and the escape
term's ramp (``escape_weight``); see ``hjb_drake.control.avoid``. Pure numpy.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hjb_drake.control.avoid.config import DEFAULT_FEEDBACK_THRESHOLD, AvoidanceConfig

# Status codes of EscapeMemory.status.
STATUS_FREE = 0
STATUS_ESCAPING = 1
STATUS_STALLED = 2


class EscapeMemory(NamedTuple):
    """What the local-minimum logic carries from one tick to the next.

    Read ``status``: 0 free, 1 escaping (tangential term on), 2 stalled (a
    local minimum detected and not being escaped).
    """

    status: int = STATUS_FREE
    # The escape side σ (unit, in the R^{1/2}-scaled joint space), kept while
    # the arm is inside the influence zone; None before the first escape.
    side: np.ndarray | None = None
    # P at the last ticks, oldest first (at most `progress_window` values).
    history: tuple[float, ...] = ()
    # P when the current (or last) stall was detected, while in the zone.
    onset_value: float = math.nan
    # Stalls found again, in the zone, with P no lower than at the one
    # before: escapes that got nowhere (see escape_max_attempts).
    failed_escapes: int = 0
    # Consecutive ticks the stall indicators have held.
    suspect_ticks: int = 0
    # How many times an escape started, and ticks spent escaping / stalled.
    escape_onsets: int = 0
    escape_ticks: int = 0
    stall_ticks: int = 0
    # First time an escape / a stall was declared, s (nan: never).
    first_escape_time: float = math.nan
    first_stall_time: float = math.nan
    # Diagnostics of the last tick: opposition cosine κ, stall ratio ρ,
    # collision cost (obstacles + joint limits) and minimum arm clearance.
    opposition: float = math.nan
    stall_ratio: float = math.nan
    cost: float = 0.0
    min_clearance: float = math.inf
    # The weight of the escape term, in [0, 1]: ramps towards 1 while
    # escaping and towards 0 otherwise (``escape_ramp_time``).
    escape_weight: float = 0.0
    # The approach-speed scale sent last tick (its rise is rate-limited).
    approach_scale: float = 1.0

    @property
    def escaping(self) -> bool:
        return self.status == STATUS_ESCAPING

    @property
    def stalled(self) -> bool:
        return self.status == STATUS_STALLED


def local_minimum_indicators(g_goal, g_cost, threshold=DEFAULT_FEEDBACK_THRESHOLD):
    """Returns (κ, ρ) for the scaled gradients ĝ_V = R^{-1/2}JᵀQe and
    ĝ_C = R^{-1/2}∇C.

    κ = −ĝ_V·ĝ_C/(‖ĝ_V‖‖ĝ_C‖) is the cosine of the angle between the goal
    pull −ĝ_V and ĝ_C (1: the goal pulls straight into the cost); ρ =
    ‖ĝ_V + ĝ_C‖/‖ĝ_V‖ is the gradient left relative to its pose part (0 at a
    stationary point of P). (−1, inf) when either gradient vanishes.
    """
    g_goal = np.asarray(g_goal, dtype=float)
    g_cost = np.asarray(g_cost, dtype=float)
    norm_goal = _norm(g_goal)
    norm_cost = _norm(g_cost)
    if not (norm_goal > threshold and norm_cost > threshold):
        return -1.0, math.inf
    kappa = -float(g_goal @ g_cost) / (norm_goal * norm_cost)
    rho = _norm(g_goal + g_cost) / norm_goal
    return kappa, rho


def _norm(v) -> float:
    """‖v‖ of a 1-D array, as ``np.linalg.norm`` computes it (sqrt(v·v))."""
    return math.sqrt(float(v.dot(v)))


def escape_direction(
    g_goal,
    g_cost,
    previous_side=None,
    *,
    follow_ratio: float = 0.05,
    follow_rate: float = 1.0,
):
    """Returns the escape side σ: a unit vector orthogonal to ĝ_C.

    The candidate is the goal gradient projected on the plane orthogonal to
    ĝ_C, negated: ``σ = −t/‖t‖``, ``t = ĝ_V − (ĝ_V·n)n``, n = ĝ_C/‖ĝ_C‖
    (motion along σ lowers ½eᵀQe at constant C to first order). It is taken
    when there is no previous side (if t does not vanish). With a previous
    side, re-projected on the plane (σ_kept), the candidate is followed when
    it is significant (‖t‖ > follow_ratio·‖ĝ_V‖) and on the same side
    (σ·σ_kept > 0): the side moves the fraction `follow_rate` of the way
    towards it, ``σ = unit(σ_kept + follow_rate·(σ_cand − σ_kept))``
    re-projected (1: jump to the candidate). Otherwise σ_kept is returned.
    With neither, the basis vector least aligned with n, projected.

    Following slowly matters at the stall itself: there ĝ_V ≈ −ĝ_C, t is the
    small difference of two large vectors, and one period of motion along
    σ at full speed turns it by tens of degrees; a side that jumps to each
    new candidate swings back and forth every tick (measured: the command
    reversing at the velocity limits at 62 Hz).

    Args:
        g_goal: ĝ_V (n,).
        g_cost: ĝ_C (n,), nonzero.
        previous_side: σ of the previous tick, or None.
        follow_ratio, follow_rate: see above.

    Returns:
        σ (n,), unit, orthogonal to ĝ_C.
    """
    g_goal = np.asarray(g_goal, dtype=float)
    g_cost = np.asarray(g_cost, dtype=float)
    normal = g_cost / np.linalg.norm(g_cost)
    tangent = g_goal - (g_goal @ normal) * normal
    tangent_norm = float(np.linalg.norm(tangent))
    goal_norm = float(np.linalg.norm(g_goal))
    candidate = (
        -tangent / tangent_norm
        if tangent_norm > 1e-12 * max(goal_norm, 1e-300)
        else None
    )
    kept = None
    if previous_side is not None:
        kept = np.asarray(previous_side, dtype=float)
        kept = kept - (kept @ normal) * normal
        kept_norm = float(np.linalg.norm(kept))
        kept = kept / kept_norm if kept_norm > 1e-6 else None
    if kept is None:
        if candidate is not None:
            return candidate
        basis = np.zeros_like(normal)
        basis[int(np.argmin(np.abs(normal)))] = 1.0
        basis = basis - (basis @ normal) * normal
        return basis / np.linalg.norm(basis)
    if (
        candidate is not None
        and tangent_norm > follow_ratio * goal_norm
        and candidate @ kept > 0.0
    ):
        blended = kept + float(follow_rate) * (candidate - kept)
        blended = blended - (blended @ normal) * normal
        return blended / np.linalg.norm(blended)
    return kept


def next_memory(
    memory: EscapeMemory,
    config: AvoidanceConfig,
    *,
    t,
    value,
    kappa,
    rho,
    in_zone,
    error_norm,
) -> EscapeMemory:
    """Returns the memory after one tick of the status machine: detection,
    release with hysteresis, and giving up an escape that makes P rise too
    much or keeps coming back to the same stall (see
    ``hjb_drake.control.avoid``).

    Args:
        memory: the previous tick's memory.
        config: the law's parameters (the escape_*, stall_* and progress_*
            fields).
        t: time, s.
        value: P at this tick.
        kappa, rho: the indicators (``local_minimum_indicators``).
        in_zone: whether C > 0 (the arm inside the influence zone).
        error_norm: ‖e‖.
    """
    history = (memory.history + (value,))[-max(config.progress_window, 1) :]
    on = math.cos(math.radians(config.escape_on_angle_deg))
    off = math.cos(math.radians(config.escape_off_angle_deg))
    candidate = in_zone and error_norm > config.escape_min_error and math.isfinite(rho)
    no_progress = len(history) >= config.progress_window and history[
        0
    ] - value < config.progress_fraction * max(history[0], 1e-12)
    engaged = candidate and kappa > off
    onset_value = memory.onset_value if in_zone else math.nan
    failed_escapes = memory.failed_escapes if in_zone else 0
    suspect = candidate and kappa > on and (rho < config.stall_ratio or no_progress)
    suspect_ticks = memory.suspect_ticks + 1 if suspect else 0
    if memory.status == STATUS_FREE:
        status = STATUS_FREE
        if suspect_ticks >= config.stall_persistence:
            # A stall found again with P no lower than at the last one is
            # an escape that did not get anywhere.
            repeated = math.isfinite(onset_value) and value > onset_value * (
                1.0 - config.progress_fraction
            )
            failed_escapes += int(repeated)
            retry = failed_escapes < config.escape_max_attempts
            status = STATUS_ESCAPING if config.escape and retry else STATUS_STALLED
            onset_value = value
    elif not engaged:
        status = STATUS_FREE
    elif memory.status == STATUS_ESCAPING and value > onset_value * (
        1.0 + config.escape_max_rise
    ):
        status = STATUS_STALLED  # the escape failed: give up, stay stalled
    else:
        status = memory.status
    onset = status == STATUS_ESCAPING and memory.status != STATUS_ESCAPING
    return memory._replace(
        status=status,
        side=memory.side if in_zone else None,
        history=history,
        onset_value=onset_value,
        failed_escapes=failed_escapes,
        suspect_ticks=suspect_ticks,
        escape_onsets=memory.escape_onsets + int(onset),
        escape_ticks=memory.escape_ticks + int(status == STATUS_ESCAPING),
        stall_ticks=memory.stall_ticks + int(status == STATUS_STALLED),
        first_escape_time=(
            t
            if status == STATUS_ESCAPING and math.isnan(memory.first_escape_time)
            else memory.first_escape_time
        ),
        first_stall_time=(
            t
            if status == STATUS_STALLED and math.isnan(memory.first_stall_time)
            else memory.first_stall_time
        ),
        opposition=kappa,
        stall_ratio=rho,
    )


def escape_weight(
    memory: EscapeMemory, period: float | None, ramp_time: float
) -> float:
    """Returns the weight of the escape term, in [0, 1], for the memory just
    updated: it moves towards 1 while escaping and towards 0 otherwise, by at
    most period/ramp_time per tick (at once with no period or no ramp), and
    is 0 once the arm has left the influence zone (no side to fade out
    along)."""
    target_weight = 1.0 if memory.status == STATUS_ESCAPING else 0.0
    if period is None or ramp_time <= 0.0:
        weight = target_weight
    else:
        ramp = period / ramp_time
        # np.clip of the target to the previous weight ± ramp.
        weight = float(
            min(
                max(target_weight, memory.escape_weight - ramp),
                memory.escape_weight + ramp,
            )
        )
    if memory.status != STATUS_ESCAPING and memory.side is None:
        weight = 0.0  # left the influence zone: nothing to fade out along
    return weight
