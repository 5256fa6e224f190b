"""The arm's kinematic chain as arrays, and its pose and Jacobian compiled.

For the controllers' per-tick path in one compiled call (issue 15;
``hjb_drake.control.hjb_kernel``). ``SerialChain`` reads a
plant's chain from the world to a frame once (each joint's fixed
transforms, its axis, its velocity index); ``pose_and_jacobian`` is the
forward kinematics and the geometric Jacobian of that chain, compiled with
numba, the same numbers as ``ArmKinematics.pose_and_jacobian`` to
rounding. The plant stays the definition of the arm: the chain is read
from it, never written by hand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JointIndex

from hjb_drake.compiled import compiled


@dataclass(frozen=True)
class SerialChain:
    """The chain from the world to an end frame E, as the kernels take it.

    Per joint j from the world out: ``fixed[j] = (X_PF, X_MC)`` (J, 2, 4,
    4), the joint's frame F on its parent body P and the child body C in
    the joint's frame M; ``axes[j]`` its axis in F (zeros for a weld),
    ``velocity[j]`` its velocity index (-1 for a weld) and ``bodies[j]``
    the index of its child body C. ``X_CE`` (4, 4) is E in the last body.
    """

    fixed: np.ndarray
    axes: np.ndarray
    velocity: np.ndarray
    X_CE: np.ndarray
    bodies: np.ndarray

    @staticmethod
    def from_plant(
        plant: MultibodyPlant, end_frame: Frame | str = "tool0", p_TE=(0.0, 0.0, 0.0)
    ) -> SerialChain:
        """Reads the chain to `end_frame` (a frame or its name; translated
        by `p_TE`, in that frame) from a finalized plant whose joints on it
        are revolute joints and welds, each revolute joint's position at its
        velocity's index.

        Raises:
            ValueError: naming the joint the chain cannot take.
        """
        if isinstance(end_frame, str):
            end_frame = plant.GetFrameByName(end_frame)
        if plant.num_positions() != plant.num_velocities():
            raise ValueError(
                "SerialChain needs as many positions as velocities, got "
                f"{plant.num_positions()} and {plant.num_velocities()}"
            )
        joint_of = {}
        for index in range(plant.num_joints()):
            joint = plant.get_joint(JointIndex(index))
            joint_of[joint.child_body().index()] = joint
        joints = []
        body = end_frame.body()
        while body.index() in joint_of:
            joint = joint_of[body.index()]
            joints.append(joint)
            body = joint.parent_body()
        joints.reverse()
        fixed = np.empty((len(joints), 2, 4, 4))
        axes = np.zeros((len(joints), 3))
        velocity = np.full(len(joints), -1, dtype=np.int64)
        bodies = np.array([int(joint.child_body().index()) for joint in joints])
        for j, joint in enumerate(joints):
            fixed[j, 0] = (
                joint.frame_on_parent().GetFixedPoseInBodyFrame().GetAsMatrix4()
            )
            fixed[j, 1] = (
                joint.frame_on_child()
                .GetFixedPoseInBodyFrame()
                .inverse()
                .GetAsMatrix4()
            )
            if joint.type_name() == "revolute":
                if joint.position_start() != joint.velocity_start():
                    raise ValueError(
                        f"SerialChain needs {joint.name()}'s position and velocity "
                        "at one index"
                    )
                axes[j] = joint.revolute_axis()
                velocity[j] = joint.velocity_start()
            elif joint.num_velocities() != 0:
                raise ValueError(
                    f"SerialChain takes revolute joints and welds; {joint.name()} "
                    f"is a {joint.type_name()} joint"
                )
        X_CE = end_frame.GetFixedPoseInBodyFrame().GetAsMatrix4()
        X_CE[:3, 3] += X_CE[:3, :3] @ np.asarray(p_TE, dtype=float).reshape(3)
        return SerialChain(fixed, axes, velocity, X_CE, bodies.astype(np.int64))

    def link_of(self, body_index) -> int:
        """The position on the chain of the joint whose child is the body
        `body_index` (an int or ``BodyIndex``), -1 if the body is not on
        the chain."""
        found = np.flatnonzero(self.bodies == int(body_index))
        return int(found[0]) if found.size else -1

    def pose_and_jacobian(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Returns (X, J) at q: X = [p ; quaternion wxyz] (7,), J = [Jv ; Jw]
        (6, n) in W, as ``ArmKinematics.pose_and_jacobian``."""
        X = np.empty(7)
        J = np.zeros((6, len(q)))
        pose_and_jacobian(
            np.asarray(q, dtype=float),
            self.fixed,
            self.axes,
            self.velocity,
            self.X_CE,
            X,
            J,
        )
        return X, J


@compiled
def _times(A, B):
    # A @ B for 4 x 4 transforms (numba's `@` would need scipy's BLAS).
    C = np.empty((4, 4))
    for i in range(4):
        for j in range(4):
            C[i, j] = (
                A[i, 0] * B[0, j]
                + A[i, 1] * B[1, j]
                + A[i, 2] * B[2, j]
                + A[i, 3] * B[3, j]
            )
    return C


@compiled
def _rotation(axis, angle):
    # The rotation by `angle` about the unit `axis` (Rodrigues), as 4 x 4.
    c, s = math.cos(angle), math.sin(angle)
    x, y, z = axis[0], axis[1], axis[2]
    t = 1.0 - c
    T = np.zeros((4, 4))
    T[0, 0] = c + x * x * t
    T[0, 1] = x * y * t - z * s
    T[0, 2] = x * z * t + y * s
    T[1, 0] = y * x * t + z * s
    T[1, 1] = c + y * y * t
    T[1, 2] = y * z * t - x * s
    T[2, 0] = z * x * t - y * s
    T[2, 1] = z * y * t + x * s
    T[2, 2] = c + z * z * t
    T[3, 3] = 1.0
    return T


@compiled
def _quaternion(T, out):
    # The unit quaternion (w, x, y, z) of T's rotation block, w >= 0
    # (Shepperd's branches: the largest of the four candidates).
    trace = T[0, 0] + T[1, 1] + T[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        w = 0.25 * s
        x = (T[2, 1] - T[1, 2]) / s
        y = (T[0, 2] - T[2, 0]) / s
        z = (T[1, 0] - T[0, 1]) / s
    elif T[0, 0] > T[1, 1] and T[0, 0] > T[2, 2]:
        s = 2.0 * math.sqrt(1.0 + T[0, 0] - T[1, 1] - T[2, 2])
        w = (T[2, 1] - T[1, 2]) / s
        x = 0.25 * s
        y = (T[0, 1] + T[1, 0]) / s
        z = (T[0, 2] + T[2, 0]) / s
    elif T[1, 1] > T[2, 2]:
        s = 2.0 * math.sqrt(1.0 + T[1, 1] - T[0, 0] - T[2, 2])
        w = (T[0, 2] - T[2, 0]) / s
        x = (T[0, 1] + T[1, 0]) / s
        y = 0.25 * s
        z = (T[1, 2] + T[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + T[2, 2] - T[0, 0] - T[1, 1])
        w = (T[1, 0] - T[0, 1]) / s
        x = (T[0, 2] + T[2, 0]) / s
        y = (T[1, 2] + T[2, 1]) / s
        z = 0.25 * s
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    out[0], out[1], out[2], out[3] = w, x, y, z


@compiled
def pose_and_jacobian(q, fixed, axes, velocity, X_CE, X_out, J_out):
    """Writes the end frame's pose [p ; wxyz] (7,) into `X_out` and its
    geometric Jacobian [Jv ; Jw] (6, n), in W, into the chain's columns of
    `J_out` (the others are left as they are: give zeros), at q (the arrays
    of a ``SerialChain``)."""
    T = np.eye(4)
    origins = np.zeros((fixed.shape[0], 3))
    for j in range(fixed.shape[0]):
        T = _times(T, fixed[j, 0])
        v = velocity[j]
        if v >= 0:
            for i in range(3):
                J_out[3 + i, v] = (
                    T[i, 0] * axes[j, 0] + T[i, 1] * axes[j, 1] + T[i, 2] * axes[j, 2]
                )
                origins[j, i] = T[i, 3]
            T = _times(T, _rotation(axes[j], q[v]))
        T = _times(T, fixed[j, 1])
    T = _times(T, X_CE)
    # A revolute joint's column: [ω × (p_E − o) ; ω], ω its axis in W
    # through its origin o.
    for j in range(fixed.shape[0]):
        v = velocity[j]
        if v < 0:
            continue
        wx, wy, wz = J_out[3, v], J_out[4, v], J_out[5, v]
        rx = T[0, 3] - origins[j, 0]
        ry = T[1, 3] - origins[j, 1]
        rz = T[2, 3] - origins[j, 2]
        J_out[0, v] = wy * rz - wz * ry
        J_out[1, v] = wz * rx - wx * rz
        J_out[2, v] = wx * ry - wy * rx
    X_out[0], X_out[1], X_out[2] = T[0, 3], T[1, 3], T[2, 3]
    _quaternion(T, X_out[3:])


@compiled
def points_and_jacobians(q, fixed, axes, velocity, links, points, centers_out, J_out):
    """Writes the positions in W (m, 3) of points fixed to the chain's
    bodies into `centers_out` and their translational Jacobians (m, 3, n),
    in W, into the chain's columns of `J_out` (give zeros), at q: point i
    is ``points[i]`` (3,) in the child body of the chain's joint
    ``links[i]`` (``SerialChain.link_of``). The arrays are a
    ``SerialChain``'s."""
    count = fixed.shape[0]
    # Each body's pose in W, and each revolute joint's axis and origin in W.
    bodies = np.empty((count, 4, 4))
    joint_axes = np.zeros((count, 3))
    origins = np.zeros((count, 3))
    T = np.eye(4)
    for j in range(count):
        T = _times(T, fixed[j, 0])
        v = velocity[j]
        if v >= 0:
            for i in range(3):
                joint_axes[j, i] = (
                    T[i, 0] * axes[j, 0] + T[i, 1] * axes[j, 1] + T[i, 2] * axes[j, 2]
                )
                origins[j, i] = T[i, 3]
            T = _times(T, _rotation(axes[j], q[v]))
        T = _times(T, fixed[j, 1])
        bodies[j] = T
    for b in range(points.shape[0]):
        B = bodies[links[b]]
        x, y, z = points[b, 0], points[b, 1], points[b, 2]
        for i in range(3):
            centers_out[b, i] = B[i, 0] * x + B[i, 1] * y + B[i, 2] * z + B[i, 3]
        # A revolute joint inboard of the body moves the point along
        # ω × (p − o), ω its axis in W through its origin o.
        for j in range(links[b] + 1):
            v = velocity[j]
            if v < 0:
                continue
            wx, wy, wz = joint_axes[j, 0], joint_axes[j, 1], joint_axes[j, 2]
            rx = centers_out[b, 0] - origins[j, 0]
            ry = centers_out[b, 1] - origins[j, 1]
            rz = centers_out[b, 2] - origins[j, 2]
            J_out[b, 0, v] = wy * rz - wz * ry
            J_out[b, 1, v] = wz * rx - wx * rz
            J_out[b, 2, v] = wx * ry - wy * rx
