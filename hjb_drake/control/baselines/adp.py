"""ADP baseline: a single-network adaptive critic learning online.

The paper's "sub-optimal, global, approximate HJB" baseline (ref. [25]; the
closest public description is Menon, Prakash & Behera's single network
adaptive critic for the UR10). There is no offline training: the critic
weights start from an admissible quadratic value and adapt at every control
tick while the arm moves.

Problem: the error dynamics ``ė = J u`` (the feedback part; the feed-forward
``J⁺Ẋ_r`` cancels the target's motion), the cost ``∫ eᵀQe + uᵀRu + C_o``.

Critic ``V̂ = Ŵᵀφ``: φ holds the 21 quadratic monomials ``e_i e_j`` (i <= j)
of the 6-D error and, when there are obstacles, one feature per obstacle
``ψ_o = ‖e‖² exp(-k d_o(q))``, with ``d_o`` the smooth (log-sum-exp) minimum
over the arm's collision spheres of their clearance to obstacle o::

    exp(-k d_o) = Σ_b exp(-k d_bo),   d_bo = ‖p_b - c_o‖ - r_b - r_o.

The factor ‖e‖² makes the obstacle term vanish at the goal as fast as the
pose term, so V̂ stays zero only at e = 0 and the obstacles bend the path
without moving the equilibrium. With ``Φ = ∂φ/∂q`` (rows ``∇_eφ J`` for the
monomials, and for ψ_o, using ∂d_bo/∂q = n_boᵀ J_pb and ∂e/∂q ≈ J,
``∂ψ_o/∂q = E_o 2eᵀJ - ‖e‖² k Σ_b exp(-k d_bo) n_boᵀ J_pb``) the greedy
policy and the HJB residual are::

    u = -½ R⁻¹ Φᵀ Ŵ
    δ = eᵀQe + uᵀRu + C_o + Ŵᵀσ,     σ = Φ u   (= dφ/dt along u)

and the Lyapunov-augmented critic update (Dierks & Jagannathan's form, with
L = ½eᵀe) is::

    Ẇ = -α σ δ / (1 + σᵀσ)² + (α/2) Π Φ R⁻¹ Jᵀ e,   Π = 1 if eᵀJu >= 0 else 0.

The first term is normalized gradient descent on ½δ² (σ is exactly ∂δ/∂Ŵ for
the greedy u); the second only acts when the Lyapunov function stops
decreasing, and always turns eᵀJu down. The update is integrated over each
tick with Euler substeps small enough for its stiffness, e and J held.
Without obstacles Φ = ∇_eφ J and this is the textbook form. Because
``Ŵᵀσ = -2uᵀRu`` for the greedy policy, ``δ = eᵀQe + C_o - uᵀRu``.
"""

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hjb_drake.control import laws
from hjb_drake.control.baselines.configs import AdpConfig
from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.geometry.arm_spheres import ArmSpheres, SphereSet
from hjb_drake.geometry.shapes import norms
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.sim.configs import SphereObstacle
from hjb_drake.systems.velocity_controller import (
    ControllerInput,
    ControllerOutput,
    JointVelocityController,
)

# Index pairs (i, j), i <= j, of the 21 quadratic monomials of a 6-vector.
_ROWS, _COLS = np.triu_indices(6)
NUM_QUADRATIC_FEATURES = _ROWS.size


@dataclass(frozen=True)
class AdpMemory:
    """What the critic carries from one tick to the next."""

    # Critic weights Ŵ: 21 quadratic, then one per obstacle.
    weights: np.ndarray
    # Ticks at which the Lyapunov term was active (Π = 1), a diagnostic.
    lyapunov_ticks: int = 0


@dataclass(frozen=True)
class CriticRate:
    """The critic's update law evaluated at one point."""

    # Ẇ (p,).
    rate: np.ndarray
    # HJB residual δ.
    delta: float
    # Whether the Lyapunov term was on (Π = 1).
    lyapunov_active: bool
    # The greedy feedback u = -½ R⁻¹ Φᵀ Ŵ (n,).
    velocity: np.ndarray


def quadratic_features(e) -> tuple[np.ndarray, np.ndarray]:
    """Returns the 21 monomials ``e_i e_j`` (i <= j) and their gradient.

    Args:
        e: the pose error (6,).

    Returns:
        ``(φ, ∇φ)`` with φ (21,) and ∇φ = ∂φ/∂e (21, 6).
    """
    e = np.asarray(e, dtype=float).reshape(6)
    phi = e[_ROWS] * e[_COLS]
    gradient = np.zeros((NUM_QUADRATIC_FEATURES, 6))
    index = np.arange(NUM_QUADRATIC_FEATURES)
    gradient[index, _ROWS] += e[_COLS]
    gradient[index, _COLS] += e[_ROWS]
    return phi, gradient


def quadratic_weights(P) -> np.ndarray:
    """Returns the weights Ŵ (21,) with ``Ŵᵀφ(e) = ½ eᵀPe``.

    Args:
        P: a symmetric (6, 6) matrix.
    """
    P = np.asarray(P, dtype=float).reshape(6, 6)
    return np.where(_ROWS == _COLS, 0.5, 1.0) * P[_ROWS, _COLS]


# The largest exponent of an obstacle feature's exp(-k d_bo).
MAX_EXPONENT = 50.0


def obstacle_features(
    e, J, sphere_set: SphereSet, centers, radii, k: float
) -> tuple[np.ndarray, np.ndarray]:
    """Returns the obstacle features ``ψ_o = ‖e‖² Σ_b exp(-k d_bo)`` and
    their gradient with respect to q.

    Args:
        e: the pose error (6,).
        J: the end-effector Jacobian (6, n); ∂e/∂q is taken as J, as in the
            critic's model ė = J u.
        sphere_set: the arm's spheres at q (centres, radii, Jacobians).
        centers: obstacle centres (O, 3).
        radii: obstacle radii (O,).
        k: fall-off rate, 1/m.

    Returns:
        ``(ψ, Ψ)`` with ψ (O,) and Ψ = ∂ψ/∂q (O, n), using
        ∂d_bo/∂q = n_boᵀ J_pb, n_bo the unit vector from c_o to p_b.
    """
    e = np.asarray(e, dtype=float).reshape(6)
    J = np.asarray(J, dtype=float)
    centers = np.asarray(centers, dtype=float).reshape(-1, 3)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    offsets = sphere_set.centers[:, None, :] - centers[None, :, :]  # (m, O, 3)
    distances = norms(offsets)
    normals = offsets / np.maximum(distances, 1e-12)[:, :, None]
    clearances = distances - sphere_set.radii[:, None] - radii[None, :]
    # (Capped: an arm sphere deep inside a large obstacle, k·depth past
    # ~709, overflowed to inf and the critic's SVD to NaN; e^50 is far
    # beyond any feature a clearance above -1 m gives at the default k.)
    exponentials = np.exp(np.minimum(-k * clearances, MAX_EXPONENT))  # (m, O)
    closeness = exponentials.sum(axis=0)  # exp(-k d_o), (O,)
    # ∂d_bo/∂q = n_boᵀ J_pb, (m, O, n).
    clearance_rows = np.einsum("moi,min->mon", normals, sphere_set.jacobians)
    closeness_gradient = -k * np.einsum("mo,mon->on", exponentials, clearance_rows)
    squared_error = float(e @ e)
    psi = squared_error * closeness
    gradient = np.outer(closeness, 2.0 * (J.T @ e)) + squared_error * closeness_gradient
    return psi, gradient


def critic_policy(weights, feature_gradient, R) -> np.ndarray:
    """Returns the greedy feedback ``u = -½ R⁻¹ Φᵀ Ŵ``.

    Args:
        weights: critic weights Ŵ (p,).
        feature_gradient: Φ = ∂φ/∂q (p, n).
        R: diag(R) (n,).
    """
    Phi = np.asarray(feature_gradient, dtype=float)
    return (
        -0.5 * (Phi.T @ np.asarray(weights, dtype=float)) / np.asarray(R, dtype=float)
    )


def critic_weight_rate(
    weights, feature_gradient, J, e, Q, R, collision_cost: float, learning_rate: float
) -> CriticRate:
    """Returns the Lyapunov-augmented critic update Ẇ at one point.

    ``Ẇ = -α σ δ/(1 + σᵀσ)² + (α/2) Π Φ R⁻¹ Jᵀe`` with the greedy
    ``u = -½ R⁻¹ Φᵀ Ŵ``, ``σ = Φ u``, ``δ = eᵀQe + uᵀRu + C_o + Ŵᵀσ`` and
    ``Π = 1`` when ``eᵀJu >= 0``.

    Args:
        weights: critic weights Ŵ (p,).
        feature_gradient: Φ = ∂φ/∂q (p, n); ``∇_eφ J`` without obstacles.
        J: end-effector Jacobian (6, n).
        e: pose error (6,).
        Q: diag(Q) (6,).
        R: diag(R) (n,).
        collision_cost: C_o.
        learning_rate: α.

    Returns:
        The rate, δ, Π and the greedy u.
    """
    W = np.asarray(weights, dtype=float)
    Phi = np.asarray(feature_gradient, dtype=float)
    J = np.asarray(J, dtype=float)
    e = np.asarray(e, dtype=float)
    Q = np.asarray(Q, dtype=float)
    R = np.asarray(R, dtype=float)
    u = critic_policy(W, Phi, R)
    sigma = Phi @ u
    delta = float(e @ (Q * e) + u @ (R * u) + collision_cost + W @ sigma)
    rate = -learning_rate * sigma * delta / (1.0 + float(sigma @ sigma)) ** 2
    lyapunov_active = bool(e @ (J @ u) >= 0.0)
    if lyapunov_active:
        rate = rate + 0.5 * learning_rate * (Phi @ ((J.T @ e) / R))
    return CriticRate(
        rate=rate, delta=delta, lyapunov_active=lyapunov_active, velocity=u
    )


def integrate_critic(
    weights,
    feature_gradient,
    J,
    e,
    Q,
    R,
    collision_cost: float,
    learning_rate: float,
    duration: float,
    *,
    substep_fraction: float = 0.25,
    max_substeps: int = 50,
    first: CriticRate | None = None,
) -> tuple[np.ndarray, bool]:
    """Integrates the critic update over ``duration`` with e and J held.

    Explicit Euler with n equal substeps, n chosen so that α·h times a
    bound on the update's stiffness stays below ``substep_fraction``: the
    Jacobian of the gradient term is at most
    ``(σᵀσ + |δ| λ_max(Φ R⁻¹ Φᵀ)/2)/(1 + σᵀσ)²`` (∂σ/∂Ŵ = -½ Φ R⁻¹ Φᵀ).
    `first`, when the caller has it, is ``critic_weight_rate`` at `weights`
    with these arguments (the controller's, computed for its command), not
    computed again.

    Returns:
        The weights at the end and whether the Lyapunov term was ever on.
    """
    W = np.asarray(weights, dtype=float).copy()
    Phi = np.asarray(feature_gradient, dtype=float)
    R = np.asarray(R, dtype=float)
    if first is None:
        first = critic_weight_rate(W, Phi, J, e, Q, R, collision_cost, learning_rate)
    sigma = Phi @ first.velocity
    sigma_squared = float(sigma @ sigma)
    # ‖Φ R^{-1/2}‖₂²: the largest singular value, which LAPACK returns first
    # (`np.linalg.norm(·, 2)`'s number without its axis handling: this runs
    # at every control step).
    curvature = float(np.linalg.svd(Phi / np.sqrt(R), compute_uv=False)[0]) ** 2
    stiffness = (sigma_squared + 0.5 * abs(first.delta) * curvature) / (
        1.0 + sigma_squared
    ) ** 2
    # (An overflowing ratio, inf or NaN, takes the cap: no int of inf.)
    ratio = learning_rate * duration * stiffness / substep_fraction
    count = max(int(np.ceil(ratio)), 1) if ratio <= max_substeps else max_substeps
    h = duration / count
    lyapunov_active = first.lyapunov_active
    W = W + h * first.rate
    for _ in range(count - 1):
        step = critic_weight_rate(W, Phi, J, e, Q, R, collision_cost, learning_rate)
        lyapunov_active = lyapunov_active or step.lyapunov_active
        W = W + h * step.rate
    return W, lyapunov_active


def initial_weights(
    p0: float, num_obstacles: int, obstacle_weight: float
) -> np.ndarray:
    """Returns the admissible start: ``V̂ = ½ p₀ eᵀe`` plus the obstacle
    features with weight ``obstacle_weight`` each."""
    return np.concatenate(
        [
            quadratic_weights(p0 * np.eye(6)),
            np.full(num_obstacles, float(obstacle_weight)),
        ]
    )


class AdpController(JointVelocityController):
    """Single-network adaptive critic (online ADP) joint-velocity control.

    Every tick: the critic's greedy feedback ``u_fb = -½ R⁻¹ Φᵀ Ŵ`` plus the
    feed-forward ``J⁺Ẋ_r`` (damped pseudo-inverse) is commanded, then the
    weights are integrated over the tick with the Lyapunov-augmented update
    (see the module docstring). The weights live in the context's memory
    (``AdpMemory``), never in the system.

    Ports (inherited from ``JointVelocityController``):
        estimated_state, desired_pose, desired_twist, collision_cost in;
        velocity_command, pose_error, value (V̂ = Ŵᵀφ), hjb_residual (δ
        normalized as ``laws.hjb_residual``: ``-δ/(eᵀQe + C_o)``, i.e.
        ``(uᵀRu - eᵀQe - C_o)/(eᵀQe + C_o)`` for the critic's feedback, 0
        when the denominator is 0), saturated, fault, compute_time out.

    Redundancy caveat (6 joints, 6-D pose task: no null space): the critic
    uses a soft pose cost. The obstacle features add a repulsive term to the
    same value, so the command is the descent direction of
    "pose value + obstacle value" and the obstacle term can bend the path at
    the cost of a temporary pose error; the features scale with ‖e‖², so the
    goal stays an equilibrium. As with any potential field, the repulsion can
    balance the attraction short of a goal that lies close to an obstacle (a
    slow or stuck region), and there is no hard clearance guarantee.

    Args:
        kinematics: end-effector pose and Jacobian.
        config: the parameters.
        obstacles: sphere obstacles (may be empty).
        spheres: the arm's collision spheres (needed only with obstacles).
    """

    __slots__ = ()

    # (Its memory, a frozen dataclass, is built anew every tick.)
    memory_is_immutable = True

    def __init__(
        self,
        kinematics: ArmKinematics,
        config: AdpConfig,
        obstacles: Sequence[SphereObstacle] = (),
        spheres: ArmSpheres | None = None,
        *,
        period: float = DEFAULT_CONTROL_PERIOD,
    ):
        obstacles = list(obstacles)
        if obstacles and spheres is None:
            raise ValueError("AdpController needs the arm spheres to use obstacles")
        gain = float(config.gain)
        weights = initial_weights(
            gain * config.initial_p,
            len(obstacles),
            gain * config.obstacle_initial_weight,
        )
        super().__init__(
            kinematics, period=period, initial_memory=AdpMemory(weights=weights)
        )
        self._config = config
        self._Q = gain**2 * np.asarray(config.q_diag, dtype=float).reshape(6)
        self._R = np.asarray(config.r_diag, dtype=float).reshape(self._n)
        self._spheres = spheres
        self._obstacle_centers = np.array(
            [o.center for o in obstacles], dtype=float
        ).reshape(-1, 3)
        self._obstacle_radii = np.array([o.radius for o in obstacles], dtype=float)

    @property
    def Q(self) -> np.ndarray:
        return self._Q.copy()

    @property
    def R(self) -> np.ndarray:
        return self._R.copy()

    def features(self, q, e, J) -> tuple[np.ndarray, np.ndarray]:
        """Returns the critic features φ (p,) and Φ = ∂φ/∂q (p, n) at a state."""
        phi, gradient = quadratic_features(e)
        Phi = gradient @ J
        if self._obstacle_radii.size == 0:
            return phi, Phi
        psi, Psi = obstacle_features(
            e,
            J,
            self._spheres.at(q),
            self._obstacle_centers,
            self._obstacle_radii,
            self._config.obstacle_k,
        )
        return np.concatenate([phi, psi]), np.vstack([Phi, Psi])

    def compute(self, step: ControllerInput, memory: AdpMemory) -> ControllerOutput:
        config = self._config
        W = memory.weights
        phi, Phi = self.features(step.q, step.e, step.J)
        now = critic_weight_rate(
            W,
            Phi,
            step.J,
            step.e,
            self._Q,
            self._R,
            step.collision_cost,
            config.learning_rate,
        )
        velocity = now.velocity
        if any(step.twist.tolist()):  # (numpy's `any` costs more than the 6-vector)
            J_pinv = laws.damped_pseudoinverse(
                step.J,
                singular_value_threshold=config.singular_value_threshold,
                max_damping=config.max_damping,
            )
            velocity = velocity + J_pinv @ step.twist
        W_next, lyapunov_active = integrate_critic(
            W,
            Phi,
            step.J,
            step.e,
            self._Q,
            self._R,
            step.collision_cost,
            config.learning_rate,
            self.period,
            substep_fraction=config.substep_fraction,
            max_substeps=config.max_substeps,
            first=now,
        )
        if not np.all(np.isfinite(W_next)):
            W_next = W
        target = float(step.e @ (self._Q * step.e)) + step.collision_cost
        residual = -now.delta / target if target > 0.0 else 0.0
        return ControllerOutput(
            velocity=velocity,
            memory=AdpMemory(
                weights=W_next,
                lyapunov_ticks=memory.lyapunov_ticks + int(lyapunov_active),
            ),
            value=float(W @ phi),
            residual=residual,
        )


def make_controller(
    config: AdpConfig,
    kinematics: ArmKinematics,
    obstacles: list[SphereObstacle],
    spheres: ArmSpheres,
    period: float = DEFAULT_CONTROL_PERIOD,
) -> AdpController:
    """Returns the ADP baseline for a scenario's kinematics and obstacles."""
    return AdpController(kinematics, config, obstacles, spheres, period=period)
