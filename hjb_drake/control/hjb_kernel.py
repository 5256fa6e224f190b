"""The HJB law of one tick, compiled (issue 15, branch ``compiled-tick``).

``hjb_feedback`` is ``laws.HjbLaw.command_from_finite``'s arithmetic for a
regulation step (no feed-forward): eq. (16), the sampled-data guard with
the largest eigenvalue of J R^{-1/2} Jᵀ by cyclic Jacobi rotations, the
saturation to the joint-velocity limits and the HJB residual, in one numba
call. The same numbers as the numpy law to rounding (the kernel sums in
loop order, numpy in its BLAS's).
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def largest_eigenvalue(M):
    """λ_max of a small symmetric matrix (cyclic Jacobi rotations, until
    the off-diagonal part is at rounding relative to the whole)."""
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
    largest = A[0, 0]
    for i in range(1, n):
        largest = max(largest, A[i, i])
    return largest


@numba.njit(cache=True)
def hjb_feedback(J, e, C_o, Q, R, limits, period, step_fraction, threshold):
    """Returns (u, saturation scale, value ½eᵀQe + C_o, HJB residual) of
    one regulation step (`step_fraction` 0: no guard)."""
    n = J.shape[1]
    gradient = np.zeros(n)
    for j in range(n):
        for i in range(6):
            gradient[j] += J[i, j] * e[i]
    gradient_norm = math.sqrt(np.sum(gradient * gradient))
    error_cost = 0.0
    for i in range(6):
        error_cost += e[i] * Q[i] * e[i]
    magnitude_squared = max(error_cost + C_o, 0.0)
    feedback = np.zeros(n)
    if gradient_norm > threshold:
        magnitude = math.sqrt(magnitude_squared)
        for j in range(n):
            feedback[j] = -gradient[j] * magnitude / gradient_norm / math.sqrt(R[j])
    if step_fraction > 0.0 and gradient_norm > 0.0:
        gain = period * math.sqrt(magnitude_squared) / gradient_norm
        weighted = np.empty((6, n))
        trace = 0.0
        for i in range(6):
            for j in range(n):
                weighted[i, j] = J[i, j] * R[j] ** -0.25
                trace += weighted[i, j] * weighted[i, j]
        if gain * trace > step_fraction:
            M = np.zeros((6, 6))
            for a in range(6):
                for b in range(6):
                    for j in range(n):
                        M[a, b] += weighted[a, j] * weighted[b, j]
            loop_gain = gain * largest_eigenvalue(M)
            if loop_gain > step_fraction:
                feedback *= step_fraction / loop_gain
    peak = 0.0
    for j in range(n):
        peak = max(peak, abs(feedback[j]) / limits[j])
    scale = 1.0 if peak <= 1.0 else 1.0 / peak
    feedback *= scale
    residual = 0.0
    if magnitude_squared > 0.0:
        residual = (np.sum(feedback * R * feedback) - magnitude_squared) / (
            magnitude_squared
        )
    return feedback, scale, 0.5 * error_cost + C_o, residual
