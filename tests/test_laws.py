import numpy as np
import pytest
from helpers import plus_rounding
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hjb_drake.control import hjb_kernel, laws

finite = st.floats(-1.0, 1.0, allow_nan=False)
joint_angles = arrays(np.float64, 6, elements=st.floats(-np.pi, np.pi))
errors = arrays(np.float64, 6, elements=finite)
weights = arrays(np.float64, 6, elements=st.floats(1e-2, 1e6))
costs = st.floats(0.0, 10.0)
# Derandomized: the same examples on every run, so CI cannot flake.
PROPERTY = settings(
    max_examples=150,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.filter_too_much],
)
# Configurations away from the UR10's elbow (q3 = 0) and wrist (q5 = 0, π)
# singularities, for the tests that need an invertible Jacobian.
regular_angles = st.tuples(
    st.floats(-np.pi, np.pi),
    st.floats(-2.9, -0.25),
    st.floats(0.4, 2.6),
    st.floats(-np.pi, np.pi),
    st.floats(0.4, 2.7),
    st.floats(-np.pi, np.pi),
).map(np.array)


@PROPERTY
@given(q=joint_angles, e=errors, Q=weights, R=weights, cost=costs)
def test_regulation_satisfies_hjb_equation(kinematics, q, e, Q, R, cost):
    J = kinematics.jacobian(q)
    assume(np.linalg.norm(J.T @ e) > 1e-6)
    u = laws.hjb_regulation_velocity(J, e, Q, R, cost)
    rhs = e @ (Q * e) + cost
    # Equation (10): uᵀRu = eᵀQe + C_o, to rounding.
    assert abs(u @ (R * u) - rhs) <= 1e-9 * rhs
    # Lyapunov decrease: eᵀJu <= 0.
    assert e @ (J @ u) <= 1e-12 * np.linalg.norm(e) * np.linalg.norm(J @ u)
    assert abs(laws.hjb_residual(u, e, Q, R, cost)) < 1e-9


@PROPERTY
@given(q=regular_angles, e=errors, Q=weights, R=weights, twist=errors)
def test_tracking_adds_feedforward_that_moves_with_the_target(
    kinematics, q, e, Q, R, twist
):
    J = kinematics.jacobian(q)
    # (Regular angles keep σ_min above 0.1 for about 80 % of the draws.)
    assume(np.linalg.svd(J, compute_uv=False)[-1] > 0.1)
    u = laws.hjb_tracking_velocity(J, e, Q, R, twist)
    feedback = laws.hjb_regulation_velocity(J, e, Q, R)
    # Away from singularities J⁺ is exact, so J (u - u_feedback) = Ẋ_r,
    # whatever the error (the feedback is zero at the goal).
    assert np.allclose(J @ (u - feedback), twist, atol=1e-9)
    # The feedback part satisfies (10) with C_o = 0 wherever it acts.
    if np.linalg.norm(J.T @ e) > 1e-6:
        assert np.isclose(feedback @ (R * feedback), e @ (Q * e), rtol=1e-9)


@PROPERTY
@given(
    u=arrays(np.float64, 6, elements=st.floats(-50.0, 50.0)),
    limits=arrays(np.float64, 6, elements=st.floats(0.1, 5.0)),
)
def test_saturation_keeps_direction_and_limits(u, limits):
    scaled, scale = laws.saturate_velocity(u, limits)
    assert np.all(np.abs(scaled) <= limits * (1 + 1e-12))
    assert 0.0 < scale <= plus_rounding(1.0)  # 1 when nothing exceeds a limit
    assert np.allclose(scaled, scale * u)
    if np.all(np.abs(u) <= limits):
        assert scale == 1.0 and np.array_equal(scaled, u)
    else:
        # Some joint sits exactly at its limit: no more scaling than needed.
        assert np.isclose(np.max(np.abs(scaled) / limits), 1.0)


@PROPERTY
@given(
    u=arrays(
        np.float64,
        6,
        elements=st.floats(allow_nan=True, allow_infinity=True, width=64),
    ),
    limits=arrays(np.float64, 6, elements=st.floats(0.1, 5.0)),
)
def test_saturation_equals_its_numpy_definition(u, limits):
    # The per-step Python-float path gives numpy's numbers bit for bit, and
    # a non-finite command stays non-finite (the law's fault check sees it).
    with np.errstate(all="ignore"):  # (inf / limit, inf * 0: as numpy gives)
        peak = float((np.abs(u) / limits).max())
        scale = 1.0 if peak <= 1.0 else 1.0 / peak
        scaled, got = laws.saturate_velocity(u, limits)
        expected = u if scale == 1.0 else u * scale
    assert got == scale or (np.isnan(got) and np.isnan(scale))
    assert np.array_equal(scaled, expected, equal_nan=True)


def test_saturation_broadcasts_a_scalar_limit_and_takes_a_zero_one():
    # A scalar limit (one for every joint) broadcasts as numpy does, and a
    # zero limit gives numpy's inf ratio (the command scaled to zero).
    _, scalar_scale = laws.saturate_velocity(np.array([3.0, -1.0]), 2.0)
    assert scalar_scale == 2.0 / 3.0
    with np.errstate(all="ignore"):
        zeroed, zero_scale = laws.saturate_velocity(
            np.array([0.5, 1.0]), np.array([1.0, 0.0])
        )
    assert zero_scale == 0.0 and np.array_equal(zeroed, np.zeros(2))


def test_guards_give_zero_feedback_not_nan(kinematics):
    J = kinematics.jacobian(np.array([0.1, -1.2, 1.4, -1.7, -1.5, 0.3]))
    Q, R = np.full(6, 100.0), np.ones(6)
    # At the goal, with a collision cost: the paper's formula is 0/0 · sqrt(C).
    u = laws.hjb_regulation_velocity(J, np.zeros(6), Q, R, collision_cost=2.0)
    assert np.all(u == 0.0)
    # e in the left null space of a singular Jacobian: no direction.
    J_singular = J.copy()
    J_singular[:, :] = 0.0
    J_singular[0, :] = 1.0
    e = np.array([0.0, 1e-2, 0.0, 0.0, 0.0, 0.0])
    assert np.all(laws.hjb_regulation_velocity(J_singular, e, Q, R) == 0.0)
    # Just above the threshold the magnitude is still exactly the HJB one.
    e_small = np.full(6, 1e-7)
    u_small = laws.hjb_regulation_velocity(J, e_small, Q, R)
    assert np.isclose(u_small @ u_small, e_small @ (Q * e_small), rtol=1e-9)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input_gives_zero_command_and_fault(kinematics, bad):
    J = kinematics.jacobian(np.array([0.1, -1.2, 1.4, -1.7, -1.5, 0.3]))
    Q, R, limits = np.full(6, 100.0), np.ones(6), np.full(6, 2.0)
    e = np.full(6, 0.1)
    cases = [
        {"J": J, "e": np.where(np.arange(6) == 2, bad, e)},
        {"J": np.where(np.eye(6, dtype=bool), bad, J), "e": e},
        {"J": J, "e": e, "collision_cost": bad},
        {"J": J, "e": e, "xdot_r": np.array([0, 0, bad, 0, 0, 0])},
    ]
    for case in cases:
        command = laws.hjb_command(Q=Q, R=R, velocity_limits=limits, **case)
        assert command.fault
        assert np.array_equal(command.velocity, np.zeros(6))
    healthy = laws.hjb_command(J, e, Q, R, limits)
    assert not healthy.fault and np.all(np.isfinite(healthy.velocity))


def test_damped_pseudoinverse(kinematics):
    J = kinematics.jacobian(np.array([0.1, -1.2, 1.4, -1.7, -1.5, 0.3]))
    assert np.allclose(laws.damped_pseudoinverse(J), np.linalg.pinv(J))
    # Elbow straight: a singular Jacobian; the damped inverse stays bounded.
    J_singular = kinematics.jacobian(np.array([0.1, -1.2, 0.0, -1.7, -1.5, 0.3]))
    assert np.linalg.svd(J_singular, compute_uv=False)[-1] < 1e-9
    inverse = laws.damped_pseudoinverse(J_singular, max_damping=0.05)
    assert np.all(np.isfinite(inverse))
    assert np.linalg.norm(inverse, 2) <= 1.0 / (2 * 0.05) + 1e-9


def test_collision_cost_is_the_exponential_form():
    p = np.array([0.1, 0.0, 0.0])
    centers = np.array([[0.0, 0.0, 0.0], [0.0, 0.2, 0.0]])
    expected = 5.0 * np.exp(-50.0 * 0.1) + 5.0 * np.exp(-50.0 * np.hypot(0.1, 0.2))
    assert np.isclose(laws.collision_cost(p, centers, 5.0, 50.0), expected)
    assert laws.collision_cost(p, np.zeros((0, 3)), 5.0, 50.0) == 0.0
    # Falls by e^-5 within 10 cm, as the paper says of k = 50.
    near = laws.collision_cost([0, 0, 0], [[0, 0, 0]], 1.0, 50.0)
    far = laws.collision_cost([0.1, 0, 0], [[0, 0, 0]], 1.0, 50.0)
    assert np.isclose(far / near, np.exp(-5.0))


def test_collision_cost_with_scalar_weights_is_the_per_obstacle_weights_bit_for_bit():
    rng = np.random.default_rng(3)
    for count in (1, 2, 5, 17):
        centers = rng.normal(size=(count, 3))
        p = rng.normal(size=3)
        scalar = laws.collision_cost(p, centers, 5.0, 50.0)
        per_obstacle = laws.collision_cost(
            p, centers, np.full(count, 5.0), np.full(count, 50.0)
        )
        assert scalar == per_obstacle


@PROPERTY
@given(q=joint_angles, e=errors, scale_q=st.floats(1.0, 1e6))
def test_sampled_data_guard_bounds_the_loop_gain(kinematics, q, e, scale_q):
    J = kinematics.jacobian(q)
    assume(np.linalg.norm(J.T @ e) > 1e-6)
    Q, R, period = np.full(6, scale_q), np.full(6, 0.5), 0.008
    command = laws.hjb_command(
        J, e, Q, R, np.full(6, 1e9), period=period, step_fraction=0.9
    )
    # After the guard, the one-period error map has no mode decremented by
    # more than 0.9: I - T J u-map has eigenvalues in [0.1, 1].
    gain = np.sqrt(e @ (Q * e)) / np.linalg.norm(J.T @ e) * command.feedback_scale
    M = (
        np.eye(6)
        - period * gain * (J / np.sqrt(np.sqrt(R))) @ (J / np.sqrt(np.sqrt(R))).T
    )
    eigenvalues = np.linalg.eigvalsh(M)
    assert eigenvalues.min() >= 0.1 - 1e-9
    assert eigenvalues.max() <= 1.0 + 1e-9
    # The direction is the paper's.
    unguarded = laws.hjb_regulation_velocity(J, e, Q, R)
    assert np.allclose(command.feedback, command.feedback_scale * unguarded)


def test_guard_is_inactive_for_small_gains(kinematics):
    J = kinematics.jacobian(np.array([0.1, -1.2, 1.4, -1.7, -1.5, 0.3]))
    e = np.array([0.01, -0.02, 0.01, 0.0, 0.01, 0.0])
    assert laws.sampled_data_scale(J, e, np.full(6, 1.0), np.ones(6), 0.008, 0.9) == 1.0
    # The paper's gains: loop gain about 10 at 125 Hz, so the guard acts.
    paper_q = np.array([1e6] * 3 + [1e5] * 3)
    paper_r = np.array([0.5] * 3 + [1.0] * 3)
    assert laws.sampled_data_scale(J, e, paper_q, paper_r, 0.008, 0.9) < 0.2


def test_potential_and_residual():
    e = np.array([0.1, 0, 0, 0, 0, 0.2])
    Q = np.full(6, 2.0)
    assert np.isclose(laws.potential(e, Q, 0.5), 0.5 * 2 * (0.01 + 0.04) + 0.5)
    # A command scaled by s has residual s² - 1.
    R = np.ones(6)
    u = np.array([np.sqrt(0.1), 0, 0, 0, 0, 0])
    assert np.isclose(laws.hjb_residual(u, e, Q, R), 0.0)
    assert np.isclose(laws.hjb_residual(0.5 * u, e, Q, R), -0.75)


def test_sampled_data_scale_matches_the_eigenvalue_definition():
    """The trace shortcut (skip the eigenvalue problem when even the trace
    keeps the loop inside the margin) changes no result."""
    rng = np.random.default_rng(4)
    R = np.array([0.5, 0.5, 0.5, 1.0, 1.0, 1.0])
    active = 0
    for _ in range(300):
        J = rng.normal(size=(6, 6)) * rng.uniform(0.05, 1.5)
        e = rng.normal(size=6) * rng.uniform(1e-4, 0.5)
        Q = np.full(6, 10.0 ** rng.uniform(0, 6))
        weighted = J * R**-0.25
        lambda_max = np.linalg.eigvalsh(weighted @ weighted.T)[-1]
        loop_gain = 0.008 * np.sqrt(e @ (Q * e)) * lambda_max / np.linalg.norm(J.T @ e)
        expected = 1.0 if loop_gain <= 0.9 else 0.9 / loop_gain
        active += expected < 1.0
        assert laws.sampled_data_scale(J, e, Q, R, 0.008, 0.9) == pytest.approx(
            expected, rel=1e-12
        )
    assert 50 < active < 250  # both branches were exercised


def test_the_guard_eigenvalue_is_lapacks():
    # The guard's λ_max (compiled Jacobi rotations) against LAPACK's, over
    # scales, ranks and repeated eigenvalues.
    rng = np.random.default_rng(7)
    cases = [np.zeros((6, 6)), np.eye(6), np.diag([3.0, 1, 1, 1, 1, 3.0])]
    for scale in (1e-8, 1e-3, 1.0, 1e3, 1e8):
        for rank in (1, 3, 6):
            A = rng.normal(size=(6, rank)) * scale
            cases.append(A @ A.T)
    for M in cases:
        expected = float(np.linalg.eigvalsh(M)[-1])
        got = hjb_kernel.largest_eigenvalue(M)
        assert abs(got - expected) <= 1e-13 * max(abs(expected), 1e-300)


def test_hjb_law_checks_its_weights_once():
    with pytest.raises(ValueError, match="Q must have 6"):
        laws.HjbLaw(np.ones(5), np.ones(6), np.ones(6))
    with pytest.raises(ValueError, match="one entry per joint"):
        laws.HjbLaw(np.ones(6), np.ones(6), np.ones(5))
    # Non-finite weights: every command is a fault.
    law = laws.HjbLaw(np.full(6, np.nan), np.ones(6), np.ones(6))
    command = law(np.eye(6), np.full(6, 0.1))
    assert command.fault and not command.velocity.any()
