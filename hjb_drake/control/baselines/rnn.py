"""RNN: a per-tick QP solved by a recurrent dual neural network.

The "convex, local, KKT conditions" baseline of the paper's Table I (see
BASELINES.md, "RNN"). Per tick the quadratic program::

    minimize    ½ uᵀu + ½ w ‖J u − ẋ_p‖²          ẋ_p = Ẋ_r − K e
    subject to  −(∂d_j/∂q) u <= k_o (d_j − d_s)     active obstacle pairs j
                max(u⁻, k_l(q⁻ − q)) <= u <= min(u⁺, k_l(q⁺ − q))

is solved by the dual neural network of Zhang & Wang / Xia & Wang, the class
of recurrent networks whose equilibrium is the QP's KKT point, integrated with
many small Euler substeps inside each control tick and warm-started from the
previous tick's network state.

No ``from __future__ import annotations`` here: pydrake's YAML loader reads
the config's field types at run time.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from hjb_drake.compiled import compiled
from hjb_drake.control.baselines.configs import RnnConfig
from hjb_drake.control.baselines.obstacle_terms import closest_pairs, obstacle_arrays
from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.geometry.arm_spheres import ArmSpheres
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.systems.velocity_controller import (
    ControllerInput,
    ControllerOutput,
    JointVelocityController,
)

# solve_qp_rnn tests for equilibrium every this many substeps.
_CHECK_EVERY = 4


@dataclass(frozen=True)
class QpData:
    """The per-tick QP: minimize ½uᵀHu + fᵀu s.t. A u <= b, lower <= u <= upper."""

    H: np.ndarray
    f: np.ndarray
    A: np.ndarray
    b: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


def assemble_qp(
    J,
    task_velocity,
    task_weight: float,
    q,
    position_limits: tuple,
    velocity_limits,
    limit_gain: float,
    obstacle_gradients=None,
    obstacle_clearances=None,
    *,
    obstacle_gain: float = 5.0,
    safety_distance: float = 0.02,
    max_escape_speed: float = 0.1,
) -> QpData:
    """Returns the RNN baseline's QP for one tick.

    ``H = I + w JᵀJ``, ``f = −w Jᵀẋ_p`` (so ½uᵀHu + fᵀu = ½uᵀu +
    ½w‖Ju − ẋ_p‖² up to a constant); rows ``A = −∂d_j/∂q``,
    ``b = max(k_o (d_j − d_s), −max_escape_speed)``; the box
    ``max(−u_max, k_l(q⁻ − q)) <= u <= min(u_max, k_l(q⁺ − q))``.

    Args:
        J: pose Jacobian (6, n).
        task_velocity: ẋ_p (6,).
        task_weight: w.
        q: joint positions (n,).
        position_limits: (q⁻, q⁺), each (n,).
        velocity_limits: symmetric joint-velocity limits u_max (n,).
        limit_gain: k_l, 1/s.
        obstacle_gradients: rows ∂d_j/∂q of the active pairs (k, n), or None.
        obstacle_clearances: their clearances d_j (k,), m.
        obstacle_gain: k_o, 1/s.
        safety_distance: d_s, m.
        max_escape_speed: cap of the escape rate required inside d_s, m/s.
    """
    J = np.asarray(J, dtype=float)
    n = J.shape[1]
    H = np.eye(n) + task_weight * (J.T @ J)
    f = -task_weight * (J.T @ np.asarray(task_velocity, dtype=float))
    if obstacle_gradients is None or len(obstacle_gradients) == 0:
        A, b = np.zeros((0, n)), np.zeros(0)
    else:
        A = -np.asarray(obstacle_gradients, dtype=float).reshape(-1, n)
        d = np.asarray(obstacle_clearances, dtype=float).reshape(-1)
        b = np.maximum(obstacle_gain * (d - safety_distance), -max_escape_speed)
    q = np.asarray(q, dtype=float)
    q_lower, q_upper = (np.asarray(x, dtype=float) for x in position_limits)
    u_max = np.asarray(velocity_limits, dtype=float)
    lower = np.maximum(-u_max, limit_gain * (q_lower - q))
    upper = np.minimum(u_max, limit_gain * (q_upper - q))
    # Outside the position limits the box could be empty; keep u = 0 in it.
    lower, upper = np.minimum(lower, 0.0), np.maximum(upper, 0.0)
    return QpData(H=H, f=f, A=A, b=b, lower=lower, upper=upper)


def solve_qp_rnn(
    H,
    f,
    A,
    b,
    lower,
    upper,
    state0=None,
    steps: int = 3000,
    eps: float = 0.008 / 3000,
    *,
    duration: float = 0.008,
    tolerance: float = 0.0,
    info: dict | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Solves ``min ½uᵀHu + fᵀu s.t. A u <= b, lower <= u <= upper`` with a
    dual neural network, integrated by explicit Euler.

    All constraints are rows of ``lo <= C u <= hi`` with C = [A ; I]
    (lo = −∞ for the rows of A). The network's state is the dual vector y
    (one entry per row: y_i > 0 presses on the lower bound, y_i < 0 on the
    upper one) and its output is ``u = H⁻¹(Cᵀy − f)``; its dynamics is::

        ε ẏ = P_[lo, hi](C u − y) − C u

    whose equilibria are exactly the KKT points (C u = P(C u − y) is the
    complementarity of y with the bounds). Before integrating, the rows are
    rescaled (an equivalent QP) so that M = C H⁻¹Cᵀ has a unit diagonal and
    unit spectral norm; the Euler step h = duration/steps is then stable for
    h/ε <= 1 (a larger ratio is capped at 1) and the network's time
    constant is ε. Its convergence rate is set by the smallest eigenvalue of
    M on the active constraints: one or two active rows settle in ~100
    substeps, several nearly dependent ones (an obstacle row and joint
    bounds at once) in up to a few thousand.

    Args:
        H: positive definite Hessian (n, n).
        f: linear cost (n,).
        A, b: inequality rows (k, n) and bounds (k,); k may be 0.
        lower, upper: the box on u (n,).
        state0: the dual state (k + n,) to start from (warm start), in the
            units of the unscaled rows; zeros when None.
        steps: Euler substeps (at most; see `tolerance`).
        eps: the network time constant ε, s.
        duration: the time the network runs for, s (one control period).
        tolerance: stop early once ‖P(Cu − y) − Cu‖∞ (scaled rows) is below
            this; 0 runs all the steps.
        info: when given, gets "steps" (the substeps run) and "residual"
            (the last ‖P(Cu − y) − Cu‖∞, scaled rows).

    Returns:
        ``(u, state)``: the network's output u (n,) and its final dual state
        (k + n,), in the units of the unscaled rows.
    """
    H = np.asarray(H, dtype=float)
    n = H.shape[0]
    A = np.asarray(A, dtype=float).reshape(-1, n)
    k = A.shape[0]
    C = np.vstack([A, np.eye(n)])
    lo = np.concatenate([np.full(k, -np.inf), np.asarray(lower, dtype=float)])
    hi = np.concatenate([np.asarray(b, dtype=float), np.asarray(upper, dtype=float)])
    chol = np.linalg.cholesky(H)
    G = _cholesky_solve(chol, C.T)  # H⁻¹Cᵀ (n, m)
    u_free = -_cholesky_solve(chol, np.asarray(f, dtype=float))
    M = C @ G
    row_scale = 1.0 / np.sqrt(np.maximum(np.diag(M), 1e-18))
    M = M * np.outer(row_scale, row_scale)
    largest = float(np.linalg.eigvalsh(M)[-1])
    row_scale /= np.sqrt(largest)
    M /= largest
    c = row_scale * (C @ u_free)
    lo_s, hi_s = row_scale * lo, row_scale * hi
    y = (
        np.zeros(k + n)
        if state0 is None
        else np.asarray(state0, dtype=float) / row_scale
    )
    if not np.all(np.isfinite(y)):
        y = np.zeros(k + n)
    alpha = min((duration / steps) / eps, 1.0)
    taken, residual = integrate_network(M, c, lo_s, hi_s, y, alpha, steps, tolerance)
    if info is not None:
        info["steps"] = taken
        info["residual"] = residual
    state = row_scale * y
    u = G @ state + u_free
    return u, state


@compiled
def integrate_network(M, c, lo, hi, y, alpha: float, steps: int, tolerance: float):
    """Runs the scaled network's Euler substeps on the dual state `y` in
    place: ``z = M y + c; rate = P_[lo, hi](z − y) − z; y += α rate``,
    testing ``‖rate‖∞ < tolerance`` every ``_CHECK_EVERY`` substeps and after
    the last. Returns (the substeps run, the last residual tested).

    (Compiled: the substeps are most of this baseline's time, and were
    numpy's per-call cost on arrays of a dozen entries. The bounds and the
    norm keep numpy's NaN semantics; the product M y is summed in row
    order, so it may round differently from numpy's BLAS.)"""
    size = y.shape[0]
    z = np.empty(size)
    rate = np.empty(size)
    taken, residual = 0, np.inf
    for taken in range(steps + 1):
        for i in range(size):
            total = 0.0
            for j in range(size):
                total += M[i, j] * y[j]
            z[i] = total + c[i]
        for i in range(size):
            value = z[i] - y[i]
            # np.minimum / np.maximum: NaN if either is NaN.
            if value > hi[i] or math.isnan(hi[i]):
                value = hi[i]
            if value < lo[i] or math.isnan(lo[i]):
                value = lo[i]
            rate[i] = value - z[i]
        # The equilibrium test is cheap but not free: every few substeps.
        if taken % _CHECK_EVERY == 0 or taken == steps:
            residual = 0.0
            for i in range(size):
                magnitude = abs(rate[i])
                if math.isnan(magnitude):
                    residual = magnitude
                    break
                residual = max(residual, magnitude)
            if residual < tolerance or taken == steps:
                break
        for i in range(size):
            y[i] += rate[i] * alpha
    return taken, residual


def _cholesky_solve(L: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Solves (L Lᵀ) X = B."""
    return np.linalg.solve(L.T, np.linalg.solve(L, B))


def network_residual(H, f, A, b, lower, upper, u, state) -> float:
    """Returns the KKT residual of a primal-dual pair of the QP (unscaled):
    the largest of the stationarity error ‖Hu + f − Cᵀy‖∞ and the
    complementarity error ‖P(Cu − y) − Cu‖∞."""
    H = np.asarray(H, dtype=float)
    n = H.shape[0]
    A = np.asarray(A, dtype=float).reshape(-1, n)
    C = np.vstack([A, np.eye(n)])
    lo = np.concatenate([np.full(A.shape[0], -np.inf), np.asarray(lower, dtype=float)])
    hi = np.concatenate([np.asarray(b, dtype=float), np.asarray(upper, dtype=float)])
    y = np.asarray(state, dtype=float)
    z = C @ u
    stationarity = H @ u + np.asarray(f, dtype=float) - C.T @ y
    complementarity = np.clip(z - y, lo, hi) - z
    return float(max(np.abs(stationarity).max(), np.abs(complementarity).max()))


@dataclass(frozen=True)
class RnnMemory:
    """The network's dual state carried from one tick to the next."""

    # Duals of the joint box (n,).
    box: np.ndarray
    # Duals of the obstacle rows, by (sphere, obstacle) pair.
    pairs: dict = field(default_factory=dict)


class RnnController(JointVelocityController):
    """Per-tick minimum-velocity QP with obstacle inequalities and the joint
    box, solved by a recurrent dual neural network.

    Algorithm, per tick: the pose task velocity ``ẋ_p = Ẋ_r − K e``
    (feed-forward plus feedback, K = gain · feedback_rate); the closest arm
    sphere / obstacle pairs within the influence distance give rows
    ``∂d_j/∂q = n_jᵀ J_pj``; ``assemble_qp`` builds the QP and
    ``solve_qp_rnn`` runs the dual network for one period (Euler substeps,
    warm-started from the last tick's dual state, kept as memory per pair).
    The output is clipped to the joint box (a no-op at the network's
    equilibrium).

    Redundancy caveat (6-DOF arm, 6-D pose task): BASELINES.md's QP has the
    pose as an equality ``J u = ẋ_p``; with a square, full-rank J that
    equality fixes u, so the obstacle inequalities could only make the QP
    infeasible. Here the pose task is a heavily weighted least-squares cost
    (w = ``task_weight``) instead: away from obstacles u ≈ J⁻¹ẋ_p (the ½uᵀu
    term is a damping of 1/sqrt(w)); near an obstacle the inequality
    ``ḋ_j >= −k_o (d_j − d_s)`` is hard and the pose task bends, the
    solution being the least-squares pose motion that keeps the clearance
    rate within bounds. The arm can then stop short of a target that would
    bring it closer than d_s.

    Ports: those of ``JointVelocityController`` (estimated_state,
    desired_pose, desired_twist, collision_cost in; velocity_command,
    pose_error, value = ½‖e‖², hjb_residual = NaN, saturated, fault,
    compute_time out). The collision_cost input is not used: the obstacles
    come from the scenario as spheres.

    Args:
        kinematics: pose, Jacobian and limits of the arm.
        config: gains, QP and network parameters.
        obstacles: sphere obstacles (``.center``, ``.radius``); may be empty.
        spheres: the arm's collision spheres (needed when obstacles exist).
    """

    __slots__ = ()

    # (Its memory, a frozen dataclass, is built anew every tick.)
    memory_is_immutable = True

    def __init__(
        self,
        kinematics: ArmKinematics,
        config: RnnConfig,
        obstacles=(),
        spheres: ArmSpheres | None = None,
        *,
        period: float = DEFAULT_CONTROL_PERIOD,
    ):
        n = kinematics.num_positions
        super().__init__(
            kinematics,
            period=period,
            initial_memory=RnnMemory(box=np.zeros(n)),
        )
        self._config = config
        self._obstacle_centers, self._obstacle_radii = obstacle_arrays(list(obstacles))
        if self._obstacle_radii.size and spheres is None:
            raise ValueError("obstacle avoidance needs the arm's spheres")
        self._spheres = spheres
        self._position_limits = kinematics.position_limits()

    @property
    def config(self) -> RnnConfig:
        return self._config

    def compute(self, step: ControllerInput, memory: RnnMemory) -> ControllerOutput:
        config = self._config
        keys: list = []
        gradients, clearances = None, None
        if self._obstacle_radii.size:
            pairs = closest_pairs(
                self._spheres.at(step.q),
                self._obstacle_centers,
                self._obstacle_radii,
                influence_distance=config.influence_distance,
                max_pairs_per_obstacle=config.max_pairs_per_obstacle,
                min_separation=config.min_pair_separation,
            )
            keys, gradients, clearances = pairs.keys(), pairs.gradient, pairs.clearance
        K = config.gain * config.feedback_rate
        qp = assemble_qp(
            step.J,
            step.twist - K * step.e,
            config.task_weight,
            step.q,
            self._position_limits,
            self._velocity_limits,
            config.limit_gain,
            gradients,
            clearances,
            obstacle_gain=config.obstacle_gain,
            safety_distance=config.safety_distance,
            max_escape_speed=config.max_escape_speed,
        )
        state0 = np.concatenate(
            [[memory.pairs.get(key, 0.0) for key in keys], memory.box]
        )
        u, state = solve_qp_rnn(
            qp.H,
            qp.f,
            qp.A,
            qp.b,
            qp.lower,
            qp.upper,
            state0,
            config.substeps,
            config.time_constant,
            duration=self.period,
            tolerance=config.network_tolerance,
        )
        if not np.all(np.isfinite(state)):
            state = np.zeros_like(state)
        u = np.clip(u, qp.lower, qp.upper)
        k = len(keys)
        new_memory = RnnMemory(
            box=state[k:].copy(),
            pairs={key: float(y) for key, y in zip(keys, state[:k], strict=True)},
        )
        return ControllerOutput(
            velocity=u, memory=new_memory, value=0.5 * float(step.e @ step.e)
        )


def make_controller(
    config: RnnConfig,
    kinematics: ArmKinematics,
    obstacles,
    spheres: ArmSpheres | None,
    period: float = DEFAULT_CONTROL_PERIOD,
) -> RnnController:
    """Returns the RNN controller (the ``run_scenario`` factory's signature,
    with the config first)."""
    return RnnController(kinematics, config, obstacles, spheres, period=period)
