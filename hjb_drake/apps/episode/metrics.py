"""Episode metrics: the paper's ANTC, convergence, clearance, velocity peaks.

ANTC (paper section V-D, as ARCHITECTURE.md fixes it): for one trajectory

    C_i = (1/N) Σ_{k<N} (e_kᵀe_k + u_kᵀu_k + u̇_kᵀu̇_k),

with e_k the 6-vector pose error [m ; rad], u_k the joint-velocity command
[rad/s], u̇_k = (u_k - u_{k-1}) / T the finite difference over the control
period T [rad/s²], defined between consecutive commands (u̇_0 = 0 by
default; ``from_rest=True`` counts the first command as a jump from rest,
which then dominates C_i for any controller that starts far from its goal). N is the number of control steps until the RMS
error falls below the threshold for good (regulation), or all steps
(tracking). ANTC is the mean of C_i over trajectories.
"""

from __future__ import annotations

import numpy as np


def rms_error(e: np.ndarray) -> np.ndarray:
    """RMS of each row of an (N, 6) pose-error log."""
    e = np.asarray(e, dtype=float)
    return np.sqrt(np.mean(e * e, axis=1))


def convergence_index(e: np.ndarray, threshold: float = 1e-3) -> int | None:
    """Returns the first step from which the RMS error stays below
    `threshold` to the end, or None if it never does."""
    below = rms_error(e) < threshold
    if below.size == 0 or not below[-1]:
        return None
    above = np.flatnonzero(~below)
    return 0 if above.size == 0 else int(above[-1] + 1)


def command_rate(
    u: np.ndarray, period: float, *, from_rest: bool = False
) -> np.ndarray:
    """Finite difference of consecutive commands over the control period.
    Row 0 is zero, or u_0 / T with ``from_rest`` (the arm starts at rest)."""
    u = np.asarray(u, dtype=float)
    first = np.zeros((1, u.shape[1])) if from_rest else u[:1]
    previous = np.vstack([first, u[:-1]])
    return (u - previous) / period


def trajectory_cost(
    e, u, period: float, num_steps: int | None = None, *, from_rest: bool = False
) -> float:
    """Returns the paper's normalized trajectory cost C_i over the first
    `num_steps` control steps (all when None)."""
    e = np.asarray(e, dtype=float)
    u = np.asarray(u, dtype=float)
    n = e.shape[0] if num_steps is None else max(int(num_steps), 1)
    udot = command_rate(u, period, from_rest=from_rest)[:n]
    e, u = e[:n], u[:n]
    per_step = (
        np.sum(e * e, axis=1) + np.sum(u * u, axis=1) + np.sum(udot * udot, axis=1)
    )
    return float(np.mean(per_step))


def antc(trajectory_costs) -> float:
    """Average normalized trajectory cost over trajectories."""
    return float(np.mean(np.asarray(trajectory_costs, dtype=float)))


def peak_velocity_ratio(u, velocity_limits) -> float:
    """Returns max over steps and joints of |u_i| / limit_i."""
    u = np.asarray(u, dtype=float)
    if u.size == 0:
        return 0.0
    return float(np.max(np.abs(u) / np.asarray(velocity_limits, dtype=float)))


def peak_acceleration_ratio(u, period: float, acceleration_limits) -> float:
    """Returns max over steps and joints of |u_k,i - u_k-1,i| / (T a_i): the
    command's steps against the acceleration limits, from rest (u_-1 = 0).
    At most 1 behind the command stage; the paper's laws give about
    2 / (T a) ≈ 190 at their first tick without it."""
    u = np.asarray(u, dtype=float)
    if u.size == 0:
        return 0.0
    steps = np.abs(np.diff(u, axis=0, prepend=np.zeros((1, u.shape[1]))))
    return float(
        np.max(steps / (period * np.asarray(acceleration_limits, dtype=float)))
    )


def position_limit_excess(q, lower, upper) -> float:
    """Returns how far any joint position in `q` (N, n) is outside its
    limits, rad (0 when every one is within)."""
    q = np.asarray(q, dtype=float)
    if q.size == 0:
        return 0.0
    below = np.asarray(lower, dtype=float) - q
    above = q - np.asarray(upper, dtype=float)
    return float(max(np.max(below), np.max(above), 0.0))


def peak_following_error(q, u, period: float) -> float:
    """Returns max over steps and joints of |q_k - r_k|, rad: how far the
    arm was from its commanded positions r_k = q_0 + T (u_0 + ... + u_k-1),
    the integral of the commands sent (what a servo tracking ``speedj``
    follows), with q (N, n) at the control instants and u (N, n) the
    command held from each. About zero on the kinematic plant (inside the
    limits), the servo's lag on the dynamic one (a few mrad at speed), and
    far more when a contact holds the arm or pushes it."""
    q = np.asarray(q, dtype=float)
    u = np.asarray(u, dtype=float)
    if q.shape[0] < 2:
        return 0.0
    commanded = q[0] + period * np.cumsum(u[:-1], axis=0)
    return float(np.max(np.abs(q[1:] - commanded)))


def sign_flips(u, *, tail_steps: int, tolerance: float = 1e-6) -> int:
    """Counts sign changes between consecutive commands, per joint, over the
    last `tail_steps` steps, ignoring components below `tolerance`: a settled
    command has none; a chattering one flips every step."""
    tail = np.asarray(u, dtype=float)[-tail_steps:]
    significant = np.abs(tail) > tolerance
    signs = np.sign(tail) * significant
    flips = (signs[1:] * signs[:-1]) < 0
    return int(np.sum(flips))


def after_start_contact(clearance: np.ndarray) -> tuple[int | None, float]:
    """Where the run is the controller's doing: (the first sample after a
    contact present at the start, 1 when the start is clear, None when the
    arm never leaves that contact; the minimum clearance from that sample
    on, m, NaN-samples ignored). A start already in contact is the
    scenario's doing; a contact after it has been left is the controller's.
    """
    clearance = np.asarray(clearance, dtype=float)
    if clearance.size == 0:
        return None, np.inf
    if not clearance[0] < 0.0:
        first = 1
    else:
        clear = np.flatnonzero(clearance >= 0.0)
        if not clear.size:
            return None, float(np.nanmin(clearance))
        first = int(clear[0])
    after = clearance[first:] if first < clearance.size else clearance[-1:]
    finite = after[~np.isnan(after)]
    return first, float(np.min(finite)) if finite.size else np.inf
