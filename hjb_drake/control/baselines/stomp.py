"""Baseline "STOMP": stochastic trajectory optimization, then followed.

The paper's Table I row "probabilistic, local, gradient descent" (see
BASELINES.md): Kalakrishnan et al.'s STOMP (ICRA 2011) optimizes a joint
trajectory from the current configuration to the KDL-style IK goal by
noisy rollouts weighted by their per-timestep costs; the result is timed
within velocity and acceleration limits and followed at the control rate.
"""

from collections.abc import Callable

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from hjb_drake.control.baselines.configs import StompConfig
from hjb_drake.control.baselines.planning import (
    PlannedMotionController,
    SphereChain,
    densify_path,
)
from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.geometry.arm_spheres import ArmSpheres
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.sim.configs import SphereObstacle

# A straight line costing less than this (round-off) is not optimized.
_NEGLIGIBLE_COST = 1e-12


def acceleration_matrix(num_free: int) -> np.ndarray:
    """A (F, F): second differences at the F free waypoints,
    (Aθ)_i = θ_{i-1} - 2θ_i + θ_{i+1}, with the fixed ends left out (they
    enter as a constant, see ``trajectory_accelerations``)."""
    A = -2.0 * np.eye(num_free)
    A += np.eye(num_free, k=1) + np.eye(num_free, k=-1)
    return A


def smoothing_matrix(R_inverse: np.ndarray, num_waypoints: int) -> np.ndarray:
    """M: R⁻¹ with each column scaled so its largest element is 1/N."""
    return R_inverse / (num_waypoints * np.max(R_inverse, axis=0, keepdims=True))


def trajectory_accelerations(trajectories: np.ndarray) -> np.ndarray:
    """Second differences (..., N-2, n) of trajectories (..., N, n) that
    include their fixed ends, rad/step²."""
    return (
        trajectories[..., :-2, :]
        - 2.0 * trajectories[..., 1:-1, :]
        + trajectories[..., 2:, :]
    )


def sphere_obstacle_costs(
    chain: SphereChain, trajectories: np.ndarray, margin: float
) -> np.ndarray:
    """STOMP's obstacle cost at each free waypoint: Σ_b max(ε + r_b - d_b, 0)
    ·‖ẋ_b‖, with d_b - r_b the clearance of arm sphere b to its nearest
    obstacle and ‖ẋ_b‖ its speed (central difference, m/step).

    Args:
        chain: the arm's spheres and the obstacles.
        trajectories: (K, N, n), both ends included.
        margin: ε, m.

    Returns:
        (K, N-2) costs, m².
    """
    K, N, n = trajectories.shape
    if chain.num_obstacles == 0:
        return np.zeros((K, N - 2))
    flat = trajectories.reshape(-1, n)
    centers = chain.centers(flat).reshape(K, N, -1, 3)
    clearances = chain.sphere_clearances(flat).reshape(K, N, -1)
    speeds = 0.5 * np.linalg.norm(centers[:, 2:] - centers[:, :-2], axis=3)
    penetration = np.maximum(margin - clearances[:, 1:-1], 0.0)
    return np.sum(penetration * speeds, axis=2)


def upsample_trajectory(waypoints, factor: int) -> np.ndarray:
    """The C²-continuous cubic spline through the waypoints (not-a-knot
    ends, parameterized by waypoint index) sampled ``factor`` times per
    interval: the smooth curve the waypoints stand for, dense enough that a
    time law sees its curvature rather than polyline corners."""
    waypoints = np.asarray(waypoints, dtype=float)
    N = waypoints.shape[0]
    if N < 4 or factor <= 1:
        return waypoints.copy()
    spline = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
        np.arange(N, dtype=float), waypoints.T, False
    )
    s = np.linspace(0.0, N - 1.0, (N - 1) * factor + 1)
    dense = np.array([spline.value(t)[:, 0] for t in s])
    dense[0], dense[-1] = waypoints[0], waypoints[-1]
    return dense


def stomp_optimize(
    q_start,
    q_goal,
    state_costs: Callable[[np.ndarray], np.ndarray],
    *,
    num_waypoints: int = 60,
    num_rollouts: int = 20,
    max_iterations: int = 150,
    min_iterations: int = 10,
    relative_tolerance: float = 1e-3,
    patience: int = 10,
    noise_std=0.3,
    h: float = 10.0,
    smoothness_weight: float = 1.0,
    lower=None,
    upper=None,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """STOMP (Kalakrishnan et al. 2011) from the straight joint line.

    θ: the N-2 free waypoints (the ends are fixed). A = second differences,
    R = AᵀA, M = R⁻¹ with columns scaled to a largest element of 1/N. Each
    iteration draws K rollouts θ + ε_k, ε_k ~ N(0, R⁻¹) per joint (scaled so
    that the largest std of joint j is ``noise_std[j]``), computes the
    per-timestep costs S_ki = state_costs + ½ w_s ‖acc_ki‖², the weights
    P_ki = exp(-h (S_ki - min_k S_i)/(max_k S_i - min_k S_i)) normalized
    over k (uniform where all rollouts cost the same), and updates
    θ += M Σ_k P_k ε_k (then clips to [lower, upper]). The total cost of a
    trajectory is Σ_i state_costs_i + ½ w_s Σ_i ‖acc_i‖². It stops after
    ``max_iterations``, or when (after ``min_iterations``) the best total
    cost improved by less than ``relative_tolerance`` of itself over the last
    ``patience`` iterations, or at once when the straight line costs nothing.

    Args:
        q_start, q_goal: (n,) ends.
        state_costs: trajectories (K, N, n) -> costs (K, N-2) of their free
            waypoints.
        num_waypoints: N, both ends included (at least 3).
        num_rollouts: K.
        max_iterations, min_iterations, relative_tolerance, patience: the
            stopping rule.
        noise_std: scalar or (n,), rad.
        h: sensitivity of the weights.
        smoothness_weight: w_s.
        lower, upper: (n,) joint limits, or None.
        seed: ``numpy.random.default_rng(seed)`` draws the noise.

    Returns:
        (the best trajectory found (N, n) with its ends, the total cost of the
        current trajectory before the first and after each iteration).
    """
    q_start = np.asarray(q_start, dtype=float)
    q_goal = np.asarray(q_goal, dtype=float)
    n = q_start.size
    N = int(num_waypoints)
    if N < 3:
        raise ValueError("stomp_optimize needs at least 3 waypoints")
    F = N - 2
    rng = np.random.default_rng(seed)
    std = np.broadcast_to(np.asarray(noise_std, dtype=float), (n,))
    A = acceleration_matrix(F)
    R_inverse = np.linalg.inv(A.T @ A)
    M = smoothing_matrix(R_inverse, N)
    L = np.linalg.cholesky(R_inverse)
    noise_scale = std / np.sqrt(np.max(np.diag(R_inverse)))

    fractions = np.linspace(0.0, 1.0, N)[:, None]
    trajectory = q_start + fractions * (q_goal - q_start)

    def total_cost(candidate: np.ndarray) -> float:
        state = float(np.sum(state_costs(candidate[None])))
        acc = trajectory_accelerations(candidate)
        return state + 0.5 * smoothness_weight * float(np.sum(acc * acc))

    history = [total_cost(trajectory)]
    best, best_cost = trajectory.copy(), history[0]
    best_history = [best_cost]
    if history[0] <= _NEGLIGIBLE_COST:
        return best, np.array(history)
    for iteration in range(max_iterations):
        z = rng.standard_normal((num_rollouts, F, n))
        noise = np.einsum("ij,kjn->kin", L, z) * noise_scale  # (K, F, n)
        rollouts = np.repeat(trajectory[None], num_rollouts, axis=0)
        rollouts[:, 1:-1] += noise
        acc = trajectory_accelerations(rollouts)
        S = state_costs(rollouts) + 0.5 * smoothness_weight * np.sum(acc * acc, axis=2)
        span = S.max(axis=0) - S.min(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            scaled = np.where(span > 0.0, (S - S.min(axis=0)) / span, 0.0)
        weights = np.exp(-h * scaled)
        weights /= weights.sum(axis=0, keepdims=True)
        update = M @ np.einsum("ki,kin->in", weights, noise)
        trajectory = trajectory.copy()
        trajectory[1:-1] += update
        if lower is not None and upper is not None:
            trajectory[1:-1] = np.clip(trajectory[1:-1], lower, upper)
        cost = total_cost(trajectory)
        history.append(cost)
        if cost < best_cost:
            best, best_cost = trajectory.copy(), cost
        best_history.append(best_cost)
        if iteration + 1 >= min_iterations and len(best_history) > patience:
            earlier = best_history[-1 - patience]
            if earlier - best_cost <= relative_tolerance * max(best_cost, 1e-12):
                break
    return best, np.array(history)


class StompController(PlannedMotionController):
    """STOMP: optimize a joint trajectory before moving, then follow it.

    Algorithm (BASELINES.md "STOMP"), at the first tick (planning time shows
    in ``compute_time``):
        1. Goal configuration: KDL-style Newton-Raphson IK
           (``planning.solve_goal_configuration``), seeded from the current q.
        2. ``stomp_optimize`` from the straight joint line of N waypoints:
           K rollouts per iteration with noise ε ~ N(0, R⁻¹), per-timestep
           costs S = obstacle cost on the arm spheres
           Σ_b max(ε + r_b - d_b, 0)·‖ẋ_b‖ (``sphere_obstacle_costs``) plus a
           small acceleration cost, weights exp(-h normalized S) with h = 10,
           θ += M Σ_k P_k ε_k; until the total cost converges (iteration cap).
        3. Time law within min(1, gain·velocity_fraction)·v_max and
           gain²·acceleration (``time_parameterize``): duration ∝ 1/gain.
        4. Per tick: u = (q_p(t+T) - q_p(t))/T + k (q_p(t) - q); after the
           path, u = -J⁺ k e to settle on the pose.
    With a nonzero target twist it tracks instead: u = J⁺(Ẋ_r - K e)
    (no obstacle avoidance while tracking).

    Redundancy caveat (6 joints, 6-D pose task: no null space): STOMP makes
    room for avoidance by leaving the task space during the motion: the pose
    is imposed only at the goal configuration, and the waypoints between are
    free in all 6 joints, so the optimizer can bend the whole arm's motion
    around the obstacle. Avoidance is a soft cost, not a constraint: the
    result is not guaranteed collision-free (its arm-sphere clearance is in
    ``plan.details["min_clearance"]``), and a goal configuration that itself
    touches an obstacle (``regulation_obstacle``) is kept.

    Ports: those of ``JointVelocityController`` (estimated_state,
    desired_pose, desired_twist, collision_cost; velocity_command,
    pose_error, value = ½eᵀe, hjb_residual = NaN, saturated, fault,
    compute_time).

    Args:
        config: the StompConfig.
        kinematics: the end-effector kinematics.
        obstacles: sphere obstacles.
        spheres: the arm's collision spheres.
        period: the control period, s (keyword).
    """

    __slots__ = ()

    def state_costs(self, trajectories: np.ndarray) -> np.ndarray:
        """The weighted obstacle cost of each free waypoint (K, N-2)."""
        config = self._config
        return config.obstacle_weight * sphere_obstacle_costs(
            self.sphere_chain, trajectories, config.obstacle_margin
        )

    def plan_path(self, q_start, q_goal) -> tuple[np.ndarray, str, dict]:
        config = self._config
        lower, upper = self.kinematics.position_limits()
        trajectory, history = stomp_optimize(
            q_start,
            q_goal,
            self.state_costs,
            num_waypoints=config.num_waypoints,
            num_rollouts=config.num_rollouts,
            max_iterations=config.max_iterations,
            min_iterations=config.min_iterations,
            relative_tolerance=config.relative_tolerance,
            patience=config.patience,
            noise_std=config.noise_std,
            h=config.h,
            smoothness_weight=config.smoothness_weight,
            lower=lower,
            upper=upper,
            seed=config.seed,
        )
        waypoints = upsample_trajectory(trajectory, config.upsampling)
        iterations = history.size - 1
        best = float(history.min())
        status = f"{iterations} iterations, cost {history[0]:.3g} -> best {best:.3g}"
        details = {
            "cost_history": history,
            "iterations": iterations,
            "min_clearance": float(
                np.min(self.sphere_chain.min_clearance(densify_path(waypoints, 0.005)))
            ),
            "trajectory": trajectory,
        }
        return waypoints, status, details


def make_controller(
    config: StompConfig,
    kinematics: ArmKinematics,
    obstacles: list[SphereObstacle],
    spheres: ArmSpheres,
    period: float = DEFAULT_CONTROL_PERIOD,
) -> StompController:
    """Returns the STOMP controller (what its registry factory,
    `hjb_drake.control.ours`, calls with the context's fields)."""
    return StompController(config, kinematics, obstacles, spheres, period=period)
