"""What the two "plan, then follow" baselines (RRT + KDL, STOMP) share.

Both solve a goal configuration with a KDL-style Newton-Raphson IK, plan a
joint-space path from the current configuration to it, time-parameterize the
path within velocity and acceleration limits, and follow it at the control
rate with a joint-space feedback, ending with a task-space feedback that
settles on the pose. When the target moves (a nonzero target twist) they
track it with the resolved-rate law instead.

Pure functions (arrays in, arrays out):
    ``truncated_pseudoinverse``, ``kdl_newton_raphson_ik``,
    ``solve_goal_configuration``, ``time_parameterize``,
    ``path_following_velocity``, ``task_space_feedback_velocity``,
    ``tracking_velocity``.
Plus ``SphereChain`` (the arm's collision spheres with a vectorized forward
kinematics, for checking or costing many configurations at once),
``TimedPath`` and the common controller ``PlannedMotionController``.
"""

from __future__ import annotations

import bisect
import functools
import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointIndex

from hjb_drake.control import laws
from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.geometry.arm_spheres import ArmSpheres
from hjb_drake.geometry.reach import point_reach
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.sim.configs import SphereObstacle
from hjb_drake.systems.velocity_controller import (
    ControllerInput,
    ControllerOutput,
    JointVelocityController,
)
from hjb_drake.task_space import pose_error

# KDL's ChainIkSolverPos_NR defaults: iterations, twist tolerance, and the
# singular value below which ChainIkSolverVel_pinv sets 1/σ to zero.
KDL_MAX_ITERATIONS = 100
KDL_EPSILON = 1e-6
KDL_SINGULAR_VALUE_CUTOFF = 1e-5
# Up to this many configurations, SphereChain asks the plant for the body
# poses; beyond, its vectorized chain is faster.
_FEW_CONFIGURATIONS = 4


# --------------------------------------------------------------------------
# Newton-Raphson IK (KDL's ChainIkSolverPos_NR)
# --------------------------------------------------------------------------


def truncated_pseudoinverse(J, cutoff: float = KDL_SINGULAR_VALUE_CUTOFF) -> np.ndarray:
    """Returns J⁺ = V diag(1/σ_i) Uᵀ with 1/σ_i set to 0 where σ_i < cutoff.

    Args:
        J: a (6, n) Jacobian.
        cutoff: the truncation threshold (KDL's ``eps`` of
            ``ChainIkSolverVel_pinv``).

    Returns:
        The (n, 6) truncated pseudo-inverse.
    """
    U, s, Vt = np.linalg.svd(np.asarray(J, dtype=float), full_matrices=False)
    inverse_s = np.zeros_like(s)
    keep = s >= cutoff
    inverse_s[keep] = 1.0 / s[keep]
    return (Vt.T * inverse_s) @ U.T


@dataclass(frozen=True)
class IkResult:
    """The outcome of a Newton-Raphson IK solve."""

    # Joint positions (n,): the solution, or the last iterate on failure.
    q: np.ndarray
    # Whether every component of the twist error fell below the tolerance
    # (and, for solve_goal_configuration, the solution is within the limits).
    converged: bool
    # Iterations used (max_iterations on failure).
    iterations: int
    # The twist error Δ (6,) from FK(q) to the target at `q`: [v ; ω] in W.
    twist_error: np.ndarray


def kdl_newton_raphson_ik(
    pose_and_jacobian: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    X_r,
    q_seed,
    *,
    max_iterations: int = KDL_MAX_ITERATIONS,
    epsilon: float = KDL_EPSILON,
    singular_value_cutoff: float = KDL_SINGULAR_VALUE_CUTOFF,
) -> IkResult:
    """Solves FK(q) = X_r as Orocos KDL's ``ChainIkSolverPos_NR`` does.

    Up to ``max_iterations`` times: Δ = the twist from FK(q) to X_r
    (``[p_r - p ; rotvec(R_r Rᵀ)]``, i.e. -e), stop if every |Δ_i| <
    ``epsilon``, else q += J⁺Δ with the truncated-SVD pseudo-inverse. As in
    KDL the test comes before the step, so the last step is not checked.

    Args:
        pose_and_jacobian: q -> (X (7,), J_WE (6, n)).
        X_r: target pose (7,), [p ; q_wxyz].
        q_seed: initial guess (n,).
        max_iterations, epsilon, singular_value_cutoff: KDL's parameters.

    Returns:
        The IkResult (joint values are not wrapped or limited here).
    """
    q = np.array(q_seed, dtype=float)
    X_r = np.asarray(X_r, dtype=float)
    delta = np.full(6, np.inf)
    for iteration in range(max_iterations):
        X, J = pose_and_jacobian(q)
        delta = -pose_error(X, X_r)
        if np.all(np.abs(delta) < epsilon):
            return IkResult(q, True, iteration, delta)
        q = q + truncated_pseudoinverse(J, singular_value_cutoff) @ delta
        if not np.all(np.isfinite(q)):
            break
    if np.all(np.isfinite(q)):
        X, _ = pose_and_jacobian(q)
        delta = -pose_error(X, X_r)
    return IkResult(q, False, max_iterations, delta)


def wrap_into_limits(q, q_reference, lower, upper) -> np.ndarray | None:
    """Returns q shifted by whole turns, joint by joint, to the values nearest
    to ``q_reference`` inside [lower, upper]; None if a joint has none.

    Exact for revolute joints: q and q + 2πk give the same pose.
    """
    q = np.asarray(q, dtype=float)
    reference = np.asarray(q_reference, dtype=float)
    turns = np.round((reference - q) / (2.0 * np.pi))
    result = q + 2.0 * np.pi * turns
    for i in range(q.size):
        candidates = result[i] + 2.0 * np.pi * np.arange(-2, 3)
        inside = candidates[(candidates >= lower[i]) & (candidates <= upper[i])]
        if inside.size == 0:
            return None
        result[i] = inside[np.argmin(np.abs(inside - reference[i]))]
    return result


def solve_goal_configuration(
    kinematics: ArmKinematics,
    X_r,
    q_current,
    *,
    seed: int = 0,
    attempts: int = 8,
    perturbation: float = 0.3,
) -> IkResult:
    """The planners' goal configuration: KDL NR IK seeded from the current q,
    then from up to ``attempts`` Gaussian perturbations of it (std
    ``perturbation`` rad, ``numpy.random.default_rng(seed)``) if it fails.

    A converged solution is wrapped by whole turns to the values nearest to
    ``q_current`` inside the joint limits; one that cannot be counts as a
    failure.

    Returns:
        The first converged, in-limits IkResult, else the failed one from the
        current q.
    """
    q_current = np.asarray(q_current, dtype=float)
    lower, upper = kinematics.position_limits()
    rng = np.random.default_rng(seed)
    seeds = [q_current] + [
        q_current + rng.normal(0.0, perturbation, q_current.size)
        for _ in range(attempts)
    ]
    first = None
    for q_seed in seeds:
        result = kdl_newton_raphson_ik(kinematics.pose_and_jacobian, X_r, q_seed)
        first = first or result
        if not result.converged:
            continue
        wrapped = wrap_into_limits(result.q, q_current, lower, upper)
        if wrapped is not None:
            return IkResult(wrapped, True, result.iterations, result.twist_error)
    return IkResult(first.q, False, first.iterations, first.twist_error)


# --------------------------------------------------------------------------
# The collision spheres with a vectorized forward kinematics
# --------------------------------------------------------------------------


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


# --------------------------------------------------------------------------
# Time parameterization
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class TimedPath:
    """A joint path with a time law: q(t) moves along the straight segment
    between vertices j and j+1 with constant path acceleration, from path
    speed ``speeds[j]`` at ``times[j]`` to ``speeds[j+1]`` at ``times[j+1]``
    (path speed = joint-space Euclidean speed, rad/s)."""

    # Vertex times (M,), s; times[0] = 0.
    times: np.ndarray
    # Vertices (M, n), rad.
    positions: np.ndarray
    # Path speed at each vertex (M,), rad/s; zero at both ends.
    speeds: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    @property
    def start(self) -> np.ndarray:
        return self.positions[0].copy()

    @property
    def end(self) -> np.ndarray:
        return self.positions[-1].copy()

    @functools.cached_property
    def _vertex_lists(self) -> tuple[list, list]:
        # The vertex times and speeds as Python floats, for `sample` at one
        # time (a follower samples the path twice a control step).
        return self.times.tolist(), self.speeds.tolist()

    def sample(self, t) -> np.ndarray:
        """q at each time in t ((K,) -> (K, n); a scalar -> (n,)), held at the
        ends outside [0, duration]."""
        if isinstance(t, float | int) and self.positions.shape[0] > 1:
            return self._sample_at(float(t))
        scalar = np.ndim(t) == 0
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration)
        if self.positions.shape[0] == 1:
            q = np.repeat(self.positions, t.size, axis=0)
            return q[0] if scalar else q
        j = np.clip(
            np.searchsorted(self.times, t, side="right") - 1, 0, self.times.size - 2
        )
        dt = self.times[j + 1] - self.times[j]
        tau = t - self.times[j]
        accel = np.where(
            dt > 0, (self.speeds[j + 1] - self.speeds[j]) / np.where(dt > 0, dt, 1), 0
        )
        s = self.speeds[j] * tau + 0.5 * accel * tau * tau
        delta = self.positions[j + 1] - self.positions[j]
        length = np.linalg.norm(delta, axis=1)
        fraction = np.where(length > 0, s / np.where(length > 0, length, 1.0), 0.0)
        q = self.positions[j] + np.clip(fraction, 0.0, 1.0)[:, None] * delta
        return q[0] if scalar else q

    def _sample_at(self, t: float) -> np.ndarray:
        """`sample` at one time, in Python floats where the array path works
        on one-element arrays: the same operations in the same order, so the
        same numbers (tests/test_baseline_rrt_kdl.py compares them)."""
        times, speeds = self._vertex_lists
        t = min(max(t, 0.0), times[-1])
        j = min(max(bisect.bisect_right(times, t) - 1, 0), len(times) - 2)
        dt = times[j + 1] - times[j]
        tau = t - times[j]
        accel = (speeds[j + 1] - speeds[j]) / dt if dt > 0 else 0.0
        s = speeds[j] * tau + 0.5 * accel * tau * tau
        # (The segment as a one-row array: its length is the array path's
        # row reduction.)
        delta = self.positions[j + 1 : j + 2] - self.positions[j : j + 1]
        length = float(np.sqrt(np.add.reduce(delta * delta, axis=1))[0])
        fraction = s / length if length > 0 else 0.0
        return self.positions[j] + min(max(fraction, 0.0), 1.0) * delta[0]


def densify_path(waypoints, max_step: float) -> np.ndarray:
    """Subdivides every segment of a joint polyline into equal pieces no
    longer than ``max_step`` (rad, Euclidean); the original vertices stay, so
    the polyline itself is unchanged."""
    waypoints = np.asarray(waypoints, dtype=float)
    points = [waypoints[0]]
    for a, b in itertools.pairwise(waypoints):
        length = float(np.linalg.norm(b - a))
        if length == 0.0:
            continue
        pieces = max(1, int(np.ceil(length / max_step)))
        for k in range(1, pieces + 1):
            points.append(a + (b - a) * (k / pieces))
    return np.array(points)


def time_parameterize(
    waypoints,
    velocity_limits,
    acceleration_limits,
    *,
    max_step: float = 0.01,
    period: float | None = None,
) -> TimedPath:
    """Times a joint polyline within joint velocity and acceleration limits.

    The polyline is subdivided into pieces of at most ``max_step`` rad; the
    path speed ṡ at each vertex is capped by the velocity limits of the
    adjacent pieces (ṡ |d_i| <= v_i, d the unit direction), by the corner
    (the direction change Δd over a piece of length h needs ṡ² |Δd_i| / h <=
    a_i, and, with a control ``period`` T, ṡ |Δd_i| / T <= a_i: a follower
    sampling at T sees the corner as a velocity step within one period) and
    by zero at both ends; a forward and a backward pass then apply
    the tangential acceleration limit (ṡ_{j+1}² <= ṡ_j² + 2 a_s h with a_s =
    min_i a_i / |d_i|), and each piece takes 2h / (ṡ_j + ṡ_{j+1}).

    Args:
        waypoints: (M, n) joint positions, the path's vertices.
        velocity_limits: (n,) rad/s, positive.
        acceleration_limits: (n,) rad/s², positive.
        max_step: the longest piece, rad.
        period: the follower's sampling period, s (None: no corner term for
            it).

    Returns:
        The TimedPath (a single vertex, duration 0, when the path has no
        length).
    """
    points = densify_path(waypoints, max_step)
    v = np.asarray(velocity_limits, dtype=float)
    a = np.asarray(acceleration_limits, dtype=float)
    if points.shape[0] < 2:
        return TimedPath(np.zeros(1), points[:1].copy(), np.zeros(1))
    delta = np.diff(points, axis=0)
    lengths = np.linalg.norm(delta, axis=1)
    directions = delta / lengths[:, None]
    with np.errstate(divide="ignore"):
        speed_cap = np.min(v / np.abs(directions), axis=1)  # per piece
        accel_cap = np.min(a / np.abs(directions), axis=1)
    cap = np.empty(points.shape[0])
    cap[0] = cap[-1] = 0.0
    turn = np.abs(directions[1:] - directions[:-1])  # (M-2, n)
    h = 0.5 * (lengths[1:] + lengths[:-1])
    with np.errstate(divide="ignore"):
        corner_cap = np.min(np.sqrt(a * h[:, None] / turn), axis=1)
        if period is not None:
            corner_cap = np.minimum(corner_cap, np.min(a * period / turn, axis=1))
    cap[1:-1] = np.minimum(np.minimum(speed_cap[1:], speed_cap[:-1]), corner_cap)
    return _profile(points, lengths, cap, accel_cap)


def _profile(points, lengths, cap, accel_cap) -> TimedPath:
    """The forward-backward pass: the fastest vertex speeds under the caps
    and the tangential acceleration limit, and the times they give."""
    speeds = cap.copy()
    for j in range(lengths.size):
        speeds[j + 1] = min(
            speeds[j + 1], np.sqrt(speeds[j] ** 2 + 2.0 * accel_cap[j] * lengths[j])
        )
    for j in range(lengths.size - 1, -1, -1):
        speeds[j] = min(
            speeds[j], np.sqrt(speeds[j + 1] ** 2 + 2.0 * accel_cap[j] * lengths[j])
        )
    durations = 2.0 * lengths / (speeds[:-1] + speeds[1:])
    times = np.concatenate([[0.0], np.cumsum(durations)])
    return TimedPath(times, points, speeds)


# --------------------------------------------------------------------------
# Per-tick laws
# --------------------------------------------------------------------------


def path_following_velocity(
    path: TimedPath, tau: float, q, period: float, feedback_gain: float
) -> np.ndarray:
    """u = (q_p(τ + T) - q_p(τ))/T + k (q_p(τ) - q): the timed path's finite-
    difference velocity over the next period plus a joint-space feedback."""
    q_now = path.sample(tau)
    q_next = path.sample(tau + period)
    return (q_next - q_now) / period + feedback_gain * (
        q_now - np.asarray(q, dtype=float)
    )


def task_space_feedback_velocity(J, e, gain: float) -> np.ndarray:
    """u = -J⁺ K e with K = gain·I and J⁺ the damped pseudo-inverse of
    ``hjb_drake.control.laws``: the end-of-path law that settles on the pose."""
    return -gain * (laws.damped_pseudoinverse(J) @ np.asarray(e, dtype=float))


def tracking_velocity(J, e, twist, gain: float) -> np.ndarray:
    """u = J⁺(Ẋ_r - K e), K = gain·I: resolved-rate tracking of a moving
    target (e = X ⊖ X_r, so the feedback is -K e)."""
    command = np.asarray(twist, dtype=float) - gain * np.asarray(e, dtype=float)
    return laws.damped_pseudoinverse(J) @ command


# --------------------------------------------------------------------------
# The common controller
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class MotionPlan:
    """A plan from the current configuration to a goal pose."""

    # The target pose it was planned for (7,).
    X_r: np.ndarray
    # Start and goal configurations (n,).
    q_start: np.ndarray
    q_goal: np.ndarray
    # The goal IK.
    ik: IkResult
    # The planner's joint waypoints (M, n) before time parameterization.
    waypoints: np.ndarray
    # The timed path the follower runs.
    path: TimedPath
    # What the planner reports ("exact", "no goal", "fallback: ...").
    status: str
    # Wall-clock seconds of IK + planning + timing.
    planning_time: float
    # Planner-specific details (cost history, clearances, ...).
    details: dict = field(default_factory=dict)


@dataclass(frozen=True)
class FollowerMemory:
    """What a planned-motion controller carries between ticks."""

    # The plan being followed.
    plan: MotionPlan
    # Simulation time at which the plan started, s.
    t_start: float


class PlannedMotionController(JointVelocityController):
    """Plan once, then follow (shared by RRT + KDL and STOMP).

    Per tick: with a nonzero target twist, resolved-rate tracking
    u = J⁺(Ẋ_r - K_t e). Otherwise, at the first tick (or when the target
    pose changes by more than ``replan_tolerance``) the goal configuration is
    solved (``solve_goal_configuration``), the subclass's ``plan_path``
    gives joint waypoints, and ``time_parameterize`` times them within
    scaled limits; the plan is kept as memory and followed with
    ``path_following_velocity``; after its end, ``task_space_feedback_velocity``
    settles on the pose. When the IK fails, the controller falls back to the
    task-space feedback from the start.

    The gain: the timed path uses velocity limits min(1, gain·velocity_fraction)
    times the joint limits and accelerations gain²·acceleration, so its
    duration scales as 1/gain (until the velocity limits bind); the feedback
    gains scale with gain (capped at 0.5/period for a stable sampled loop).

    Args:
        kinematics: the end-effector kinematics.
        obstacles: sphere obstacles.
        spheres: the arm's collision spheres.
        period: control period, s.
        gain: the speed scale.
        velocity_fraction: fraction of the velocity limits at gain 1.
        acceleration: joint acceleration limit at gain 1, rad/s².
        feedback_gain: joint and end-of-path task-space feedback at gain 1, 1/s.
        tracking_gain: tracking feedback at gain 1, 1/s.
        path_step: longest piece of the timed path, rad.
        seed: the random seed (IK perturbations, the planner's sampling).
        ik_attempts: perturbed IK retries after the first.
        ik_perturbation: their standard deviation, rad.
        replan_tolerance: a target pose change (norm of X_r ⊖ X_r,planned)
            above which the controller plans again.
    """

    __slots__ = ()

    # (Its memory, a frozen dataclass, is replaced when it plans again, never
    # changed in place.)
    memory_is_immutable = True

    def __init__(
        self,
        config,
        kinematics: ArmKinematics,
        obstacles: list[SphereObstacle],
        spheres: ArmSpheres,
        *,
        period: float = DEFAULT_CONTROL_PERIOD,
    ):
        """Args: `config` is a planner config (RrtKdlConfig or StompConfig:
        gain, velocity_fraction, acceleration, feedback_gain,
        tracking_gain, path_step, seed, ik_attempts, ik_perturbation,
        replan_tolerance), then the kinematics, obstacles and arm spheres, and
        the control period."""
        super().__init__(kinematics, period=period, initial_memory=None)
        gain = float(config.gain)
        if gain <= 0.0:
            raise ValueError(f"gain must be positive, got {gain}")
        self._config = config
        self._obstacles = list(obstacles)
        self._spheres = spheres
        self._chain = SphereChain(kinematics.plant, spheres, self._obstacles)
        self._gain = gain
        self._path_velocity_limits = (
            min(1.0, gain * config.velocity_fraction) * self.velocity_limits
        )
        self._path_acceleration_limits = np.full(
            self._n, gain * gain * float(config.acceleration)
        )
        stable = 0.5 / self.period
        self._feedback_gain = min(gain * float(config.feedback_gain), stable)
        self._tracking_gain = min(gain * float(config.tracking_gain), stable)
        self._path_step = float(config.path_step)
        self._seed = int(config.seed)
        self._ik_attempts = int(config.ik_attempts)
        self._ik_perturbation = float(config.ik_perturbation)
        self._replan_tolerance = float(config.replan_tolerance)

    @property
    def config(self):
        return self._config

    @property
    def obstacles(self) -> list[SphereObstacle]:
        return list(self._obstacles)

    @property
    def sphere_chain(self) -> SphereChain:
        return self._chain

    @property
    def path_velocity_limits(self) -> np.ndarray:
        return self._path_velocity_limits.copy()

    @property
    def path_acceleration_limits(self) -> np.ndarray:
        return self._path_acceleration_limits.copy()

    def plan_path(
        self, q_start: np.ndarray, q_goal: np.ndarray
    ) -> tuple[np.ndarray, str, dict]:
        """The subclass's planner: joint waypoints (M, n) from q_start to
        q_goal, a status string and a dict of details."""
        raise NotImplementedError

    def plan_motion(self, q, X_r) -> MotionPlan:
        """IK, planning and timing from q to the pose X_r (the first-tick
        work, exposed for tests and benchmarks)."""
        start = time.perf_counter()
        q = np.asarray(q, dtype=float)
        X_r = np.asarray(X_r, dtype=float)
        ik = solve_goal_configuration(
            self.kinematics,
            X_r,
            q,
            seed=self._seed,
            attempts=self._ik_attempts,
            perturbation=self._ik_perturbation,
        )
        if ik.converged:
            waypoints, status, details = self.plan_path(q, ik.q)
        else:
            waypoints, status, details = q[None, :], "no goal (IK failed)", {}
        path = time_parameterize(
            waypoints,
            self._path_velocity_limits,
            self._path_acceleration_limits,
            max_step=self._path_step,
            period=self.period,
        )
        return MotionPlan(
            X_r=X_r,
            q_start=q,
            q_goal=ik.q if ik.converged else q,
            ik=ik,
            waypoints=np.asarray(waypoints, dtype=float),
            path=path,
            status=status,
            planning_time=time.perf_counter() - start,
            details=details,
        )

    def compute(self, step: ControllerInput, memory) -> ControllerOutput:
        # (A list's `any`: numpy's costs more than the 6-vector.)
        if any(step.twist.tolist()):
            u = tracking_velocity(step.J, step.e, step.twist, self._tracking_gain)
            return ControllerOutput(
                velocity=u, memory=None, value=0.5 * float(step.e @ step.e)
            )
        # A target that moved more than the tolerance is planned for anew
        # (the target the plan was made for, the same numbers: no error to
        # compute at every tick).
        if memory is None or (
            step.X_r.tolist() != memory.plan.X_r.tolist()
            and np.linalg.norm(pose_error(step.X_r, memory.plan.X_r))
            > self._replan_tolerance
        ):
            memory = FollowerMemory(self.plan_motion(step.q, step.X_r), step.t)
        plan = memory.plan
        tau = step.t - memory.t_start
        if plan.ik.converged and tau < plan.path.duration:
            u = path_following_velocity(
                plan.path, tau, step.q, self.period, self._feedback_gain
            )
        else:
            u = task_space_feedback_velocity(step.J, step.e, self._feedback_gain)
        return ControllerOutput(
            velocity=u, memory=memory, value=0.5 * float(step.e @ step.e)
        )
