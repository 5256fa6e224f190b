"""Visual servoing laws for an eye-in-hand camera, as pure functions: the
closed-form HJB law in image space (the paper's conclusion proposes it:
"the robot jacobian would be extended with the image jacobian") and the
classical laws it is to be compared with, IBVS and PBVS (issue 40).

Conventions:

- Point features: ``s = (x_1, y_1, ..., x_N, y_N)``, normalized image
  coordinates of N points, ``x = X/Z``, ``y = Y/Z`` in the camera frame C
  (Drake's camera axes: z forward, x right, y down); Z the points' depths.
- Twists are ``[v ; ω]`` (linear first, as the project's Jacobians). The
  camera's twist ``v_C`` is expressed in C; the arm's Jacobian J(q) gives
  the end effector E's twist at its origin expressed in W.
- ``ṡ = L_s(s, Z) v_C`` with the point-feature interaction matrix
  (Chaumette and Hutchinson, "Visual servo control, Part I", IEEE RAM
  2006, eq. (11)); ``v_C = M(R_WC, p_EC) [v_E ; ω_E]`` for a camera
  mounted at p_EC (expressed in W) on E; so ``J_s = L_s · M · J``.

The HJB law takes the potential ``P = ½ eᵀQe + C_vis(s) + C(q)`` (e = s − s*,
C_vis a cost on features near the image border, C(q) any joint-space cost
with its gradient, such as hjb_reach's) and commands the paper's closed form
``u = −R^{-1/2} Φ · sqrt(eᵀQe + C_vis + C)``, ``Φ = R^{-1/2}∇P / ‖R^{-1/2}∇P‖``
with ``∇P = J_sᵀ(Qe + ∇_s C_vis) + ∇_q C``: the HJB identity
``uᵀRu = eᵀQe + C_vis + C`` holds for the running cost actually used
(``servo_hjb_residual``), and P decreases along it, ``∇Pᵀu < 0``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from pydrake.math import RotationMatrix

from hjb_drake.control.avoid.cost import compact_support_cost

# Below this ‖R^{-1/2}∇P‖ the law gives no direction (zero command).
DEFAULT_GRADIENT_THRESHOLD = 1e-12
# The interaction-matrix choices of classical IBVS (L̂ in v_C = −λ L̂⁺ e).
IBVS_ESTIMATES = ("desired", "current", "mean")


def project(points_C) -> np.ndarray:
    """Normalized image coordinates (N, 2) of points (N, 3) in C (z > 0)."""
    p = np.asarray(points_C, dtype=float).reshape(-1, 3)
    return p[:, :2] / p[:, 2:3]


def interaction_matrix(features, depths) -> np.ndarray:
    """The point features' interaction matrix L_s (2N, 6): ``ṡ = L_s v_C``.

    Args:
        features: s (2N,) or (N, 2), normalized image coordinates.
        depths: Z (N,), m, positive.
    """
    s = np.asarray(features, dtype=float).reshape(-1, 2)
    Z = np.asarray(depths, dtype=float).reshape(-1)
    if Z.shape[0] != s.shape[0]:
        raise ValueError(f"{s.shape[0]} features and {Z.shape[0]} depths")
    if not np.all(Z > 0.0):
        raise ValueError("every depth must be positive")
    x, y = s[:, 0], s[:, 1]
    L = np.zeros((2 * len(Z), 6))
    L[0::2] = np.column_stack(
        [-1.0 / Z, np.zeros_like(Z), x / Z, x * y, -(1.0 + x * x), y]
    )
    L[1::2] = np.column_stack(
        [np.zeros_like(Z), -1.0 / Z, y / Z, 1.0 + y * y, -x * y, -x]
    )
    return L


def _skew(p) -> np.ndarray:
    x, y, z = p
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def camera_twist_map(R_WC, p_EC_W) -> np.ndarray:
    """M (6, 6): the camera's twist in C, [v_C ; ω_C], from E's twist at
    its origin in W, [v_E ; ω_E], for a camera at p_EC_W from E (in W)
    with orientation R_WC: ``v_C = R_CW (v_E + ω_E × p_EC)``,
    ``ω_C = R_CW ω_E``."""
    R_CW = np.asarray(R_WC, dtype=float).T
    M = np.zeros((6, 6))
    M[:3, :3] = R_CW
    M[:3, 3:] = -R_CW @ _skew(np.asarray(p_EC_W, dtype=float))
    M[3:, 3:] = R_CW
    return M


def feature_jacobian(L, M, J) -> np.ndarray:
    """J_s = L_s · M · J (2N, n): ṡ from the joint velocities."""
    return np.asarray(L, dtype=float) @ np.asarray(M, dtype=float) @ np.asarray(J)


class BorderCost(NamedTuple):
    """C_vis and its gradient in s."""

    value: float
    gradient: np.ndarray  # (2N,)
    # The smallest distance of a feature to the border, in normalized
    # coordinates (negative: out of the image).
    min_margin: float


def border_cost(
    features,
    half_width: float,
    half_height: float,
    *,
    w: float,
    k: float,
    margin: float,
) -> BorderCost:
    """C_vis: the collision cost's compact-support exponential on each
    feature's distance to the image border, ``Σ φ(d)``, d = half-extent −
    |coordinate| (normalized: half_width = (width/2)/f_x), φ as
    ``compact_support_cost`` (zero beyond `margin`, linear past the border,
    still pushing in), with ``∂C_vis/∂s``."""
    s = np.asarray(features, dtype=float).reshape(-1)
    half = np.tile([half_width, half_height], len(s) // 2)
    d = half - np.abs(s)
    phi, dphi, _ = compact_support_cost(d, w, k, margin)
    # ∂d/∂s = −sign(s).
    gradient = -dphi * np.sign(s)
    return BorderCost(
        float(phi.sum()), gradient, float(d.min()) if d.size else math.inf
    )


class ServoCommand(NamedTuple):
    """One tick of the HJB image-space law."""

    velocity: np.ndarray  # u (n,), unsaturated
    potential: float  # P = ½eᵀQe + C_vis + C
    running_cost: float  # eᵀQe + C_vis + C = uᵀRu
    gradient: np.ndarray  # ∇_q P (n,)


def hjb_servo_velocity(
    J_s,
    e,
    Q,
    R,
    *,
    border: BorderCost | None = None,
    joint_cost: float = 0.0,
    joint_cost_gradient=None,
    gradient_threshold: float = DEFAULT_GRADIENT_THRESHOLD,
) -> ServoCommand:
    """The closed-form HJB law in image space (module docstring).

    ``u = −R^{-1}∇P / sqrt(∇Pᵀ R^{-1} ∇P) · sqrt(eᵀQe + C_vis + C)``: for a
    diagonal R (the paper's), the module docstring's form; R may also be a
    symmetric positive-definite matrix that depends on the state (the
    running cost's control weight at this state, ``image_metric``), and the
    identity ``uᵀRu = eᵀQe + C_vis + C`` holds all the same.

    Args:
        J_s: the feature Jacobian (2N, n).
        e: s − s* (2N,).
        Q: diag(Q) (2N,), positive.
        R: diag(R) (n,), positive, or an (n, n) symmetric positive-definite
            matrix.
        border: C_vis and its gradient in s (none: C_vis = 0).
        joint_cost, joint_cost_gradient: C(q) and ∇_q C (n,).
        gradient_threshold: below this sqrt(∇Pᵀ R^{-1} ∇P), no command.
    """
    J_s = np.asarray(J_s, dtype=float)
    e = np.asarray(e, dtype=float).reshape(-1)
    Q = np.asarray(Q, dtype=float).reshape(-1)
    R = np.asarray(R, dtype=float)
    task = Q * e
    cost_vis = 0.0
    if border is not None:
        task = task + border.gradient
        cost_vis = border.value
    gradient = J_s.T @ task
    if joint_cost_gradient is not None:
        gradient = gradient + np.asarray(joint_cost_gradient, dtype=float)
    running = float(e @ (Q * e)) + cost_vis + float(joint_cost)
    P = 0.5 * float(e @ (Q * e)) + cost_vis + float(joint_cost)
    direction = gradient / R if R.ndim == 1 else np.linalg.solve(R, gradient)
    norm = math.sqrt(max(float(gradient @ direction), 0.0))
    if not norm > gradient_threshold:
        return ServoCommand(np.zeros(J_s.shape[1]), P, running, gradient)
    u = -(direction / norm) * math.sqrt(max(running, 0.0))
    return ServoCommand(u, P, running, gradient)


def image_metric(J_s, Q, damping: float) -> np.ndarray:
    """R(q) = J_sᵀ diag(Q) J_s + damping·I: the control weight that makes
    the HJB law's direction the damped Gauss-Newton step of ½eᵀQe (IBVS's
    direction at the current features) while keeping its speed
    ``uᵀRu = eᵀQe + C``. The paper's constant diagonal R makes the
    direction J_sᵀQe, slow along J_s's weak directions
    (``tests/test_servo_laws.py``)."""
    J_s = np.asarray(J_s, dtype=float)
    Q = np.asarray(Q, dtype=float).reshape(-1)
    return J_s.T @ (Q[:, None] * J_s) + damping * np.eye(J_s.shape[1])


def servo_hjb_residual(u, running_cost: float, R) -> float:
    """``(uᵀRu − (eᵀQe + C_vis + C)) / (eᵀQe + C_vis + C)`` (0 where the
    running cost vanishes): zero for the unsaturated HJB law."""
    u = np.asarray(u, dtype=float)
    R = np.asarray(R, dtype=float)
    achieved = float(u @ (R * u)) if R.ndim == 1 else float(u @ R @ u)
    if running_cost <= 0.0:
        return 0.0
    return (achieved - running_cost) / running_cost


def ibvs_camera_twist(
    e, L_current, L_desired, gain: float, estimate: str = "current"
) -> np.ndarray:
    """Classical IBVS: ``v_C = −λ L̂⁺ e`` with L̂ at the current features
    and depths, at the desired ones, or their mean (``IBVS_ESTIMATES``)."""
    if estimate == "current":
        L_hat = np.asarray(L_current, dtype=float)
    elif estimate == "desired":
        L_hat = np.asarray(L_desired, dtype=float)
    elif estimate == "mean":
        L_hat = 0.5 * (np.asarray(L_current, dtype=float) + np.asarray(L_desired))
    else:
        raise ValueError(f"estimate: one of {IBVS_ESTIMATES}, got {estimate!r}")
    return -gain * np.linalg.pinv(L_hat) @ np.asarray(e, dtype=float)


def pbvs_camera_twist(R_DC, p_DC, gain: float) -> np.ndarray:
    """Classical PBVS (Chaumette and Hutchinson 2006, section V-B): with
    the current camera C's pose in the desired camera frame D (R_DC,
    p_DC), e = (p_DC, θu) and ``v_C = −λ R_DCᵀ p_DC``, ``ω_C = −λ θu``: the
    camera's origin moves on a straight line to the goal."""
    R_DC = np.asarray(R_DC, dtype=float)
    angle_axis = RotationMatrix(R_DC).ToAngleAxis()
    theta_u = angle_axis.angle() * angle_axis.axis()
    v = -gain * R_DC.T @ np.asarray(p_DC, dtype=float)
    return np.concatenate([v, -gain * theta_u])
