"""The task-space pose vector and the pose error the controller regulates.

A pose is the 7-vector ``X = [x, y, z, qw, qx, qy, qz]`` (Drake's quaternion
order, w first), the pose of the end effector E in the world frame W, which is
the UR controller's ``base`` frame.

The pose error is the 6-vector ``e = X ⊖ X_r = [p - p_r ; rotvec(R R_rᵀ)]``,
both halves expressed in W so that they match the rows of the geometric
Jacobian ``J_WE = [Jv ; Jw]`` (translational rows first). The paper writes the
rotation part as ``R_r⁻¹ R``: the same rotation, expressed in the target frame.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix

# A quaternion whose norm differs from 1 by more than this is normalized with a
# warning; below it, silently.
QUATERNION_NORM_TOLERANCE = 1e-3


class InvalidQuaternionError(ValueError):
    """A quaternion that cannot name a rotation (zero or non-finite)."""


def normalized_quaternion(
    quaternion_wxyz, *, name: str = "quaternion", warn: bool = True
) -> np.ndarray:
    """Returns the unit quaternion (w, x, y, z) of ``quaternion_wxyz``.

    Args:
        quaternion_wxyz: four numbers, w first.
        name: what to call the quaternion in warnings and errors.
        warn: whether to warn when the norm is off by more than
            ``QUATERNION_NORM_TOLERANCE`` (it is normalized either way).

    Raises:
        InvalidQuaternionError: if it is not four finite numbers or its norm is
            zero.
    """
    q = np.asarray(quaternion_wxyz, dtype=float).reshape(-1)
    if q.shape != (4,):
        raise InvalidQuaternionError(f"{name} must have 4 elements, got {q.size}")
    if not np.all(np.isfinite(q)):
        raise InvalidQuaternionError(f"{name} is not finite: {q.tolist()}")
    norm = float(np.linalg.norm(q))
    if norm < 1e-12:
        raise InvalidQuaternionError(f"{name} has zero norm: {q.tolist()}")
    if warn and abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        warnings.warn(
            f"{name} has norm {norm:.6g}, not 1; normalizing it", stacklevel=2
        )
    return q / norm


def wxyz_from_xyzw(quaternion_xyzw) -> np.ndarray:
    """Reorders a quaternion from (x, y, z, w) (ROS, the paper) to (w, x, y, z)."""
    x, y, z, w = np.asarray(quaternion_xyzw, dtype=float).reshape(4)
    return np.array([w, x, y, z])


def make_pose(p_WE, quaternion_wxyz, *, name: str = "pose") -> np.ndarray:
    """Returns the pose vector ``[p ; q]`` with a validated unit quaternion."""
    p = np.asarray(p_WE, dtype=float).reshape(-1)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f"{name}: position must be 3 finite numbers, got {p}")
    q = normalized_quaternion(quaternion_wxyz, name=f"{name} quaternion")
    return np.concatenate([p, q])


def pose_from_rigid_transform(X_WE: RigidTransform) -> np.ndarray:
    """Returns the pose vector of a ``RigidTransform``."""
    X = np.empty(7)
    X[:3] = X_WE.translation()
    X[3:] = X_WE.rotation().ToQuaternion().wxyz()
    return X


def pose_text(X) -> str:
    """A pose vector as a scenario file writes it, for messages:
    ``{position: [x, y, z], quaternion_xyzw: [x, y, z, w]}`` (m to the
    millimetre, the quaternion to 4 decimals)."""
    X = np.asarray(X, dtype=float).reshape(7)
    position = ", ".join(f"{v:.3f}" for v in X[:3])
    w, x, y, z = X[3:]
    quaternion = ", ".join(f"{v:.4f}" for v in (x, y, z, w))
    return f"{{position: [{position}], quaternion_xyzw: [{quaternion}]}}"


def rigid_transform_from_pose(X) -> RigidTransform:
    """Returns the ``RigidTransform`` of a pose vector (quaternion validated)."""
    X = np.asarray(X, dtype=float).reshape(-1)
    if X.shape != (7,):
        raise ValueError(f"a pose vector has 7 elements, got {X.size}")
    q = normalized_quaternion(X[3:])
    return RigidTransform(RotationMatrix(Quaternion(q)), X[:3])


def _quaternion_product(a, b) -> tuple[float, float, float, float]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def _rotation_vector(w: float, x: float, y: float, z: float) -> list[float]:
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return [2.0 * x, 2.0 * y, 2.0 * z]
    factor = 2.0 * math.atan2(s, w) / s
    return [x * factor, y * factor, z * factor]


def rotation_vector(quaternion_wxyz) -> np.ndarray:
    """Returns the rotation vector (axis times angle in [0, π]) of a unit
    quaternion; exact and smooth at small angles."""
    w, x, y, z = (float(c) for c in np.asarray(quaternion_wxyz, dtype=float))
    return np.array(_rotation_vector(w, x, y, z))


def _unit(q) -> tuple[float, float, float, float]:
    w, x, y, z = q
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    return w / norm, x / norm, y / norm, z / norm


def pose_error(X, X_r) -> np.ndarray:
    """Returns ``e = X ⊖ X_r = [p - p_r ; rotvec(R R_rᵀ)]`` (6,), in W.

    Both poses are 7-vectors ``[x, y, z, qw, qx, qy, qz]``; their quaternions
    are normalized (unit quaternions are expected; see ``make_pose``).
    """
    # (Scalar arithmetic: this runs at every control step, and numpy's
    # per-call overhead on 4-vectors costs more than the arithmetic.)
    x, y, z, *quaternion = np.asarray(X, dtype=float).reshape(7).tolist()
    x_r, y_r, z_r, *quaternion_r = np.asarray(X_r, dtype=float).reshape(7).tolist()
    rw, rx, ry, rz = _unit(quaternion_r)
    relative = _quaternion_product(_unit(quaternion), (rw, -rx, -ry, -rz))
    return np.array([x - x_r, y - y_r, z - z_r, *_rotation_vector(*relative)])


def rms(e) -> float:
    """Root mean square of a pose error 6-vector (the convergence measure):
    ``metrics.rms_error``'s number for one row (numpy's own sum, whose
    order differs between numpy versions; then a Python division and
    square root, as ``np.mean`` and ``np.sqrt`` round them), without
    ``np.mean``'s wrapper: the settle check calls it after every simulator
    step."""
    values = np.asarray(e, dtype=float).reshape(-1)
    return math.sqrt(float((values * values).sum()) / values.size)


def advance_pose(X, twist, dt: float) -> np.ndarray:
    """Returns the pose `X` moved for `dt` seconds at the constant twist
    ``[v ; ω]`` (in W): ``[p + dt v ; exp(dt ω) ⊗ q]`` (7,)."""
    X = np.asarray(X, dtype=float)
    twist = np.asarray(twist, dtype=float)
    advanced = np.empty(7)
    advanced[:3] = X[:3] + dt * twist[:3]
    wx, wy, wz = (dt * float(c) for c in twist[3:])
    angle = math.sqrt(wx * wx + wy * wy + wz * wz)
    if angle < 1e-12:
        # exp(φ) ≈ (1, φ/2) to second order, renormalized.
        turn = _unit((1.0, 0.5 * wx, 0.5 * wy, 0.5 * wz))
    else:
        s = math.sin(0.5 * angle) / angle
        turn = (math.cos(0.5 * angle), s * wx, s * wy, s * wz)
    advanced[3:] = _quaternion_product(turn, _unit(X[3:].tolist()))
    return advanced
