"""The arm's collision spheres with a forward kinematics vectorized over
many configurations (``SphereChain``), and a clearance verdict that mostly
decides from a bound (``ClearanceCheck``): what a joint-space planner or a
trajectory optimizer checks or costs many configurations with."""

from __future__ import annotations

from typing import Any

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointIndex

from hjb_drake.geometry.arm_spheres import ArmSpheres
from hjb_drake.geometry.reach import point_reach
from hjb_drake.sim.configs import SphereObstacle

# Up to this many configurations, SphereChain asks the plant for the body
# poses; beyond, its vectorized chain is faster.
_FEW_CONFIGURATIONS = 4


def _rotations_about(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rotation matrices (B, 3, 3) about a unit axis by each angle."""
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    s = np.sin(angles)[:, None, None]
    c = np.cos(angles)[:, None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def _rows(indices: np.ndarray):
    """`indices` (sorted) as a slice when they are consecutive, else as
    they are: the same rows either way."""
    if indices.size and np.array_equal(
        indices, np.arange(indices[0], indices[0] + indices.size)
    ):
        return slice(int(indices[0]), int(indices[0]) + indices.size)
    return indices


class SphereChain:
    """The arm's collision spheres (``ArmSpheres``) with a forward
    kinematics vectorized over many configurations.

    Each sphere is attached to the child body of the last joint that moves
    it (read from its Jacobian), at the body-frame point found at a
    reference configuration; the chain of revolute joints is read from the
    plant. The result is checked against ``ArmSpheres.centers`` at two
    configurations when built.

    Args:
        plant: the arm's finalized plant (a serial chain of revolute joints).
        spheres: the arm's collision spheres.
        obstacles: sphere obstacles the clearances are measured to.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        spheres: ArmSpheres,
        obstacles: list[SphereObstacle] | None = None,
    ):
        # A private scratch context, fully overwritten on every use.
        context = plant.CreateDefaultContext()
        self._plant = plant
        self._context = context
        n = plant.num_positions()
        self._n = n
        self._radii = spheres.radii
        obstacles = list(obstacles or [])
        self._obstacle_centers = np.array(
            [o.center for o in obstacles], dtype=float
        ).reshape(-1, 3)
        self._obstacle_radii = np.array([o.radius for o in obstacles], dtype=float)

        # The revolute joints in chain order, as (position index, parent body
        # index, child body index, X_PF, axis in F, X_CM).
        joints = []
        for i in range(plant.num_joints()):
            joint = plant.get_joint(JointIndex(i))
            if joint.num_positions() == 0:
                continue
            if joint.type_name() != "revolute":
                raise ValueError(f"SphereChain: joint {joint.name()} is not revolute")
            joints.append(joint)
        children = {joint.child_body().index(): joint for joint in joints}
        ordered, placed = [], set()
        while len(ordered) < len(joints):
            progress = False
            for joint in joints:
                parent = joint.parent_body().index()
                if joint.index() in placed:
                    continue
                if parent in children and children[parent].index() not in placed:
                    continue
                ordered.append(joint)
                placed.add(joint.index())
                progress = True
            if not progress:
                raise ValueError("SphereChain: the joints do not form a tree")
        self._joints = [
            (
                joint.position_start(),
                joint.parent_body().index(),
                joint.child_body().index(),
                joint.frame_on_parent().GetFixedPoseInBodyFrame().GetAsMatrix4(),
                np.asarray(joint.revolute_axis(), dtype=float),
                joint.frame_on_child()
                .GetFixedPoseInBodyFrame()
                .inverse()
                .GetAsMatrix4(),
            )
            for joint in ordered
        ]
        # Poses of the bodies no joint moves (welded to the world).
        q_ref = np.linspace(0.3, -0.4, n) + 0.1
        plant.SetPositions(context, q_ref)
        self._fixed_poses = {}
        for joint in ordered:
            parent = joint.parent_body()
            if parent.index() not in children:
                self._fixed_poses[parent.index()] = plant.EvalBodyPoseInWorld(
                    context, parent
                ).GetAsMatrix4()

        # Attach each sphere to the child body of the last joint that moves it.
        sphere_set = spheres.at(q_ref)
        moved_by = np.abs(sphere_set.jacobians).max(axis=1) > 1e-12  # (m, n)
        child_of_position = {j[0]: j[2] for j in self._joints}
        body_poses = self._body_poses(q_ref[None, :])
        self._sphere_bodies = []
        self._sphere_points = np.zeros((self._radii.size, 3))
        self._fixed_centers = {}
        for b, moved in enumerate(moved_by):
            columns = np.flatnonzero(moved)
            if columns.size == 0:
                self._sphere_bodies.append(None)
                self._fixed_centers[b] = sphere_set.centers[b]
                continue
            body = child_of_position[int(columns[-1])]
            X = body_poses[body][0]
            self._sphere_bodies.append(body)
            self._sphere_points[b] = X[:3, :3].T @ (sphere_set.centers[b] - X[:3, 3])
        # Spheres grouped by body: (body, sphere indices, body-frame points).
        bodies = [
            body for body in dict.fromkeys(self._sphere_bodies) if body is not None
        ]
        # (A group's rows are a slice where its spheres are consecutive, as
        # ArmSpheres lists them link by link: a slice assigns faster.)
        self._groups = []
        for body in bodies:
            indices = np.array(
                [b for b, owner in enumerate(self._sphere_bodies) if owner == body]
            )
            self._groups.append(
                (
                    body,
                    plant.get_body(body),
                    _rows(indices),
                    self._sphere_points[indices].T.copy(),
                )
            )
        self._fixed_indices = np.array(sorted(self._fixed_centers), dtype=int)
        self._fixed_points = np.array(
            [self._fixed_centers[b] for b in self._fixed_indices]
        ).reshape(-1, 3)
        self._reach = self._joint_reach()
        for q_check in (q_ref, -0.7 * q_ref + 0.5):
            expected = spheres.centers(q_check)
            batch = np.repeat(q_check[None, :], _FEW_CONFIGURATIONS + 1, axis=0)
            error = np.maximum(
                np.abs(self.centers(q_check)[0] - expected),
                np.abs(self.centers(batch)[0] - expected),
            )
            if error.max() > 1e-9:
                raise ValueError(
                    f"SphereChain does not reproduce ArmSpheres ({error.max():.3g} m)"
                )

    def _joint_reach(self) -> np.ndarray:
        reach = np.zeros((self._radii.size, self._n))
        for b, body in enumerate(self._sphere_bodies):
            if body is not None:
                distance = float(np.linalg.norm(self._sphere_points[b]))
                row = point_reach(self._plant, body, distance)
                if row is None:
                    raise ValueError(
                        "SphereChain: a joint is neither revolute nor welded"
                    )
                reach[b] = row
        return reach

    @property
    def joint_reach(self) -> np.ndarray:
        """ρ (m, n): sphere i's centre is never farther than ρ_ij from joint
        j's axis (``hjb_drake.geometry.reach.point_reach``), so a joint
        motion Δq moves it by at most Σ_j ρ_ij |Δq_j| (along the straight
        joint line) and its clearance changes by no more than that."""
        return self._reach.copy()

    @property
    def radii(self) -> np.ndarray:
        return self._radii.copy()

    @property
    def num_obstacles(self) -> int:
        return self._obstacle_radii.size

    def _body_poses(self, Q: np.ndarray) -> dict[Any, np.ndarray]:
        batch = Q.shape[0]
        poses = {
            body: np.broadcast_to(X, (batch, 4, 4))
            for body, X in self._fixed_poses.items()
        }
        for index, parent, child, X_PF, axis, X_MC in self._joints:
            R = np.zeros((batch, 4, 4))
            R[:, :3, :3] = _rotations_about(axis, Q[:, index])
            R[:, 3, 3] = 1.0
            poses[child] = poses[parent] @ X_PF @ R @ X_MC
        return poses

    def centers(self, Q) -> np.ndarray:
        """Sphere centres in W (B, m, 3) for configurations Q (B, n)."""
        Q = np.asarray(Q, dtype=float).reshape(-1, self._n)
        if Q.shape[0] <= _FEW_CONFIGURATIONS:
            return np.array([self._centers_by_plant(q) for q in Q])
        poses = self._body_poses(Q)
        centers = np.empty((Q.shape[0], self._radii.size, 3))
        centers[:, self._fixed_indices] = self._fixed_points
        for body, _, rows, points in self._groups:
            X = poses[body]
            centers[:, rows] = (
                np.swapaxes(X[:, :3, :3] @ points, 1, 2) + X[:, None, :3, 3]
            )
        return centers

    def _centers_by_plant(self, q: np.ndarray) -> np.ndarray:
        """One configuration's centres from the plant's body poses (faster
        than the vectorized chain for a single configuration)."""
        self._plant.SetPositions(self._context, q)
        centers = np.empty((self._radii.size, 3))
        centers[self._fixed_indices] = self._fixed_points
        for _, body, rows, points in self._groups:
            X = self._plant.EvalBodyPoseInWorld(self._context, body).GetAsMatrix34()
            centers[rows] = (X[:, :3] @ points + X[:, 3:]).T
        return centers

    def _pair_clearances(self, centers: np.ndarray) -> np.ndarray:
        """The clearance of every sphere-obstacle pair (..., m, k) from the
        sphere centres (..., m, 3): centre distance less both radii."""
        offsets = centers[..., :, None, :] - self._obstacle_centers
        # (np.linalg.norm's own arithmetic, without its wrapper.)
        distances = np.sqrt(np.add.reduce(offsets * offsets, axis=-1))
        return distances - self._radii[:, None] - self._obstacle_radii

    def sphere_clearances(self, Q) -> np.ndarray:
        """Each sphere's clearance to its nearest obstacle (B, m), m: the
        distance between surfaces, negative when they overlap; +inf with no
        obstacles."""
        Q = np.asarray(Q, dtype=float).reshape(-1, self._n)
        if self.num_obstacles == 0:
            return np.full((Q.shape[0], self._radii.size), np.inf)
        return self._pair_clearances(self.centers(Q)).min(axis=2)

    def min_clearance(self, Q) -> np.ndarray:
        """The arm's clearance (B,) at each configuration: min over spheres."""
        return self.sphere_clearances(Q).min(axis=1)

    def sphere_clearances_at(self, q) -> np.ndarray:
        """``sphere_clearances`` of one configuration q (n,): (m,)."""
        q = np.asarray(q, dtype=float).reshape(self._n)
        if self.num_obstacles == 0:
            return np.full(self._radii.size, np.inf)
        return self._pair_clearances(self._centers_by_plant(q)).min(axis=1)

    def min_clearance_at(self, q) -> float:
        """``min_clearance`` of one configuration q (n,): the same number,
        without the batch's overhead."""
        return float(self.sphere_clearances_at(q).min())


class ClearanceCheck:
    """Whether a configuration keeps a clearance: ``chain.min_clearance_at(q)
    >= floor``, the same verdict, mostly without computing the clearance.

    It keeps the sphere clearances of the last configuration it computed
    (the anchor, first `q_anchor`). A sphere's clearance changes by at most
    its displacement, and that is at most ``Σ_j ρ_ij |Δq_j|``
    (``SphereChain.joint_reach``); so when even the bounds from the anchor
    leave the floor on one side (by more than `slack`, m, far above the
    rounding of the computed clearance) that is the verdict, and otherwise
    the clearance is computed and becomes the anchor. A planner checking
    nearby states (along an edge, about a sample) mostly decides from the
    bound.
    """

    def __init__(self, chain: SphereChain, q_anchor, slack: float = 1e-9):
        self._chain = chain
        self._reach = chain.joint_reach
        self._slack = float(slack)
        self._anchor = np.array(q_anchor, dtype=float)
        self._clearances = chain.sphere_clearances_at(self._anchor)
        # How many verdicts were computed, and how many came from the bound.
        self.computed = 0
        self.bounded = 0

    def __call__(self, q: np.ndarray, floor: float) -> bool:
        moved = self._reach @ np.abs(q - self._anchor)
        if (self._clearances - moved).min() > floor + self._slack:
            self.bounded += 1
            return True
        if (self._clearances + moved).min() < floor - self._slack:
            self.bounded += 1
            return False
        self.computed += 1
        self._anchor = np.array(q, dtype=float)
        self._clearances = self._chain.sphere_clearances_at(self._anchor)
        return float(self._clearances.min()) >= floor
