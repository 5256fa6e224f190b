"""The ADP baseline: the critic's pure functions and short kinematic episodes."""

import numpy as np
import pytest
from helpers import baseline_factory
from helpers import kinematic_scenario as _scenario
from pydrake.systems.analysis import Simulator

from hjb_drake.apps.episode.diagram import build_diagram
from hjb_drake.apps.episode.preflight import run_preflight
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.control import laws
from hjb_drake.control.baselines import adp
from hjb_drake.geometry.arm_spheres import make_arm_spheres
from hjb_drake.task_space import pose_error


def _factory(config=None):
    return baseline_factory(adp.AdpConfig() if config is None else config)


Q = np.array([100.0] * 3 + [10.0] * 3)
R = np.array([0.5] * 3 + [1.0] * 3)
Q0 = np.array([0.1, -1.2, 1.4, -1.7, -1.5, 0.3])


@pytest.fixture(scope="module")
def regulation(scenarios_file):
    return run_scenario(
        _scenario(scenarios_file, "regulation"),
        controller_factory=_factory(adp.AdpConfig()),
    )


def test_quadratic_features_and_weights():
    rng = np.random.default_rng(0)
    e = rng.normal(size=6)
    A = rng.normal(size=(6, 6))
    P = A + A.T
    phi, gradient = adp.quadratic_features(e)
    W = adp.quadratic_weights(P)
    assert phi.shape == (21,) and gradient.shape == (21, 6)
    assert W @ phi == pytest.approx(0.5 * e @ P @ e)
    assert np.allclose(gradient.T @ W, P @ e)


def test_obstacle_feature_gradient_matches_finite_differences(kinematics):
    spheres = make_arm_spheres()
    centers = np.array([[-0.3, 0.2, 0.4], [0.2, -0.4, 0.3]])
    radii = np.array([0.05, 0.1])
    X_r = kinematics.pose(Q0)
    X_r[:3] += [0.05, -0.03, 0.02]  # position error only: ∂e/∂q = J is exact

    def psi(q):
        e = pose_error(kinematics.pose(q), X_r)
        return adp.obstacle_features(
            e, kinematics.jacobian(q), spheres.at(q), centers, radii, 20.0
        )

    _, gradient = psi(Q0)
    h = 1e-6
    numeric = np.column_stack(
        [(psi(Q0 + h * d)[0] - psi(Q0 - h * d)[0]) / (2 * h) for d in np.eye(6)]
    )
    assert np.allclose(gradient, numeric, rtol=1e-5, atol=1e-9)


def test_weight_update_is_zero_when_residual_and_lyapunov_term_vanish(kinematics):
    J = kinematics.jacobian(Q0)
    e = np.array([0.05, -0.02, 0.03, 0.01, -0.02, 0.015])
    _, gradient = adp.quadratic_features(e)
    Phi = gradient @ J
    W0 = adp.quadratic_weights(10.0 * np.eye(6))
    # δ = eᵀQe - ¼ Ŵᵀ Φ R⁻¹ Φᵀ Ŵ for the greedy policy: scale Ŵ to make it 0.
    curvature = W0 @ (Phi / R) @ Phi.T @ W0
    W = W0 * np.sqrt(4.0 * (e @ (Q * e)) / curvature)
    step = adp.critic_weight_rate(W, Phi, J, e, Q, R, 0.0, 10.0)
    assert step.delta == pytest.approx(0.0, abs=1e-12)
    assert not step.lyapunov_active  # eᵀJu < 0: the Lyapunov function decreases
    assert np.allclose(step.rate, 0.0, atol=1e-12)
    # Away from δ = 0 the update is not zero.
    assert (
        np.linalg.norm(adp.critic_weight_rate(W0, Phi, J, e, Q, R, 0.0, 10.0).rate) > 0
    )


def test_lyapunov_term_turns_the_decrease_back_on(kinematics):
    J = kinematics.jacobian(Q0)
    e = np.array([0.05, -0.02, 0.03, 0.01, -0.02, 0.015])
    _, gradient = adp.quadratic_features(e)
    Phi = gradient @ J
    W = -adp.quadratic_weights(np.eye(6))  # an inadmissible critic: eᵀJu > 0
    step = adp.critic_weight_rate(W, Phi, J, e, Q, R, 0.0, 10.0)
    assert step.lyapunov_active
    # Moving Ŵ along the Lyapunov term alone lowers eᵀJu.
    lyapunov_rate = 5.0 * Phi @ ((J.T @ e) / R)
    u_after = adp.critic_policy(W + 1e-3 * lyapunov_rate, Phi, R)
    assert e @ J @ u_after < e @ J @ step.velocity


def test_residual_is_the_hjb_controllers_residual(kinematics):
    controller = adp.AdpController(kinematics, adp.AdpConfig())
    J = kinematics.jacobian(Q0)
    e = np.array([0.05, -0.02, 0.03, 0.01, -0.02, 0.015])
    _, Phi = controller.features(Q0, e, J)
    W = adp.initial_weights(20.0, 0, 0.0)
    step = adp.critic_weight_rate(W, Phi, J, e, controller.Q, controller.R, 0.0, 10.0)
    expected = laws.hjb_residual(step.velocity, e, controller.Q, controller.R)
    assert -step.delta / (e @ (controller.Q * e)) == pytest.approx(expected)


def test_converges_on_regulation(regulation):
    assert regulation.converged
    assert regulation.convergence_time < 5.0
    assert regulation.final_sign_flips == 0
    assert not np.any(regulation.fault)
    assert np.all(np.isfinite(regulation.u))


def test_value_decreases_and_weights_stay_finite(regulation, scenarios_file):
    value = regulation.value
    assert np.all(np.isfinite(value))
    assert value[-1] < 1e-6 * value[0]
    assert np.mean(np.diff(value) > 0.0) < 0.05
    # The weights at the end of a (shorter) episode, read from the context.
    scenario = _scenario(scenarios_file, "regulation", duration=2.0)
    hjb = build_diagram(scenario, controller_factory=_factory(adp.AdpConfig()))
    simulator = Simulator(hjb.diagram)
    context = simulator.get_mutable_context()
    hjb.station.set_initial_positions(hjb.diagram, context, run_preflight(scenario).q0)
    simulator.AdvanceTo(scenario.duration)
    controller_context = hjb.controller.GetMyContextFromRoot(context)
    memory = hjb.controller.memory(controller_context)
    assert np.all(np.isfinite(memory.weights))
    initial = adp.initial_weights(20.0, 0, 0.0)
    assert not np.allclose(memory.weights, initial)  # it learned something
    assert np.linalg.norm(memory.weights) < 10.0 * np.linalg.norm(initial)


@pytest.mark.parametrize("angular_speed, max_error", [(0.5, 5e-3), (1.5, 5e-3)])
def test_tracks_the_circle(scenarios_file, angular_speed, max_error):
    # 1.5 rad/s is the paper's speed, where it reports ADP oscillating; with
    # the feed-forward J⁺Ẋ_r the error here stays about 1.6 mm (0.3 mm at
    # 0.5 rad/s) with no oscillation.
    scenario = _scenario(
        scenarios_file, "tracking_circle", duration=4.0, angular_speed=angular_speed
    )
    result = run_scenario(scenario, controller_factory=_factory(adp.AdpConfig()))
    late = result.times >= 3.0
    assert np.max(np.linalg.norm(result.e[late, :3], axis=1)) < max_error


def test_regulation_obstacle_keeps_clear(scenarios_file):
    # The start configuration already touches the obstacle (-0.09 cm) and the
    # goal lies in contact too, so it cannot both converge and stay clear:
    # after the first 0.2 s it keeps about 2 cm of clearance (2.2 cm
    # measured) and is still 3 cm from the goal at 5 s.
    scenario = _scenario(scenarios_file, "regulation_obstacle")
    result = run_scenario(scenario, controller_factory=_factory(adp.AdpConfig()))
    assert np.isfinite(result.min_clearance)
    assert np.all(np.isfinite(result.u))
    assert np.min(result.clearance[result.times >= 0.2]) > 0.01


def test_deterministic(scenarios_file):
    scenario = _scenario(scenarios_file, "regulation", duration=0.5)
    first = run_scenario(scenario, controller_factory=_factory(adp.AdpConfig()))
    second = run_scenario(scenario, controller_factory=_factory(adp.AdpConfig()))
    assert np.array_equal(first.u, second.u)
    assert np.array_equal(first.value, second.value)


def test_the_rate_handed_to_the_integration_is_the_one_it_would_compute(
    kinematics, monkeypatch
):
    # (The controller hands integrate_critic the rate it computed for its
    # command: the weights must be those integrate_critic computes alone,
    # bit for bit, over one substep and over several, and the handed rate
    # is not computed again.)
    J = kinematics.jacobian(Q0)
    e = np.array([0.05, -0.02, 0.03, 0.01, -0.02, 0.015])
    _, gradient = adp.quadratic_features(e)
    Phi = gradient @ J
    calls = []
    rate = adp.critic_weight_rate

    def counted(*args):
        calls.append(1)
        return rate(*args)

    monkeypatch.setattr(adp, "critic_weight_rate", counted)
    for W, learning_rate, substeps in (
        (adp.quadratic_weights(10.0 * np.eye(6)), 10.0, 1),
        (-adp.quadratic_weights(np.eye(6)), 5e4, 13),
    ):
        first = rate(W, Phi, J, e, Q, R, 0.0, learning_rate)
        calls.clear()
        alone = adp.integrate_critic(W, Phi, J, e, Q, R, 0.0, learning_rate, 0.008)
        assert len(calls) == substeps
        calls.clear()
        handed = adp.integrate_critic(
            W, Phi, J, e, Q, R, 0.0, learning_rate, 0.008, first=first
        )
        assert len(calls) == substeps - 1
        assert alone[0].tobytes() == handed[0].tobytes()
        assert alone[1] == handed[1]
