"""The parameters of the obstacle-aware law (``AvoidanceConfig``)."""

from __future__ import annotations

from dataclasses import dataclass

# Gradient norms (in the R^{-1/2} metric) below this carry no direction.
DEFAULT_FEEDBACK_THRESHOLD = 1e-9


@dataclass(frozen=True)
class AvoidanceConfig:
    """Parameters of ``hjb_avoid_velocity``."""

    # Whole-arm collision cost: w·exp(−k d)(1 − d/d_inf)² (w, k as the
    # paper's C_o: w = 5, k = 50 1/m).
    w: float = 5.0
    k: float = 50.0
    # d_inf, m: the cost and its gradient vanish at clearances beyond it.
    influence_distance: float = 0.1
    # Safety margin, m: the cost treats every obstacle as inflated by it, so
    # the arm keeps this much more clearance (0: the bare geometry).
    clearance_margin: float = 0.01
    # Goal fade, m (0: off): the cost is scaled by s = V/(V + ε²), V = eᵀQe,
    # ε² = goal_fade_radius²·mean(Q_position), so it vanishes at the goal
    # and the arm rests there even when the goal is inside the influence
    # zone (see law.goal_fade).
    goal_fade_radius: float = 0.03
    # Joint-limit cost, same form on the distance to each limit (rad).
    joint_limit_margin: float = 0.2
    joint_limit_w: float = 5.0
    joint_limit_k: float = 10.0
    # Sampled-data guard: each mode of Ĥ is scaled so that T·c·λ'_i <=
    # step_fraction (see filters.guard_mode_scales); None turns the guard off.
    step_fraction: float | None = 0.9
    # The guard's floor on the modes' curvature, as a fraction of the
    # stiffest (see filters.guard_mode_scales): 1 = one scale for all modes.
    guard_floor: float = 0.1
    # Approach-speed limit ξ, m/s (None: off): no arm sphere may close its
    # gap to an obstacle faster than ξ·(d − margin)/d_inf (see
    # filters.approach_speed_scale), so the arm slows down as it nears an obstacle
    # and never reaches the inflated surface.
    approach_speed_limit: float | None = 1.0
    # Time, s, the approach scale takes to rise from 0 back to 1 once the
    # arm turns away (it falls at once); 0: no limit on its rise.
    approach_release_time: float = 1.5
    # Moving obstacles: add the feed-forward that cancels their approach.
    obstacle_feedforward: bool = True
    feedforward_damping: float = 0.2
    # Look-ahead time, s: the feed-forward starts when an obstacle would
    # reach the influence zone within it.
    feedforward_lookahead: float = 0.1
    # Local minima: escape on/off, the tangential gain β, the detection and
    # release angles between −ĝ_V and ĝ_C (degrees), the stall ratio ρ, the
    # pose-error norm below which no stall is declared, and the progress
    # window (ticks) and fraction of P.
    escape: bool = True
    escape_gain: float = 1.0
    # The fraction of the way the escape side moves each tick towards the
    # current candidate (``escape_direction``'s follow_rate; 1: jump).
    escape_side_follow_rate: float = 0.1
    # Time, s, over which the escape term fades in at a stall's onset and
    # out at its release (0: switched at once).
    escape_ramp_time: float = 0.15
    escape_on_angle_deg: float = 30.0
    escape_off_angle_deg: float = 70.0
    stall_ratio: float = 0.1
    escape_min_error: float = 0.01
    # An escape that lets P exceed (1 + escape_max_rise) times its value at
    # the stall is given up (status 2) until the arm leaves the stall.
    escape_max_rise: float = 1.0
    progress_window: int = 25
    progress_fraction: float = 0.01
    # After this many escapes that got nowhere (the stall found again, P not
    # lower) the next stall is reported (status 2) and not escaped, until
    # the arm leaves the influence zone: no endless escape-and-return cycle
    # (measured: one at 2.5 Hz around a box).
    escape_max_attempts: int = 3
    # A stall is declared once its indicators held this many ticks in a row
    # (a transient crossing of ρ = 0, as the arm backs off an obstacle, is
    # not one).
    stall_persistence: int = 12
    # ‖ĝ‖ below this gives no feedback (no 0/0).
    feedback_threshold: float = DEFAULT_FEEDBACK_THRESHOLD
