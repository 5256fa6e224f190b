"""What the two "plan, then follow" baselines (RRT + KDL, STOMP) share.

Both solve a goal configuration with a KDL-style Newton-Raphson IK, plan a
joint-space path from the current configuration to it, time-parameterize the
path within velocity and acceleration limits, and follow it at the control
rate with a joint-space feedback, ending with a task-space feedback that
settles on the pose. When the target moves (a nonzero target twist) they
track it with the resolved-rate law instead.

Here: the KDL-style IK (``truncated_pseudoinverse``,
``kdl_newton_raphson_ik``, ``solve_goal_configuration``), the per-tick laws
(``path_following_velocity``, ``task_space_feedback_velocity``,
``tracking_velocity``) and the common controller
``PlannedMotionController``. The arm's vectorized collision spheres are in
``sphere_chain`` (``SphereChain``, ``ClearanceCheck``), the time law in
``hjb_drake.control.timed_path`` (``TimedPath``, ``time_parameterize``,
``densify_path``); re-exported here, where the baselines and their tests
import them.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from hjb_drake.control import laws
from hjb_drake.control.baselines.sphere_chain import (  # noqa: F401 (re-exported)
    ClearanceCheck,
    SphereChain,
    _rows,
)
from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.control.timed_path import (  # noqa: F401 (re-exported)
    TimedPath,
    densify_path,
    time_parameterize,
)
from hjb_drake.geometry.arm_spheres import ArmSpheres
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
