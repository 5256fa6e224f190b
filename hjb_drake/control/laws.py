"""The paper's control laws and costs, as pure functions.

Nothing here knows about Drake systems: every function maps arrays to arrays,
so it can be tested alone and reused by the controller, the baselines and the
benchmark. The HJB law's per-step arithmetic (eq. (16), the sampled-data
guard, the saturation, the residual) is compiled in ``hjb_kernel``, which
``HjbLaw`` and ``sampled_data_scale`` call; the rest is numpy.

Notation (paper sections II-IV, typos fixed as in ARCHITECTURE.md):
    e      pose error X ⊖ X_r (6,), translational part first, in W
    J      geometric Jacobian J_WE = [Jv ; Jw] (6, n), expressed in W
    Q, R   diagonal weights given as vectors (6,) and (n,)
    C_o    collision cost  Σ_j w exp(-k ‖p - p_j‖)

Regulation, eq. (16):  u = -R^{-1/2} Jᵀe/‖Jᵀe‖ · sqrt(eᵀQe + C_o)
Tracking,   eq. (17):  u = -R^{-1/2} Jᵀe/‖Jᵀe‖ · sqrt(eᵀQe) + J⁺ Ẋ_r

By construction the feedback part satisfies the HJB equation (10),
``uᵀRu = eᵀQe + C_o``, and ``eᵀJu <= 0`` (the Lyapunov function ½eᵀe does not
increase). What the paper leaves out, and this module adds:
    * a guard: ‖Jᵀe‖ below ``feedback_threshold`` gives no feedback (no 0/0);
    * a damped pseudo-inverse for the feed-forward near singularities;
    * a saturation that scales the whole command to the joint-velocity limits
      (the direction is kept);
    * non-finite input gives a zero command and a fault flag;
    * a sampled-data guard (``sampled_data_scale``): the law is continuous-
      time, and at 125 Hz its normalization by ‖Jᵀe‖ makes the loop gain
      explode near singularities (and with the paper's gains everywhere);
      the guard scales the feedback down just enough that a step cannot
      overshoot. Off, it is the paper's law as written.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hjb_drake.control import hjb_kernel
from hjb_drake.geometry.shapes import norms

# ‖Jᵀe‖ below this (units of J times e) means "no feedback direction": at the
# goal, or with e in the left null space of J at a singularity.
DEFAULT_FEEDBACK_THRESHOLD = 1e-9
# The damped pseudo-inverse starts damping when the smallest singular value of
# J falls below this, reaching DEFAULT_MAX_DAMPING at a singularity.
DEFAULT_SINGULAR_VALUE_THRESHOLD = 0.05
DEFAULT_MAX_DAMPING = 0.05
# The sampled-data guard keeps the largest eigenvalue of the one-period error
# map's decrement below this (see sampled_data_scale).
DEFAULT_STEP_FRACTION = 0.9
# The control period, s: the UR10's real-time interface runs at 125 Hz (a
# scenario's control_period defaults to it).
DEFAULT_CONTROL_PERIOD = 0.008


def collision_cost(p, centers, w, k) -> float:
    """Returns the paper's collision cost ``C_o = Σ_j w·exp(-k·‖p - p_j‖)``.

    Args:
        p: the end-effector position (3,).
        centers: obstacle collision points p_j, shape (O, 3); may be empty.
        w: weight (scalar, or one per obstacle).
        k: fall-off rate in 1/m (scalar, or one per obstacle); k = 50 makes the
            cost fall by e^-5 within 10 cm, as the paper describes.
    """
    centers = np.asarray(centers, dtype=float).reshape(-1, 3)
    if centers.shape[0] == 0:
        return 0.0
    # (The observer calls this at every control step of an obstacle episode:
    # numpy's wrappers cost more than the arithmetic, so the norms without
    # np.linalg.norm's and scalar weights as Python floats; the same numbers.)
    distances = norms(centers - np.asarray(p, dtype=float).reshape(1, 3))
    if not (isinstance(w, float) and isinstance(k, float)):
        # One per obstacle: checked against the obstacles.
        w = np.broadcast_to(np.asarray(w, dtype=float), distances.shape)
        k = np.broadcast_to(np.asarray(k, dtype=float), distances.shape)
    return float((w * np.exp(-k * distances)).sum())


def _feedback_velocity(J, e, Q, R, magnitude_squared, feedback_threshold):
    """-R^{-1/2} Jᵀe/‖Jᵀe‖ · sqrt(magnitude_squared), or zeros when ‖Jᵀe‖ is
    below the threshold."""
    J = np.asarray(J, dtype=float)
    e = np.asarray(e, dtype=float)
    R = np.asarray(R, dtype=float)
    gradient = J.T @ e
    norm = math.sqrt(float(gradient @ gradient))
    if not norm > feedback_threshold:
        return np.zeros(J.shape[1])
    return -(gradient / (norm * np.sqrt(R))) * np.sqrt(max(magnitude_squared, 0.0))


def hjb_regulation_velocity(
    J, e, Q, R, collision_cost=0.0, *, feedback_threshold=DEFAULT_FEEDBACK_THRESHOLD
) -> np.ndarray:
    """Returns the paper's regulation law, eq. (16), without saturation.

    ``u = -R^{-1/2} Jᵀe/‖Jᵀe‖ · sqrt(eᵀQe + C_o)``; zeros where
    ‖Jᵀe‖ <= ``feedback_threshold`` (goal reached, or no direction).

    Note that C_o changes only the speed, never the direction Jᵀe: the law
    does not steer around an obstacle.
    """
    e = np.asarray(e, dtype=float)
    Q = np.asarray(Q, dtype=float)
    return _feedback_velocity(
        J, e, Q, R, float(e @ (Q * e)) + float(collision_cost), feedback_threshold
    )


def damped_pseudoinverse(
    J,
    *,
    singular_value_threshold=DEFAULT_SINGULAR_VALUE_THRESHOLD,
    max_damping=DEFAULT_MAX_DAMPING,
) -> np.ndarray:
    """Returns a damped least-squares pseudo-inverse of J.

    ``J⁺ = V diag(σ_i / (σ_i² + λ²)) Uᵀ`` with no damping (λ = 0, the exact
    Moore-Penrose inverse) while the smallest singular value is at least
    ``singular_value_threshold``, and ``λ² = (1 - (σ_min/ε)²) λ_max²`` below
    it, so the inverse stays bounded by 1/(2λ_max) at a singularity.
    """
    U, s, Vt = np.linalg.svd(np.asarray(J, dtype=float), full_matrices=False)
    sigma_min = float(s[-1])
    if sigma_min >= singular_value_threshold:
        damping_squared = 0.0
    else:
        damping_squared = (
            1.0 - (sigma_min / singular_value_threshold) ** 2
        ) * max_damping**2
    with np.errstate(divide="ignore", invalid="ignore"):
        inverse_s = np.where(s > 0.0, s / (s * s + damping_squared), 0.0)
    return (Vt.T * inverse_s) @ U.T


def hjb_tracking_velocity(
    J,
    e,
    Q,
    R,
    xdot_r,
    *,
    feedback_threshold=DEFAULT_FEEDBACK_THRESHOLD,
    singular_value_threshold=DEFAULT_SINGULAR_VALUE_THRESHOLD,
    max_damping=DEFAULT_MAX_DAMPING,
) -> np.ndarray:
    """Returns the paper's tracking law, eq. (17), without saturation.

    ``u = -R^{-1/2} Jᵀe_t/‖Jᵀe_t‖ · sqrt(e_tᵀQe_t) + J⁺ Ẋ_r`` with
    ``e_t = X ⊖ X_r(t)`` (the paper prints X - Ẋ_r, a typo), ``Ẋ_r`` the
    target twist [v ; ω] in W, and J⁺ the damped pseudo-inverse.
    """
    feedback = hjb_regulation_velocity(
        J, e, Q, R, 0.0, feedback_threshold=feedback_threshold
    )
    J_pinv = damped_pseudoinverse(
        J, singular_value_threshold=singular_value_threshold, max_damping=max_damping
    )
    return feedback + J_pinv @ np.asarray(xdot_r, dtype=float)


def saturate_velocity(u, velocity_limits) -> tuple[np.ndarray, float]:
    """Scales the whole command so every |u_i| <= limit_i; the direction is
    kept. Returns ``(scaled_u, scale)`` with scale in (0, 1] (`u` itself
    when it is within the limits)."""
    u = np.asarray(u, dtype=float)
    if not u.size:
        return u, 1.0
    limits = np.asarray(velocity_limits, dtype=float)
    peak_ratio = None
    if u.ndim == 1 and limits.shape == u.shape:
        # (Python floats: this runs at every control step, and numpy's
        # per-call cost on a 6-vector is most of it. The same ratios; numpy
        # below where one is not finite or a limit not positive, for its
        # NaN, inf and zero-division semantics.)
        limit_values = limits.tolist()
        if min(limit_values) > 0.0:
            ratios = [
                abs(value) / limit for value, limit in zip(u.tolist(), limit_values)
            ]
            if math.isfinite(sum(ratios)):
                peak_ratio = max(ratios)
    if peak_ratio is None:
        peak_ratio = float((np.abs(u) / limits).max())
    if peak_ratio <= 1.0:
        return u, 1.0
    scale = 1.0 / peak_ratio
    return u * scale, scale


def sampled_data_scale(J, e, Q, R, period, step_fraction, collision_cost=0.0) -> float:
    """Returns the scale in (0, 1] that keeps the sampled feedback from
    overshooting.

    The paper's law is continuous-time. Near a given state it acts on the
    error as ``ė = -c J R^{-1/2} Jᵀ e`` with ``c = sqrt(eᵀQe + C_o)/‖Jᵀe‖``;
    held over a period T, the error map ``e ↦ (I - T c J R^{-1/2} Jᵀ) e``
    flips the sign of any mode whose eigenvalue ``T c λ`` exceeds 1 and
    diverges past 2. The paper's gains make ``T c λ_max`` about 10 at
    125 Hz, and the normalization by ‖Jᵀe‖ makes it grow without bound near
    a singularity even with small gains: chatter. The guard scales the
    feedback so that ``T c λ_max <= step_fraction``: every mode then decays
    monotonically. It only ever slows the command (direction and eᵀJu <= 0
    are kept) and is inactive (scale 1) whenever the sampled loop is
    already inside that margin.
    """
    J = np.asarray(J, dtype=float)
    e = np.asarray(e, dtype=float)
    gradient = J.T @ e
    gradient_norm = math.sqrt(float(gradient @ gradient))
    if gradient_norm <= 0.0:
        return 1.0
    magnitude_squared = max(
        float(e @ (np.asarray(Q, dtype=float) * e)) + collision_cost, 0.0
    )
    R = np.asarray(R, dtype=float)
    return hjb_kernel.guard_scale(
        J, R**-0.25, gradient_norm, magnitude_squared, period, step_fraction
    )


def potential(e, Q, collision_cost=0.0) -> float:
    """Returns ``P = ½ eᵀQe + C_o``, the controller's value diagnostic: it
    decreases along the closed loop while C_o is constant."""
    e = np.asarray(e, dtype=float)
    return 0.5 * float(e @ (np.asarray(Q, dtype=float) * e)) + float(collision_cost)


def hjb_residual(u_feedback, e, Q, R, collision_cost=0.0) -> float:
    """Returns the relative residual of the HJB equation (10) for a feedback
    command: ``(uᵀRu - (eᵀQe + C_o)) / (eᵀQe + C_o)``, or 0 where the
    right-hand side vanishes. Zero (to rounding) for the unsaturated law,
    negative when the command was scaled down or the guard gave no feedback."""
    e = np.asarray(e, dtype=float)
    u = np.asarray(u_feedback, dtype=float)
    target = float(e @ (np.asarray(Q, dtype=float) * e)) + float(collision_cost)
    achieved = float(u @ (np.asarray(R, dtype=float) * u))
    if target <= 0.0:
        # The feedback magnitude is sqrt(target), so it is zero too.
        return 0.0
    return (achieved - target) / target


class HjbCommand(NamedTuple):
    """One step of the guarded controller: what it commands and why (a
    named tuple: one is built at every control step)."""

    # The joint-velocity command sent, after saturation (n,).
    velocity: np.ndarray
    # The HJB feedback part of `velocity` (already scaled) (n,).
    feedback: np.ndarray
    # The scale applied by the saturation, in (0, 1]; 1 when unsaturated.
    scale: float
    # The scale applied to the feedback by the sampled-data guard, (0, 1].
    feedback_scale: float
    # True when non-finite input forced a zero command.
    fault: bool
    # ½ eᵀQe + C_o at this step.
    value: float
    # Relative HJB residual of the feedback actually sent.
    residual: float

    @property
    def saturated(self) -> bool:
        return self.scale < 1.0


def _faulted_command(n: int) -> HjbCommand:
    """The zero command a non-finite input or result gives."""
    return HjbCommand(np.zeros(n), np.zeros(n), 1.0, 1.0, True, math.nan, math.nan)


@dataclass(frozen=True)
class HjbLaw:
    """The controller's guarded, saturated law for one step, with its
    weights and options fixed: ``HjbLaw(...)(J, e, C_o, Ẋ_r)`` is
    ``hjb_command(J, e, Q, R, velocity_limits, ...)``.

    The weights, limits and options are checked once here, and what every
    step needs from them (R^{1/2}, R^{-1/4}) is computed once, so a call
    costs the law's arithmetic alone: this runs at every control step.

    Args:
        Q, R: diag(Q) (6,) and diag(R) (n,), finite and positive.
        velocity_limits: joint-velocity limits (n,), finite and positive.
        period, step_fraction, feedback_threshold, singular_value_threshold,
            max_damping: as ``hjb_command``'s.
    """

    Q: np.ndarray
    R: np.ndarray
    velocity_limits: np.ndarray
    period: float | None = None
    step_fraction: float | None = DEFAULT_STEP_FRACTION
    feedback_threshold: float = DEFAULT_FEEDBACK_THRESHOLD
    singular_value_threshold: float = DEFAULT_SINGULAR_VALUE_THRESHOLD
    max_damping: float = DEFAULT_MAX_DAMPING

    def __post_init__(self):
        for name in ("Q", "R", "velocity_limits"):
            value = np.array(getattr(self, name), dtype=float).reshape(-1)
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        if self.Q.size != 6:
            raise ValueError(f"Q must have 6 elements, got {self.Q.size}")
        if self.velocity_limits.size != self.R.size:
            raise ValueError("R and velocity_limits must have one entry per joint")
        object.__setattr__(
            self,
            "_finite_weights",
            bool(
                np.isfinite(self.Q).all()
                and np.isfinite(self.R).all()
                and np.isfinite(self.velocity_limits).all()
            ),
        )
        object.__setattr__(self, "_sqrt_R", np.sqrt(self.R))
        object.__setattr__(self, "_R_quarter_inverse", self.R**-0.25)
        object.__setattr__(
            self,
            "_guarded",
            self.period is not None and self.step_fraction is not None,
        )

    @property
    def has_finite_weights(self) -> bool:
        """Whether Q, R and the limits are finite (else every command is a
        fault)."""
        return self._finite_weights

    def __call__(self, J, e, collision_cost=0.0, xdot_r=None) -> HjbCommand:
        """The command at one step: `J` (6, n), `e` (6,), C_o, and the target
        twist Ẋ_r (6,) or None."""
        J = np.asarray(J, dtype=float)
        e = np.asarray(e, dtype=float)
        C_o = float(collision_cost)
        # A sum is finite exactly when every term is (NaN and ±inf propagate).
        total = float(J.sum()) + float(e.sum()) + C_o
        twist = None
        if xdot_r is not None:
            twist = np.asarray(xdot_r, dtype=float)
            total += float(twist.sum())
        if not math.isfinite(total):
            return _faulted_command(J.shape[1])
        return self.command_from_finite(J, e, C_o, twist)

    def command_from_finite(self, J, e, C_o: float, twist) -> HjbCommand:
        """`__call__` for inputs already known to be finite arrays (a
        controller that checked its measurements; `J` and `e` computed from
        them): the same command, without the input check."""
        n = J.shape[1]
        if not self._finite_weights:
            return _faulted_command(n)
        # Eq. (16) and the guard, compiled (``hjb_kernel``; its arithmetic
        # is the law's one definition).
        feedback, feedback_scale, error_cost, magnitude_squared = (
            hjb_kernel.hjb_feedback(
                J,
                e,
                C_o,
                self.Q,
                self._sqrt_R,
                self._R_quarter_inverse,
                self._guarded,
                self.period if self._guarded else 0.0,
                self.step_fraction if self._guarded else 0.0,
                self.feedback_threshold,
            )
        )
        velocity = feedback
        # (A list's `any`: numpy's costs more than the whole 6-vector.)
        if twist is not None and any(twist.tolist()):
            J_pinv = damped_pseudoinverse(
                J,
                singular_value_threshold=self.singular_value_threshold,
                max_damping=self.max_damping,
            )
            velocity = feedback + J_pinv @ twist
        velocity, feedback, scale, residual, finite = hjb_kernel.saturated_command(
            velocity, feedback, self.velocity_limits, self.R, magnitude_squared
        )
        if not finite:
            return _faulted_command(n)
        return HjbCommand(
            velocity=velocity,
            feedback=feedback,
            scale=scale,
            feedback_scale=feedback_scale,
            fault=False,
            value=0.5 * error_cost + C_o,
            residual=residual,
        )


def hjb_command(
    J,
    e,
    Q,
    R,
    velocity_limits,
    *,
    collision_cost=0.0,
    xdot_r=None,
    period=None,
    step_fraction=DEFAULT_STEP_FRACTION,
    feedback_threshold=DEFAULT_FEEDBACK_THRESHOLD,
    singular_value_threshold=DEFAULT_SINGULAR_VALUE_THRESHOLD,
    max_damping=DEFAULT_MAX_DAMPING,
) -> HjbCommand:
    """Returns the controller's guarded, saturated command for one step.

    The feedback is eq. (16) with the given C_o; the feed-forward ``J⁺ Ẋ_r``
    of eq. (17) is added when ``xdot_r`` is given and nonzero (with C_o = 0
    this is exactly eq. (17); with Ẋ_r = 0 exactly eq. (16)). When a control
    `period` is given and `step_fraction` is not None, the feedback is first
    scaled by ``sampled_data_scale`` (the paper's law as written: pass
    ``step_fraction=None``). The sum is scaled to the joint-velocity limits.
    Any non-finite input gives a zero command with ``fault=True``. (A
    controller calling it at every step builds the ``HjbLaw`` once.)
    """
    law = HjbLaw(
        Q,
        R,
        velocity_limits,
        period=period,
        step_fraction=step_fraction,
        feedback_threshold=feedback_threshold,
        singular_value_threshold=singular_value_threshold,
        max_damping=max_damping,
    )
    return law(J, e, collision_cost, xdot_r)
