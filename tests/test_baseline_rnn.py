"""The RNN baseline: the dual network against Drake's QP solvers, the
obstacle inequalities in one tick, and episodes."""

import numpy as np
import pytest
from helpers import baseline_factory
from helpers import kinematic_scenario as _scenario
from hypothesis import given
from hypothesis import strategies as st
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions

from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.control.baselines import rnn
from hjb_drake.control.baselines.obstacle_terms import closest_pairs, obstacle_arrays
from hjb_drake.control.baselines.rnn import (
    RnnConfig,
    assemble_qp,
    integrate_network,
    network_residual,
    solve_qp_rnn,
)
from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.sim.configs import SphereObstacle
from hjb_drake.systems.velocity_controller import ControllerInput
from hjb_drake.task_space import pose_error


def _factory(config=None):
    return baseline_factory(RnnConfig() if config is None else config)


def _solve_with_drake(qp):
    prog = MathematicalProgram()
    u = prog.NewContinuousVariables(qp.H.shape[0], "u")
    prog.AddQuadraticCost(qp.H, qp.f, u, is_convex=True)
    if qp.b.size:
        prog.AddLinearConstraint(qp.A, np.full(qp.b.size, -np.inf), qp.b, u)
    prog.AddBoundingBoxConstraint(qp.lower, qp.upper, u)
    solver = ClarabelSolver()
    options = SolverOptions()
    for name in ["tol_gap_abs", "tol_gap_rel", "tol_feas"]:
        options.SetOption(solver.id(), name, 1e-12)
    result = solver.Solve(prog, None, options)
    assert result.is_success()
    return result.get_x_val()


def _obstacle_in_the_way(kinematics, spheres, q, u, gap, side=None):
    """An obstacle just ahead of the arm sphere that u moves fastest (moved
    sideways by the vector `side`, if given)."""
    at = spheres.at(q)
    speeds = np.linalg.norm(at.jacobians @ u, axis=1)
    b = int(np.argmax(speeds))
    direction = at.jacobians[b] @ u / speeds[b]
    if side is not None:
        direction = direction + side
        direction /= np.linalg.norm(direction)
    radius = 0.05
    center = at.centers[b] + direction * (at.radii[b] + radius + gap)
    return SphereObstacle(center=list(center), radius=radius)


def _random_qps(kinematics, spheres, config, count, seed):
    """QPs at random configurations, an obstacle near the way of the command
    and a task velocity that asks for 3 times the joint-velocity limits."""
    rng = np.random.default_rng(seed)
    limits = kinematics.velocity_limits()
    qps = []
    while len(qps) < count:
        q = rng.uniform(-np.pi, np.pi, 6)
        q[2] = rng.choice([-1, 1]) * rng.uniform(0.5, 2.6)
        J = kinematics.jacobian(q)
        if np.linalg.svd(J, compute_uv=False)[-1] < 0.05:
            continue
        xdot = rng.normal(size=6)
        u_free = np.linalg.solve(J, xdot)
        scale = 3.0 / np.max(np.abs(u_free) / limits)
        xdot, u_free = xdot * scale, u_free * scale
        obstacle = _obstacle_in_the_way(
            kinematics,
            spheres,
            q,
            u_free,
            gap=rng.uniform(0.005, 0.06),
            side=rng.normal(size=3),
        )
        centers, radii = obstacle_arrays([obstacle])
        pairs = closest_pairs(
            spheres.at(q), centers, radii, influence_distance=config.influence_distance
        )
        qps.append(
            assemble_qp(
                J,
                xdot,
                config.task_weight,
                q,
                kinematics.position_limits(),
                limits,
                config.limit_gain,
                pairs.gradient,
                pairs.clearance,
                obstacle_gain=config.obstacle_gain,
                safety_distance=config.safety_distance,
                max_escape_speed=config.max_escape_speed,
            )
        )
    return qps


def test_the_network_equals_the_qp_solution(kinematics, spheres):
    config = RnnConfig()
    obstacle_active = box_active = 0
    for qp in _random_qps(kinematics, spheres, config, count=6, seed=7):
        assert qp.b.size >= 1
        info = {}
        u, state = solve_qp_rnn(
            qp.H,
            qp.f,
            qp.A,
            qp.b,
            qp.lower,
            qp.upper,
            None,
            config.substeps,
            config.time_constant,
            duration=DEFAULT_CONTROL_PERIOD,
            tolerance=config.network_tolerance,
            info=info,
        )
        u_drake = _solve_with_drake(qp)
        assert np.linalg.norm(u - u_drake) < 1e-4
        # The network reaches equilibrium inside one tick, from a cold start.
        assert info["steps"] < config.substeps
        assert (
            network_residual(qp.H, qp.f, qp.A, qp.b, qp.lower, qp.upper, u, state)
            < 1e-6
        )
        obstacle_active += int(np.any(qp.A @ u_drake > qp.b - 1e-7))
        box_active += int(
            np.any((u_drake < qp.lower + 1e-7) | (u_drake > qp.upper - 1e-7))
        )
        # Warm-started from its own state it stays put.
        again = {}
        solve_qp_rnn(
            qp.H,
            qp.f,
            qp.A,
            qp.b,
            qp.lower,
            qp.upper,
            state,
            config.substeps,
            config.time_constant,
            duration=DEFAULT_CONTROL_PERIOD,
            tolerance=config.network_tolerance,
            info=again,
        )
        assert again["steps"] == 0
    # The QPs did exercise both kinds of constraint.
    assert obstacle_active >= 3
    assert box_active >= 3


def _network_as_written(M, c, lo, hi, y, alpha, steps, tolerance):
    # The substeps as the docstring writes them, in fresh arrays.
    residual = np.inf
    for taken in range(steps + 1):
        z = M @ y + c
        rate = np.maximum(np.minimum(z - y, hi), lo) - z
        if taken % rnn._CHECK_EVERY == 0 or taken == steps:
            residual = float(np.abs(rate).max())
            if residual < tolerance or taken == steps:
                break
        y = y + alpha * rate
    return taken, residual, y


def _network_case(seed, size):
    # A scaled network as solve_qp_rnn builds one: M symmetric positive
    # semidefinite of unit norm, some rows without a lower bound.
    rng = np.random.default_rng(seed)
    root = rng.normal(size=(size, size))
    M = root @ root.T
    M /= np.linalg.eigvalsh(M)[-1]
    c = rng.normal(size=size)
    lo = np.where(rng.random(size) < 0.3, -np.inf, rng.uniform(-2.0, 0.0, size))
    hi = rng.uniform(0.0, 2.0, size)
    return M, c, lo, hi, rng


def _assert_substeps_as_written(M, c, lo, hi, y0, alpha, steps, tolerance):
    # The compiled substeps sum M y in row order, numpy's BLAS in its own:
    # the same network to rounding, stopped after the same substeps.
    y = y0.copy()
    taken, residual = integrate_network(M, c, lo, hi, y, alpha, steps, tolerance)
    expected_taken, expected_residual, expected_y = _network_as_written(
        M, c, lo, hi, y0, alpha, steps, tolerance
    )
    assert taken == expected_taken
    scale = 1.0 + np.abs(expected_y).max() + np.abs(c).max()
    assert residual == pytest.approx(expected_residual, rel=1e-9, abs=1e-12 * scale)
    np.testing.assert_allclose(y, expected_y, rtol=0, atol=1e-12 * scale)
    return taken


@given(st.integers(0, 2**32 - 1), st.integers(1, 12), st.integers(0, 400))
def test_the_compiled_substeps_are_the_written_ones(seed, size, steps):
    # (Every substep run: an early stop at a tolerance is tested below, on
    # fixed cases, where no residual lands within rounding of it.)
    M, c, lo, hi, rng = _network_case(seed, size)
    y0 = rng.normal(size=size) * rng.choice([0.0, 1.0])
    alpha = float(rng.uniform(0.05, 1.0))
    taken = _assert_substeps_as_written(M, c, lo, hi, y0, alpha, steps, 0.0)
    assert taken == steps


def test_the_compiled_substeps_keep_numpys_nan():
    # A NaN in the state spreads as numpy's minimum and maximum spread it:
    # the residual is NaN, so the network never reads as settled.
    M, c, lo, hi, _ = _network_case(1, 4)
    y = np.array([0.0, np.nan, 0.0, 0.0])
    taken, residual = integrate_network(M, c, lo, hi, y, 1.0, 8, 1e-9)
    assert taken == 8
    assert np.isnan(residual)


def test_the_compiled_substeps_stop_where_the_written_ones_do():
    # The controller's settings (tolerance 1e-9, 3000 substeps, cold start):
    # the networks stop at once, part way, or run out, and in every case
    # after the same substeps, at the same state.
    outcomes = set()
    for seed in range(20):
        M, c, lo, hi, _ = _network_case(seed, 6)
        taken = _assert_substeps_as_written(M, c, lo, hi, np.zeros(6), 1.0, 3000, 1e-9)
        outcomes.add(
            "at once" if taken == 0 else "ran out" if taken == 3000 else "part"
        )
    assert outcomes == {"at once", "part", "ran out"}


def test_obstacle_constraints_hold_to_first_order_in_a_tick(kinematics, spheres):
    config = RnnConfig()
    q = np.array([0.2, -1.3, 1.6, -1.8, -1.5, 0.1])
    X, J = kinematics.pose_and_jacobian(q)
    # A target that plain CLIK would reach by driving the arm into the
    # obstacle placed just ahead of it.
    q_goal = q + np.array([0.3, 0.2, -0.2, 0.1, 0.0, 0.0])
    X_r = kinematics.pose(q_goal)
    e = pose_error(X, X_r)
    K = config.gain * config.feedback_rate
    u_clik = np.linalg.solve(J, -K * e)
    obstacle = _obstacle_in_the_way(kinematics, spheres, q, u_clik, gap=0.03)
    controller = rnn.make_controller(config, kinematics, [obstacle], spheres)
    step = ControllerInput(
        t=0.0,
        q=q,
        v=np.zeros(6),
        X=X,
        J=J,
        X_r=X_r,
        twist=np.zeros(6),
        e=e,
        collision_cost=0.0,
    )
    output = controller.compute(step, rnn.RnnMemory(box=np.zeros(6)))
    u = output.velocity
    centers, radii = obstacle_arrays([obstacle])
    pairs = closest_pairs(
        spheres.at(q),
        centers,
        radii,
        influence_distance=config.influence_distance,
        max_pairs_per_obstacle=config.max_pairs_per_obstacle,
        min_separation=config.min_pair_separation,
    )
    assert pairs.size >= 1
    allowed = -config.obstacle_gain * (pairs.clearance - config.safety_distance)
    # ḋ_j >= −k_o (d_j − d_s) for every active pair, while CLIK breaks it.
    assert np.all(pairs.gradient @ u >= allowed - 1e-6)
    assert np.any(pairs.gradient @ u_clik < allowed - 0.1)
    # One tick later the true clearance is the first-order one up to O(T²).
    T = DEFAULT_CONTROL_PERIOD
    clearance_after = spheres.clearances(q + T * u, centers, radii)[pairs.sphere, 0]
    predicted_bound = pairs.clearance + T * allowed
    assert np.all(clearance_after >= predicted_bound - 1e-4)
    clik_after = spheres.clearances(q + T * u_clik, centers, radii)[pairs.sphere, 0]
    assert np.min(clik_after) < np.min(predicted_bound) - 1e-3
    # The memory carries the pairs' duals to the next tick.
    assert set(output.memory.pairs) == set(pairs.keys())


def test_converges_on_regulation(scenarios_file):
    result = run_scenario(
        _scenario(scenarios_file, "regulation", duration=5.0),
        controller_factory=_factory(),
    )
    assert result.converged
    assert result.convergence_time < 5.0
    assert result.final_sign_flips == 0
    assert np.linalg.norm(result.u[-1]) < 1e-3
    assert not np.any(result.fault)


def test_tracks_a_slow_circle(scenarios_file):
    scenario = _scenario(scenarios_file, "tracking_circle", duration=4.0)
    scenario.target.angular_speed = 0.5
    result = run_scenario(scenario, controller_factory=_factory())
    late = result.times >= 3.0
    assert np.max(np.linalg.norm(result.e[late, :3], axis=1)) < 5e-3


def test_regulation_obstacle_keeps_clearance(scenarios_file, monkeypatch):
    config = RnnConfig()
    steps = []

    def counting_solver(*args, **kwargs):
        info = {}
        result = solve_qp_rnn(*args, info=info, **kwargs)
        steps.append(info["steps"])
        return result

    monkeypatch.setattr(rnn, "solve_qp_rnn", counting_solver)
    result = run_scenario(
        _scenario(scenarios_file, "regulation_obstacle"),
        controller_factory=_factory(config),
    )
    # Warm-started, the network settles well inside every tick.
    assert max(steps) < config.substeps / 4
    assert np.isfinite(result.min_clearance)
    assert np.all(np.isfinite(result.u))
    # The start has the upper arm touching the obstacle (about -1 mm); after
    # it the constraints hold the spheres at d_s = 2 cm, which the observer's
    # exact geometry sees as about 1 cm.
    after_start = result.times >= 0.25
    assert np.min(result.clearance[after_start]) > 0.005
    # The target needs the wrist at the obstacle: the arm stops short of it.
    assert not result.converged
