import numpy as np
import pytest

from hjb_drake.apps.episode import metrics


def test_convergence_index_needs_to_stay_below():
    e = np.zeros((6, 6))
    e[:, 0] = [1.0, 1e-4, 1.0, 1e-4, 1e-4, 1e-4]  # dips, comes back, settles
    rms = metrics.rms_error(e)
    assert np.allclose(rms, np.abs(e[:, 0]) / np.sqrt(6))
    assert metrics.convergence_index(e, 1e-3) == 3
    e[-1, 0] = 1.0
    assert metrics.convergence_index(e, 1e-3) is None


def test_trajectory_cost_by_hand():
    T = 0.5
    e = np.array([[1.0, 0, 0, 0, 0, 0], [0.5, 0, 0, 0, 0, 0], [0.0, 0, 0, 0, 0, 0]])
    u = np.array([[2.0, 0.0], [1.0, 0.0], [0.0, 0.0]])
    # u̇ between consecutive commands: 0, -2, -2 (row 0 has no predecessor).
    expected = np.mean([1 + 4 + 0, 0.25 + 1 + 4, 0 + 0 + 4])
    assert metrics.trajectory_cost(e, u, T) == pytest.approx(expected)
    # From rest, the first command counts as a jump of u_0 / T = 4.
    from_rest = np.mean([1 + 4 + 16, 0.25 + 1 + 4, 0 + 0 + 4])
    assert metrics.trajectory_cost(e, u, T, from_rest=True) == pytest.approx(from_rest)
    # N steps only (regulation: until convergence).
    assert metrics.trajectory_cost(e, u, T, 2) == pytest.approx(np.mean([5, 5.25]))
    assert metrics.antc([1.0, 2.0, 6.0]) == pytest.approx(3.0)


def test_peak_ratio_and_sign_flips():
    u = np.array([[1.0, -0.5], [-1.0, 0.5], [1.0, 1e-9]])
    assert metrics.peak_velocity_ratio(u, [2.0, 0.25]) == pytest.approx(2.0)
    # Joint 0 flips twice; joint 1 flips once, then falls below tolerance.
    assert metrics.sign_flips(u, tail_steps=3) == 3


def test_peak_acceleration_ratio_counts_the_step_from_rest():
    T = 0.01
    u = np.array([[0.007, 0.0], [0.014, -0.007], [0.0, -0.007]])
    # Steps 0.7, 0.7 and 1.4 rad/s² on joint 0 against a = 0.7 and 1.4.
    assert metrics.peak_acceleration_ratio(u, T, [0.7, 1.4]) == pytest.approx(2.0)
    assert metrics.peak_acceleration_ratio(u, T, [1.4, 1.4]) == pytest.approx(1.0)
    assert metrics.peak_acceleration_ratio(np.zeros((0, 2)), T, [1.0, 1.0]) == 0.0


def test_peak_following_error_is_the_arm_off_the_integral_of_its_commands():
    T = 0.01
    u = np.array([[1.0, -2.0], [1.0, -2.0], [0.0, 0.0]])
    # An arm that follows exactly: q_k+1 = q_k + T u_k.
    q = np.array([[0.5, 0.0], [0.51, -0.02], [0.52, -0.04]])
    assert metrics.peak_following_error(q, u, T) == pytest.approx(0.0, abs=1e-15)
    # Joint 1 held where it started (a contact): 0.04 rad off at the end.
    held = q.copy()
    held[:, 1] = 0.0
    assert metrics.peak_following_error(held, u, T) == pytest.approx(0.04)
    assert metrics.peak_following_error(q[:1], u[:1], T) == 0.0


def test_position_limit_excess_is_the_farthest_outside():
    lower, upper = np.array([-1.0, -2.0]), np.array([1.0, 2.0])
    inside = np.array([[0.0, 0.0], [1.0, -2.0]])
    assert metrics.position_limit_excess(inside, lower, upper) == 0.0
    outside = np.array([[1.25, 0.0], [0.0, -2.5]])
    assert metrics.position_limit_excess(outside, lower, upper) == pytest.approx(0.5)
