"""SVF CLIK: closed-loop inverse kinematics with singular value filtering.

The "instantaneous, local, gradient projection" baseline of the paper's
Table I (see BASELINES.md, "SVF CLIK"). Per tick::

    ẋ_p = Ẋ_r − K e                        pose task velocity (e = X ⊖ X_r)
    J#  = Σ_i v_i u_iᵀ / h(σ_i)            Colomé & Torras' filtered inverse
    h(σ) = (σ³ + νσ² + 2σ + 2σ₀) / (σ² + νσ + 2)
    u   = J# ẋ_p                           (no obstacle within d₀)

Inside the influence distance d₀ of an obstacle the obstacle task comes first
(task-priority form): the clearance-rate rows A = ∂d/∂q of the closest pairs
get the escape rates ḋ*, and the pose task is executed in the null space of A.

No ``from __future__ import annotations`` here: pydrake's YAML loader reads
the config's field types at run time.
"""

import numpy as np

from hjb_drake.control.baselines.configs import SvfClikConfig
from hjb_drake.control.baselines.obstacle_terms import closest_pairs, obstacle_arrays
from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.geometry.arm_spheres import ArmSpheres
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.systems.velocity_controller import (
    ControllerInput,
    ControllerOutput,
    JointVelocityController,
)


def filtered_singular_values(s, nu: float, sigma0: float) -> np.ndarray:
    """Returns Colomé & Torras' filtered singular values h(σ).

    ``h(σ) = (σ³ + νσ² + 2σ + 2σ₀)/(σ² + νσ + 2) = σ + 2σ₀/(σ² + νσ + 2)``:
    h(0) = σ₀ and h(σ) → σ for σ ≫ σ₀. It is increasing when νσ₀ < 2, so
    then h(σ) >= max(σ, σ₀) and the filtered inverse is bounded by 1/σ₀.

    Args:
        s: singular values (k,), non-negative.
        nu: shape parameter ν.
        sigma0: the value at zero, σ₀.
    """
    s = np.asarray(s, dtype=float)
    return (s**3 + nu * s**2 + 2.0 * s + 2.0 * sigma0) / (s**2 + nu * s + 2.0)


def filtered_inverse(J, nu: float = 10.0, sigma0: float = 5e-3) -> np.ndarray:
    """Returns the singular-value-filtered inverse J# = Σ v_i u_iᵀ / h(σ_i).

    Equal to the pseudo-inverse to a relative O(σ₀/σ²) when every σ ≫ σ₀,
    and bounded by 1/σ₀ (when νσ₀ < 2) at a singularity. Only the min(rows, cols)
    singular directions of J are inverted (the economy SVD), so a wide J
    maps nothing into its null space.

    Args:
        J: a (k, n) matrix.
        nu: shape parameter ν.
        sigma0: filtered value of a zero singular value σ₀.

    Returns:
        J# (n, k).
    """
    U, s, Vt = np.linalg.svd(np.asarray(J, dtype=float), full_matrices=False)
    return (Vt.T / filtered_singular_values(s, nu, sigma0)) @ U.T


def escape_speed(
    d, influence_distance: float, escape_gain: float, max_speed: float
) -> np.ndarray:
    """Returns the obstacle escape rate ḋ* (k,) of each active pair, m/s.

    ``ḋ* = k_o (1/ρ − 1)/ρ²`` with ρ = d/d₀: the gradient of the potential
    ½(1/ρ − 1)², zero at d = d₀ and growing as d → 0, capped at
    ``max_speed`` (also for d <= 0, inside the obstacle).
    """
    d = np.asarray(d, dtype=float)
    rho = np.maximum(d, 1e-9) / influence_distance
    rate = escape_gain * (1.0 / rho - 1.0) / rho**2
    return np.clip(np.where(d > 0.0, rate, max_speed), 0.0, max_speed)


def priority_weight(
    d, influence_distance: float, priority_distance: float
) -> np.ndarray:
    """Returns the obstacle task's weight λ in [0, 1] for each clearance:
    0 at d >= d₀, 1 at d <= ``priority_distance``, a smoothstep between."""
    d = np.asarray(d, dtype=float)
    width = max(influence_distance - priority_distance, 1e-12)
    x = np.clip((influence_distance - d) / width, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def task_priority_velocity(
    J,
    task_velocity,
    A,
    obstacle_rates,
    nu: float,
    sigma0: float,
    rank_tolerance: float = 1e-6,
) -> np.ndarray:
    """Returns the two-level task-priority command.

    First the obstacle task ``A u = ḋ_o`` (k rows), with the filtered
    inverse: ``u_o = A# ḋ_o``. Then the pose task in what is left:
    ``u = u_o + Z (J Z)# (ẋ_p − J u_o)`` with Z an orthonormal basis of the
    null space of A (from A's unfiltered right singular vectors), so the pose
    task never changes the clearance rates.

    Args:
        J: pose Jacobian (6, n).
        task_velocity: ẋ_p (6,).
        A: obstacle rows ∂d/∂q (k, n).
        obstacle_rates: ḋ_o (k,).
        nu, sigma0: the singular value filter.
        rank_tolerance: singular values of A at or below this count as zero.

    Returns:
        u (n,).
    """
    J = np.asarray(J, dtype=float)
    A = np.asarray(A, dtype=float)
    n = J.shape[1]
    _, s, Vt = np.linalg.svd(A, full_matrices=True)
    rank = int(np.sum(s > rank_tolerance))
    u_o = filtered_inverse(A, nu, sigma0) @ np.asarray(obstacle_rates, dtype=float)
    Z = Vt[rank:].T
    if Z.shape[1] == 0:
        return u_o
    residual = np.asarray(task_velocity, dtype=float) - J @ u_o
    z = filtered_inverse(J @ Z, nu, sigma0) @ residual
    return (u_o + Z @ z).reshape(n)


def svf_clik_velocity(
    J,
    e,
    twist,
    config: SvfClikConfig,
    obstacle_gradients=None,
    obstacle_clearances=None,
) -> np.ndarray:
    """Returns the SVF CLIK command for one tick (before saturation).

    Without active obstacle pairs ``u_0 = J#(Ẋ_r − K e)``. With them, each
    pair's clearance rate is asked to be
    ``ḋ_o = a u_0 + λ(d) max(0, ḋ*(d) − a u_0)``: what the pose task would
    give anyway when it already moves away fast enough, raised towards the
    escape rate ḋ* otherwise, with the weight λ rising smoothly from 0 at d₀
    to 1 at ``priority_distance``; then ``task_priority_velocity``. At
    λ = 0 (or with no conflict) this reproduces u_0, so the command is
    continuous when a pair enters the influence distance.

    Args:
        J: pose Jacobian (6, n).
        e: pose error X ⊖ X_r (6,).
        twist: target twist Ẋ_r (6,).
        config: the gains and filter.
        obstacle_gradients: rows ∂d/∂q of the active pairs (k, n), or None.
        obstacle_clearances: their clearances d (k,), m.
    """
    K = config.gain * config.feedback_rate
    task_velocity = np.asarray(twist, dtype=float) - K * np.asarray(e, dtype=float)
    nu, sigma0 = config.filter_shape, config.min_singular_value
    u_0 = filtered_inverse(J, nu, sigma0) @ task_velocity
    if obstacle_gradients is None or len(obstacle_gradients) == 0:
        return u_0
    A = np.asarray(obstacle_gradients, dtype=float)
    d = np.asarray(obstacle_clearances, dtype=float)
    rate_0 = A @ u_0
    wanted = escape_speed(
        d, config.influence_distance, config.escape_gain, config.max_escape_speed
    )
    weight = priority_weight(d, config.influence_distance, config.priority_distance)
    rates = rate_0 + weight * np.maximum(0.0, wanted - rate_0)
    return task_priority_velocity(
        J, task_velocity, A, rates, nu, sigma0, config.rank_tolerance
    )


class SvfClikController(JointVelocityController):
    """Closed-loop inverse kinematics with Colomé & Torras' singular value
    filtering and task-priority obstacle avoidance.

    Algorithm, per tick (``svf_clik_velocity``): the pose task velocity
    ``ẋ_p = Ẋ_r − K e`` (feed-forward of the target twist plus feedback,
    K = gain · feedback_rate) is mapped through the filtered inverse
    ``J# = Σ v_i u_iᵀ/h(σ_i)``, which equals J⁺ away from singularities and
    stays bounded (‖J#‖ ≲ 1/σ₀) at them. The arm's collision spheres are
    checked against the sphere obstacles; the closest pairs inside the
    influence distance d₀ give rows ``a = ∂d/∂q = nᵀ J_p``.

    Redundancy caveat (6-DOF arm, 6-D pose task): J is square, so there is
    no null space for gradient-projection avoidance (``u = J#ẋ + N∇w`` with
    N = 0 does nothing). This controller therefore inverts the priority
    inside d₀: the obstacle task (the clearance rates ḋ = a u, asked to be
    at least the escape rate of the potential ½(1/d − 1/d₀)²) comes first,
    and the pose task is executed only in what is left, the (6 − k)-
    dimensional null space of the obstacle rows. Near an obstacle the pose
    task gives way: the end effector deviates from its straight-line
    convergence and the pose error can stall while an arm sphere is held
    off the obstacle; outside d₀ it is plain CLIK. The obstacle task blends
    in smoothly between d₀ and ``priority_distance`` so the command stays
    continuous.

    Ports: those of ``JointVelocityController`` (estimated_state,
    desired_pose, desired_twist, collision_cost in; velocity_command,
    pose_error, value = ½‖e‖², hjb_residual = NaN, saturated, fault,
    compute_time out). The collision_cost input is not used: the obstacles
    come from the scenario as spheres. The controller carries no memory.

    Args:
        kinematics: pose and Jacobian of the end effector.
        config: gains, filter and obstacle parameters.
        obstacles: sphere obstacles (``.center``, ``.radius``); may be empty.
        spheres: the arm's collision spheres (needed when obstacles exist).
    """

    __slots__ = ()

    # (No memory: the context then holds no abstract state for the
    # simulator to copy at every tick.)
    carries_memory = False

    def __init__(
        self,
        kinematics: ArmKinematics,
        config: SvfClikConfig,
        obstacles=(),
        spheres: ArmSpheres | None = None,
        *,
        period: float = DEFAULT_CONTROL_PERIOD,
    ):
        super().__init__(kinematics, period=period)
        self._config = config
        self._obstacle_centers, self._obstacle_radii = obstacle_arrays(list(obstacles))
        if self._obstacle_radii.size and spheres is None:
            raise ValueError("obstacle avoidance needs the arm's spheres")
        self._spheres = spheres

    @property
    def config(self) -> SvfClikConfig:
        return self._config

    def compute(self, step: ControllerInput, memory) -> ControllerOutput:
        gradients, clearances = None, None
        if self._obstacle_radii.size:
            pairs = closest_pairs(
                self._spheres.at(step.q),
                self._obstacle_centers,
                self._obstacle_radii,
                influence_distance=self._config.influence_distance,
                max_pairs_per_obstacle=self._config.max_pairs_per_obstacle,
                min_separation=self._config.min_pair_separation,
            )
            gradients, clearances = pairs.gradient, pairs.clearance
        u = svf_clik_velocity(
            step.J, step.e, step.twist, self._config, gradients, clearances
        )
        return ControllerOutput(velocity=u, value=0.5 * float(step.e @ step.e))


def make_controller(
    config: SvfClikConfig,
    kinematics: ArmKinematics,
    obstacles,
    spheres: ArmSpheres | None,
    period: float = DEFAULT_CONTROL_PERIOD,
) -> SvfClikController:
    """Returns the SVF CLIK controller (the ``run_scenario`` factory's
    signature, with the config first)."""
    return SvfClikController(kinematics, config, obstacles, spheres, period=period)
