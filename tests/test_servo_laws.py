"""The visual servoing laws (``hjb_drake.control.servo``): the interaction
matrix and the camera-twist map against finite differences of rigid
motion, the border cost's gradient, the HJB identity, and a free-flying
camera servoed onto four points by the HJB image-space law, IBVS and
PBVS."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from hjb_drake.benchmark.drivers.servo import move, run_servo
from hjb_drake.control import servo


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-0.3, 0.3), min_size=2, max_size=2),
    st.floats(0.5, 3.0),
    st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6),
)
def test_the_interaction_matrix_is_the_features_rate(xy, depth, twist):
    point_C = np.array([xy[0] * depth, xy[1] * depth, depth])
    v_C = np.array(twist)
    s = servo.project(point_C)[0]
    L = servo.interaction_matrix(s, [depth])
    # The camera moving at v_C: a fixed point moves at −v − ω × p in C.
    dt = 1e-6
    moved = point_C + dt * (-v_C[:3] - np.cross(v_C[3:], point_C))
    rate = (servo.project(moved)[0] - s) / dt
    np.testing.assert_allclose(L @ v_C, rate, atol=1e-4)


@settings(max_examples=30, deadline=None)
@given(
    st.lists(st.floats(-math.pi, math.pi), min_size=3, max_size=3),
    st.lists(st.floats(-0.2, 0.2), min_size=3, max_size=3),
    st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6),
)
def test_the_camera_twist_map_is_the_mounted_cameras_twist(rpy, offset, twist):
    R_WE = RotationMatrix(RollPitchYaw(rpy))
    X_WE = RigidTransform(R_WE, [0.3, -0.2, 0.5])
    X_EC = RigidTransform(RollPitchYaw([0.3, -0.1, 0.2]), offset)
    X_WC = X_WE @ X_EC
    M = servo.camera_twist_map(
        X_WC.rotation().matrix(), X_WC.translation() - X_WE.translation()
    )
    dt = 1e-6
    twist = np.array(twist)
    X_WC_later = move(X_WE, twist, dt) @ X_EC
    # The camera's twist in C from the two poses.
    v_W = (X_WC_later.translation() - X_WC.translation()) / dt
    dR = X_WC_later.rotation().matrix() @ X_WC.rotation().matrix().T
    omega_W = np.array([dR[2, 1], dR[0, 2], dR[1, 0]]) / dt
    R_CW = X_WC.rotation().matrix().T
    np.testing.assert_allclose(
        M @ twist, np.concatenate([R_CW @ v_W, R_CW @ omega_W]), atol=1e-4
    )


def test_the_border_cost_gradient_and_its_support():
    s = np.array([0.0, 0.0, 0.58, -0.1, -0.3, 0.41])
    args = {"half_width": 0.6, "half_height": 0.45, "w": 1.0, "k": 20.0, "margin": 0.1}
    cost = servo.border_cost(s, **args)
    # Only the features within 0.1 of the border cost anything.
    assert cost.value > 0 and np.all(cost.gradient[:2] == 0.0)
    assert cost.min_margin == pytest.approx(0.02)
    numeric = np.zeros_like(s)
    for i in range(len(s)):
        step = np.zeros_like(s)
        step[i] = 1e-7
        numeric[i] = (
            servo.border_cost(s + step, **args).value
            - servo.border_cost(s - step, **args).value
        ) / 2e-7
    np.testing.assert_allclose(cost.gradient, numeric, atol=1e-5)
    # It pushes inwards: a feature near the right border costs less to the left.
    assert cost.gradient[2] > 0


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 10_000))
def test_the_hjb_identity_holds_and_the_potential_decreases(seed):
    rng = np.random.default_rng(seed)
    J_s = rng.normal(size=(8, 6))
    e = rng.normal(scale=0.1, size=8)
    Q = rng.uniform(1.0, 100.0, 8)
    R = rng.uniform(0.1, 10.0, 6)
    border = servo.border_cost(
        rng.uniform(-0.55, 0.55, 8), 0.6, 0.45, w=1.0, k=20.0, margin=0.1
    )
    command = servo.hjb_servo_velocity(
        J_s,
        e,
        Q,
        R,
        border=border,
        joint_cost=0.3,
        joint_cost_gradient=rng.normal(size=6),
    )
    assert (
        abs(servo.servo_hjb_residual(command.velocity, command.running_cost, R)) < 1e-12
    )
    assert command.gradient @ command.velocity < 0.0


START_SHIFTED = RigidTransform(RollPitchYaw([0.1, -0.15, 0.2]), [0.08, -0.05, -0.25])
START_TWISTED = RigidTransform(RollPitchYaw([0.0, 0.0, math.radians(40)]), [0, 0, -0.1])


@pytest.mark.parametrize(
    "start", [START_SHIFTED, START_TWISTED], ids=["shifted", "twisted"]
)
def test_the_hjb_law_servos_a_free_camera_onto_the_features(start):
    run = run_servo(start, "hjb")
    # P decreases at every step, the error falls to under 2 % of its start
    # (the gradient law is slow along J_s's weak directions: 1.1-1.4 % left
    # after 8 s, then slower), every feature in view.
    assert np.all(np.diff(run.potentials) < 0.0)
    assert run.final_error < 0.02 * run.initial_error, run
    assert run.in_view == 1.0
    # Not far longer than the straight line to the goal.
    assert run.path_length < 3.0 * run.straight_line


@pytest.mark.parametrize(
    "start", [START_SHIFTED, START_TWISTED], ids=["shifted", "twisted"]
)
def test_the_hjb_law_with_the_image_metric_converges(start):
    # R(q) = J_sᵀQJ_s + 0.01 I: the Gauss-Newton direction at the HJB speed.
    run = run_servo(start, "hjb", damping=0.01)
    assert run.converged and run.in_view == 1.0
    assert np.all(np.diff(run.potentials) <= 0.0)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000))
def test_the_hjb_identity_holds_for_a_state_dependent_metric(seed):
    rng = np.random.default_rng(seed)
    J_s = rng.normal(size=(8, 6))
    e = rng.normal(scale=0.1, size=8)
    Q = rng.uniform(1.0, 100.0, 8)
    R = servo.image_metric(J_s, Q, 0.01)
    command = servo.hjb_servo_velocity(J_s, e, Q, R)
    assert (
        abs(servo.servo_hjb_residual(command.velocity, command.running_cost, R)) < 1e-9
    )
    assert command.gradient @ command.velocity < 0.0


@pytest.mark.parametrize(
    "law, estimate", [("ibvs", "current"), ("ibvs", "mean"), ("pbvs", "")]
)
def test_the_classical_laws_converge_on_the_shifted_start(law, estimate):
    run = run_servo(START_SHIFTED, law, estimate=estimate or "current")
    assert run.converged and run.in_view == 1.0


def test_the_servo_benchmark_writes_its_page(tmp_path):
    from hjb_drake.benchmark.drivers import DRIVERS
    from hjb_drake.benchmark.drivers import servo as benchmark

    assert DRIVERS["servo"] == "benchmarks/servo.py"
    code = benchmark.main(
        ["--tasks", "2", "--seconds", "1", "--output-dir", str(tmp_path)]
    )
    page = (tmp_path / "servo.md").read_text()
    assert code == 0
    assert "Written with Python" in page
    for name, *_ in benchmark.LAWS:
        assert f"| {name} | " in page
