"""The HJB law's arithmetic, compiled (numba): the one definition of it.

``laws.HjbLaw`` and ``laws.sampled_data_scale`` call these kernels, and the
HJB controller's regulation tick (``regulation_tick``) runs the whole step
in one call after its ports are read: the input check, the arm's pose and
Jacobian (``model.serial_chain``), the pose error, eq. (16), the
sampled-data guard, the saturation and the HJB residual. Per-call numpy
overhead on 6-vectors was most of the controller's update (issue 15): this
module is what lets the update run at the minimal pydrake loop's floor.

Every kernel follows numpy's floating-point semantics (a division by zero
gives inf or NaN, never an exception: ``hjb_drake.compiled``).
"""

from __future__ import annotations

import math

import numpy as np

from hjb_drake.compiled import compiled
from hjb_drake.model.serial_chain import pose_and_jacobian

# The result codes of `regulation_tick`.
TICK_OK = 0
TICK_BAD_INPUT = 1
TICK_BAD_COMMAND = 2


@compiled
def jacobi_eigen(M, V, vectors):
    """The eigenvalues of a small symmetric matrix M (n,), unsorted, by
    cyclic Jacobi rotations until the off-diagonal part is at rounding
    relative to the whole; with `vectors`, V (n, n; give the identity)
    is turned into the eigenvectors (column i for eigenvalue i)."""
    A = M.copy()
    n = A.shape[0]
    size = 0.0
    for p in range(n):
        for q in range(n):
            size += A[p, q] * A[p, q]
    for _ in range(50):
        off = 0.0
        for p in range(n):
            for q in range(p + 1, n):
                off += A[p, q] * A[p, q]
        if off <= 1e-32 * size:
            break
        for p in range(n):
            for q in range(p + 1, n):
                if abs(A[p, q]) < 1e-300:
                    continue
                theta = (A[q, q] - A[p, p]) / (2.0 * A[p, q])
                sign = 1.0 if theta >= 0.0 else -1.0
                t = sign / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):
                    a_kp, a_kq = A[k, p], A[k, q]
                    A[k, p] = c * a_kp - s * a_kq
                    A[k, q] = s * a_kp + c * a_kq
                for k in range(n):
                    a_pk, a_qk = A[p, k], A[q, k]
                    A[p, k] = c * a_pk - s * a_qk
                    A[q, k] = s * a_pk + c * a_qk
                if vectors:
                    for k in range(n):
                        v_kp, v_kq = V[k, p], V[k, q]
                        V[k, p] = c * v_kp - s * v_kq
                        V[k, q] = s * v_kp + c * v_kq
    eigenvalues = np.empty(n)
    for i in range(n):
        eigenvalues[i] = A[i, i]
    return eigenvalues


@compiled
def largest_eigenvalue(M) -> float:
    """λ_max of a small symmetric matrix (``jacobi_eigen``)."""
    eigenvalues = jacobi_eigen(M, np.empty((0, 0)), False)
    largest = eigenvalues[0]
    for i in range(1, eigenvalues.shape[0]):
        largest = max(largest, eigenvalues[i])
    return largest


@compiled
def guard_scale(
    J, R_quarter_inverse, gradient_norm, magnitude_squared, period, step_fraction
):
    """The sampled-data guard's scale in (0, 1] (``laws.sampled_data_scale``)
    from J, R^{-1/4}, ‖Jᵀe‖ > 0 and eᵀQe + C_o."""
    n = J.shape[1]
    gain_per_lambda = period * math.sqrt(magnitude_squared) / gradient_norm
    weighted = np.empty((6, n))
    trace = 0.0
    for i in range(6):
        for j in range(n):
            weighted[i, j] = J[i, j] * R_quarter_inverse[j]
            trace += weighted[i, j] * weighted[i, j]
    # λ_max of J R^{-1/2} Jᵀ is at most its trace ‖J R^{-1/4}‖_F²: when even
    # that bound leaves the loop inside the margin, the guard is inactive.
    if not gain_per_lambda * trace > step_fraction:
        return 1.0
    M = np.zeros((6, 6))
    for a in range(6):
        for b in range(a, 6):
            total = 0.0
            for j in range(n):
                total += weighted[a, j] * weighted[b, j]
            M[a, b] = total
            M[b, a] = total
    loop_gain = gain_per_lambda * largest_eigenvalue(M)
    if not loop_gain > step_fraction:
        return 1.0
    return step_fraction / loop_gain


@compiled
def hjb_feedback(
    J, e, C_o, Q, sqrt_R, R_quarter_inverse, guarded, period, step_fraction, threshold
):
    """Eq. (16), with the sampled-data guard when `guarded`.

    Returns ``(feedback (n,), feedback_scale, eᵀQe, eᵀQe + C_o floored at
    0)``: ``feedback = -R^{-1/2} Jᵀe/‖Jᵀe‖ · sqrt(eᵀQe + C_o)`` times the
    guard's scale, zero where ‖Jᵀe‖ ≤ `threshold`.
    """
    n = J.shape[1]
    gradient = np.zeros(n)
    squared_norm = 0.0
    for j in range(n):
        total = 0.0
        for i in range(6):
            total += J[i, j] * e[i]
        gradient[j] = total
        squared_norm += total * total
    gradient_norm = math.sqrt(squared_norm)
    error_cost = 0.0
    for i in range(6):
        error_cost += e[i] * Q[i] * e[i]
    magnitude_squared = max(error_cost + C_o, 0.0)
    feedback = np.zeros(n)
    if gradient_norm > threshold:
        factor = -math.sqrt(magnitude_squared) / gradient_norm
        for j in range(n):
            feedback[j] = gradient[j] * factor / sqrt_R[j]
    feedback_scale = 1.0
    if guarded and gradient_norm > 0.0:
        feedback_scale = guard_scale(
            J,
            R_quarter_inverse,
            gradient_norm,
            magnitude_squared,
            period,
            step_fraction,
        )
        if feedback_scale != 1.0:
            for j in range(n):
                feedback[j] *= feedback_scale
    return feedback, feedback_scale, error_cost, magnitude_squared


@compiled
def saturated_command(velocity, feedback, limits, R, magnitude_squared):
    """The whole command scaled to the joint-velocity limits, its direction
    kept (``laws.saturate_velocity``), and the HJB residual of the feedback
    sent. Returns ``(velocity, feedback, scale, residual, finite)``: new
    arrays; `finite` False when the command is not finite."""
    n = velocity.shape[0]
    peak = 0.0
    for j in range(n):
        if not math.isfinite(velocity[j]):
            return velocity.copy(), feedback.copy(), 1.0, math.nan, False
        peak = max(peak, abs(velocity[j]) / limits[j])
    scale = 1.0
    sent = velocity.copy()
    kept = feedback.copy()
    if peak > 1.0:
        scale = 1.0 / peak
        for j in range(n):
            sent[j] = velocity[j] * scale
            kept[j] = feedback[j] * scale
    residual = 0.0
    if magnitude_squared > 0.0:
        achieved = 0.0
        for j in range(n):
            achieved += kept[j] * R[j] * kept[j]
        residual = (achieved - magnitude_squared) / magnitude_squared
    return sent, kept, scale, residual, True


@compiled
def _end_effector_quaternion_error(X, X_r, e):
    # e[3:] = rotvec(q ⊗ q_r*) of unit quaternions (``task_space.pose_error``).
    w, x, y, z = X[3], X[4], X[5], X[6]
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    rw, rx, ry, rz = X_r[3], X_r[4], X_r[5], X_r[6]
    norm = math.sqrt(rw * rw + rx * rx + ry * ry + rz * rz)
    rw, rx, ry, rz = rw / norm, -rx / norm, -ry / norm, -rz / norm
    pw = w * rw - x * rx - y * ry - z * rz
    px = w * rx + x * rw + y * rz - z * ry
    py = w * ry - x * rz + y * rw + z * rx
    pz = w * rz + x * ry - y * rx + z * rw
    if pw < 0.0:
        pw, px, py, pz = -pw, -px, -py, -pz
    s = math.sqrt(px * px + py * py + pz * pz)
    factor = 2.0 if s < 1e-12 else 2.0 * math.atan2(s, pw) / s
    e[3], e[4], e[5] = px * factor, py * factor, pz * factor


@compiled
def pose_jacobian_and_error(q, X_r, fixed, axes, velocity, X_CE, X, J, e):
    """Writes the end effector's pose X (7,), Jacobian J (6, n; give
    zeros) and pose error e = X ⊖ X_r (6,, ``task_space.pose_error``) at q
    (the arrays of a ``SerialChain``)."""
    pose_and_jacobian(q, fixed, axes, velocity, X_CE, X, J)
    for i in range(3):
        e[i] = X[i] - X_r[i]
    _end_effector_quaternion_error(X, X_r, e)


@compiled
def regulation_tick(
    x,
    X_r,
    C_o,
    fixed,
    axes,
    velocity,
    X_CE,
    Q,
    sqrt_R,
    R_quarter_inverse,
    R,
    limits,
    options,
    out,
):
    """One regulation step of the HJB controller from its inputs.

    Args:
        x: the estimated state [q ; v] (2n,).
        X_r: the desired pose [p ; wxyz] (7,).
        C_o: the collision cost.
        fixed, axes, velocity, X_CE: the arm's ``SerialChain``.
        Q, sqrt_R, R_quarter_inverse, R, limits: diag(Q) (6,), and R^{1/2},
            R^{-1/4}, diag(R) and the joint-velocity limits (n,).
        options: [guarded (1 or 0), period, step_fraction, feedback
            threshold].
        out: written: [u (n), e (6), value, residual, saturated] (n + 9,).

    Returns:
        TICK_OK; TICK_BAD_INPUT when x, X_r or C_o is not finite or X_r's
        quaternion is zero (nothing written); TICK_BAD_COMMAND when the
        command is not finite (e written).
    """
    n = x.shape[0] // 2
    total = C_o
    for i in range(x.shape[0]):
        total += x[i]
    for i in range(7):
        total += X_r[i]
    norm = math.sqrt(X_r[3] ** 2 + X_r[4] ** 2 + X_r[5] ** 2 + X_r[6] ** 2)
    if not (math.isfinite(total) and norm > 1e-9):
        return TICK_BAD_INPUT
    X = np.empty(7)
    J = np.zeros((6, n))
    e = np.empty(6)
    pose_jacobian_and_error(x[:n], X_r, fixed, axes, velocity, X_CE, X, J, e)
    for i in range(6):
        out[n + i] = e[i]
    feedback, _, error_cost, magnitude_squared = hjb_feedback(
        J,
        e,
        C_o,
        Q,
        sqrt_R,
        R_quarter_inverse,
        options[0] != 0.0,
        options[1],
        options[2],
        options[3],
    )
    sent, _, scale, residual, finite = saturated_command(
        feedback, feedback, limits, R, magnitude_squared
    )
    if not finite:
        return TICK_BAD_COMMAND
    for j in range(n):
        out[j] = sent[j]
    out[n + 6] = 0.5 * error_cost + C_o
    out[n + 7] = residual
    out[n + 8] = 1.0 if scale < 1.0 else 0.0
    return TICK_OK
