"""The SVF CLIK baseline: the filter, the task-priority step, and episodes."""

import numpy as np
import pytest
from helpers import baseline_factory, minus_rounding, plus_rounding
from helpers import kinematic_scenario as _scenario

from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.control.baselines.svf_clik import (
    SvfClikConfig,
    filtered_inverse,
    filtered_singular_values,
    svf_clik_velocity,
    task_priority_velocity,
)
from hjb_drake.control.configs import HjbConfig


def _factory(config=None):
    return baseline_factory(SvfClikConfig() if config is None else config)


NU, SIGMA0 = 10.0, 5e-3


@pytest.fixture(scope="module")
def obstacle_runs(scenarios_file):
    scenario = _scenario(scenarios_file, "regulation_obstacle")
    svf = run_scenario(scenario, controller_factory=_factory())
    # (The paper's law: the packaged scenario's own is hjb_reach.)
    scenario.controller = HjbConfig()
    return svf, run_scenario(scenario)


def test_filter_values():
    s = np.array([0.0, 1e-4, 1e-2, 0.1, 1.0, 10.0])
    h = filtered_singular_values(s, NU, SIGMA0)
    assert h[0] == pytest.approx(SIGMA0)
    assert np.all(np.diff(h) > 0.0)
    # h(0) = σ₀ exactly: the bound is reached.
    assert np.all(h >= minus_rounding(np.maximum(s, SIGMA0)))
    np.testing.assert_allclose(h[-2:], s[-2:], rtol=1e-3)


def test_filtered_inverse_is_the_pseudo_inverse_when_well_conditioned(kinematics):
    rng = np.random.default_rng(3)
    checked = 0
    while checked < 10:
        q = rng.uniform(-np.pi, np.pi, 6)
        q[2] = rng.choice([-1, 1]) * rng.uniform(0.3, 2.8)
        J = kinematics.jacobian(q)
        s = np.linalg.svd(J, compute_uv=False)
        if s[-1] < 0.1:
            continue
        checked += 1
        J_pinv = np.linalg.pinv(J)
        J_sharp = filtered_inverse(J, NU, SIGMA0)
        # Same singular vectors: the 2-norm gap is the largest 1/σ − 1/h(σ).
        gap = np.max(1.0 / s - 1.0 / filtered_singular_values(s, NU, SIGMA0))
        assert np.linalg.norm(J_sharp - J_pinv, 2) == pytest.approx(gap, rel=1e-6)
        assert gap * s[-1] < 2 * SIGMA0 / s[-1]
        assert np.linalg.norm(J_sharp - J_pinv, 2) / np.linalg.norm(J_pinv, 2) < 0.05
        np.testing.assert_allclose(J @ J_sharp, np.eye(6), atol=0.05)
    # With σ₀ → 0 the filter is the pseudo-inverse to rounding.
    np.testing.assert_allclose(filtered_inverse(J, NU, 1e-12), J_pinv, atol=1e-9)


def test_filtered_inverse_is_bounded_at_a_singularity(kinematics):
    # Elbow straight: the UR10's classic singularity.
    J = kinematics.jacobian(np.array([0.3, -1.2, 0.0, -1.0, 1.2, 0.4]))
    s = np.linalg.svd(J, compute_uv=False)
    assert s[-1] < 1e-8
    J_sharp = filtered_inverse(J, NU, SIGMA0)
    norm = np.linalg.norm(J_sharp, 2)
    assert np.all(np.isfinite(J_sharp))
    assert norm <= plus_rounding(1.0 / SIGMA0)
    assert norm > 0.9 / SIGMA0
    # A rank-deficient random matrix too.
    rng = np.random.default_rng(0)
    B = rng.normal(size=(6, 4)) @ rng.normal(size=(4, 6))
    # Its two zero singular values filter to h = σ₀: the norm is at the bound.
    assert np.linalg.norm(filtered_inverse(B, NU, SIGMA0), 2) <= plus_rounding(
        1.0 / SIGMA0
    )


def test_task_priority_keeps_the_obstacle_rows_and_reduces_to_clik(kinematics):
    rng = np.random.default_rng(1)
    J = kinematics.jacobian(np.array([0.2, -1.3, 1.6, -1.8, -1.5, 0.1]))
    xdot = rng.normal(size=6) * 0.2
    A = rng.normal(size=(2, 6)) * 0.3
    rates = np.array([0.05, 0.02])
    u = task_priority_velocity(J, xdot, A, rates, NU, SIGMA0)
    np.testing.assert_allclose(A @ u, rates, atol=1e-3)
    # Without a conflict (rates = what plain CLIK gives) it is plain CLIK:
    # exactly without the filter, up to the filter's O(σ₀/σ²) with it.
    for sigma0, tolerance in [(1e-12, 1e-9), (SIGMA0, 1e-2)]:
        u_0 = filtered_inverse(J, NU, sigma0) @ xdot
        u_same = task_priority_velocity(J, xdot, A, A @ u_0, NU, sigma0)
        np.testing.assert_allclose(u_same, u_0, atol=tolerance * np.linalg.norm(u_0))
    # A pair at the influence distance does not change the command.
    e = rng.normal(size=6) * 0.05
    config = SvfClikConfig()
    u_clik = svf_clik_velocity(J, e, np.zeros(6), config)
    u_edge = svf_clik_velocity(
        J, e, np.zeros(6), config, A[:1], [config.influence_distance]
    )
    np.testing.assert_allclose(u_edge, u_clik, atol=1e-2 * np.linalg.norm(u_clik))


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


def test_gain_scales_convergence(scenarios_file):
    scenario = _scenario(scenarios_file, "regulation", duration=5.0)
    fast = run_scenario(scenario, controller_factory=_factory(SvfClikConfig(gain=2.0)))
    assert fast.converged
    assert fast.convergence_time < 0.7 * 2.2


def test_tracks_a_slow_circle(scenarios_file):
    scenario = _scenario(scenarios_file, "tracking_circle", duration=4.0)
    scenario.target.angular_speed = 0.5
    result = run_scenario(scenario, controller_factory=_factory())
    late = result.times >= 3.0
    assert np.max(np.linalg.norm(result.e[late, :3], axis=1)) < 5e-3


def test_regulation_obstacle_clearance_beats_the_hjb_law(obstacle_runs):
    svf, hjb = obstacle_runs
    assert np.isfinite(svf.min_clearance)
    # The scenario starts with the upper arm touching the obstacle (about
    # -1 mm), so both runs share that minimum at t = 0; after it the HJB law
    # goes 4 cm into the obstacle and SVF CLIK keeps several centimetres.
    assert svf.min_clearance > hjb.min_clearance
    after_start = svf.times >= 0.25
    assert np.min(svf.clearance[after_start]) > 0.05
    assert np.min(hjb.clearance[after_start]) < -0.03
    # The target pose needs the wrist at the obstacle (on every IK branch),
    # so the obstacle task holds the arm short of it: no convergence.
    assert not svf.converged
    assert np.all(np.isfinite(svf.u))
