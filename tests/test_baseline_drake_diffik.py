"""The Drake differential-IK baseline: the wrapper against direct calls, the
status handling and short kinematic episodes."""

import numpy as np
import pytest
from helpers import assert_equal_to_rounding, baseline_factory
from helpers import kinematic_scenario as _scenario
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsStatus,
    DoDifferentialInverseKinematics,
)
from pydrake.systems.analysis import Simulator

from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.control.baselines import drake_diffik
from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.systems.velocity_controller import ControllerInput
from hjb_drake.task_space import pose_error


def _factory(config=None):
    return baseline_factory(
        drake_diffik.DrakeDiffIkConfig() if config is None else config
    )


Q0 = np.array([0.1, -1.2, 1.4, -1.7, -1.5, 0.3])
TWIST = np.array([0.05, -0.02, 0.01, 0.0, 0.0, 0.1])  # [v ; ω]


def _first_command(controller, q, v, X_r, twist):
    context = controller.CreateDefaultContext()
    controller.GetInputPort("estimated_state").FixValue(context, np.concatenate([q, v]))
    controller.GetInputPort("desired_pose").FixValue(context, X_r)
    controller.GetInputPort("desired_twist").FixValue(context, twist)
    Simulator(controller, context).AdvanceTo(1e-6)
    return np.array(controller.GetOutputPort("velocity_command").Eval(context))


def _step(kinematics, q, X_r):
    X, J = kinematics.pose_and_jacobian(q)
    return ControllerInput(
        t=0.0,
        q=q,
        v=np.zeros(6),
        X=X,
        J=J,
        X_r=X_r,
        twist=np.zeros(6),
        e=pose_error(X, X_r),
        collision_cost=0.0,
    )


def _direct_call(kinematics, config, q, v, X_r, twist):
    """Drake's (plant, context, V, frame) overload for the same request,
    built here independently: V = -K e + Ẋ_r in [v ; ω], handed to Drake in
    its [ω ; v] order."""
    plant = kinematics.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    e = pose_error(kinematics.pose(q), X_r)
    K = config.gain * config.position_gain
    assert config.orientation_gain == config.position_gain
    V_ours = -K * e + twist
    V_drake = np.concatenate([V_ours[3:], V_ours[:3]])
    parameters = drake_diffik.make_parameters(config, kinematics)
    result = DoDifferentialInverseKinematics(
        plant, context, V_drake, plant.GetFrameByName("tool0"), parameters
    )
    return result, V_drake, parameters


@pytest.mark.parametrize("reference", ["command", "measured"])
def test_first_command_is_the_direct_drake_call(kinematics, reference):
    config = drake_diffik.DrakeDiffIkConfig(velocity_reference=reference)
    controller = drake_diffik.make_controller(config, kinematics, [], None)
    X_r = kinematics.pose(Q0 + 0.02)
    v = np.array([0.01, -0.02, 0.0, 0.03, 0.0, -0.01])
    u = _first_command(controller, Q0, v, X_r, TWIST)
    # At the first tick "command" starts from rest; "measured" from the state.
    v_current = v if reference == "measured" else np.zeros(6)
    direct, V_drake, parameters = _direct_call(
        kinematics, config, Q0, v_current, X_r, TWIST
    )
    assert direct.status == DifferentialInverseKinematicsStatus.kSolutionFound
    # The same request, assembled along another path: equal up to rounding.
    assert_equal_to_rounding(u, direct.joint_velocities)
    # And the (q, v, V, J) overload with our Jacobian agrees.
    J = kinematics.jacobian(Q0)
    J_drake = np.vstack([J[3:], J[:3]])
    by_jacobian = DoDifferentialInverseKinematics(
        Q0, v_current, V_drake, J_drake, parameters
    )
    assert np.allclose(u, by_jacobian.joint_velocities, atol=1e-9)


def test_next_tick_starts_from_the_previous_command(kinematics):
    config = drake_diffik.DrakeDiffIkConfig()
    controller = drake_diffik.make_controller(config, kinematics, [], None)
    X_r = kinematics.pose(Q0 + 0.02)
    first = controller.compute(_step(kinematics, Q0, X_r), drake_diffik.DiffIkMemory())
    q1 = Q0 + DEFAULT_CONTROL_PERIOD * first.velocity
    second = controller.compute(_step(kinematics, q1, X_r), first.memory)
    direct, _, _ = _direct_call(
        kinematics, config, q1, first.velocity, X_r, np.zeros(6)
    )
    assert_equal_to_rounding(second.velocity, direct.joint_velocities)
    assert np.array_equal(second.memory.previous_velocity, second.velocity)


def test_tool_offset_is_accounted_for():
    from hjb_drake.model.arm import make_kinematics_plant

    kinematics = ArmKinematics(make_kinematics_plant(), p_TE=[0.0, 0.05, 0.15])
    config = drake_diffik.DrakeDiffIkConfig(acceleration_limits=[])
    controller = drake_diffik.make_controller(config, kinematics, [], None)
    X_r = kinematics.pose(Q0 + 0.02)
    u = _first_command(controller, Q0, np.zeros(6), X_r, TWIST)
    X, J = kinematics.pose_and_jacobian(Q0)
    V_ours = -config.position_gain * pose_error(X, X_r) + TWIST
    direct = DoDifferentialInverseKinematics(
        Q0,
        np.zeros(6),
        np.concatenate([V_ours[3:], V_ours[:3]]),
        np.vstack([J[3:], J[:3]]),
        drake_diffik.make_parameters(config, kinematics),
    )
    assert np.allclose(u, direct.joint_velocities, atol=1e-9)
    assert np.allclose(J @ u, V_ours, atol=1e-9)  # nothing limited: V exactly


def test_impossible_request_gives_zero_and_is_counted(kinematics):
    controller = drake_diffik.make_controller(
        drake_diffik.DrakeDiffIkConfig(gain=1e4, command_stuck_solution=False),
        kinematics,
        [],
        None,
    )
    X_r = kinematics.pose(Q0 + 0.3)
    memory = drake_diffik.DiffIkMemory()
    out = controller.compute(_step(kinematics, Q0, X_r), memory)
    # From rest, the acceleration limits allow α ≈ 1e-4 of that twist: kStuck.
    assert np.all(np.isfinite(out.velocity))
    assert np.all(out.velocity == 0.0)
    assert out.memory.stuck == 1 and out.memory.no_solution == 0
    assert np.isnan(out.value) and np.isnan(out.residual)
    # With command_stuck_solution (the default), Drake's scaled-down
    # solution is sent.
    controller = drake_diffik.make_controller(
        drake_diffik.DrakeDiffIkConfig(gain=1e4, command_stuck_solution=True),
        kinematics,
        [],
        None,
    )
    out = controller.compute(_step(kinematics, Q0, X_r), memory)
    assert np.all(np.isfinite(out.velocity)) and np.any(out.velocity != 0.0)
    assert np.all(np.abs(out.velocity) <= 10.0 * 0.008 + 1e-9)


def test_singular_configuration_gives_a_finite_command(kinematics):
    q = Q0.copy()
    q[2] = 0.0  # elbow straight: the arm cannot extend further
    controller = drake_diffik.make_controller(
        drake_diffik.DrakeDiffIkConfig(), kinematics, [], None
    )
    X = kinematics.pose(q)
    # Ask for motion straight out along the outstretched arm.
    X_r = X.copy()
    X_r[:3] += 0.2 * X[:3] / np.linalg.norm(X[:3])
    out = controller.compute(_step(kinematics, q, X_r), drake_diffik.DiffIkMemory())
    assert np.all(np.isfinite(out.velocity))
    assert np.all(np.abs(out.velocity) <= kinematics.velocity_limits() + 1e-9)
    # Drake reports kStuck there (α ≈ 0); the tick is counted.
    assert out.memory.stuck + out.memory.no_solution == 1


def test_converges_on_regulation(scenarios_file):
    result = run_scenario(
        _scenario(scenarios_file, "regulation"),
        controller_factory=_factory(drake_diffik.DrakeDiffIkConfig()),
    )
    assert result.converged
    assert result.convergence_time < 5.0
    assert result.final_sign_flips == 0
    assert not np.any(result.fault)


def test_tracks_the_slow_circle(scenarios_file):
    scenario = _scenario(
        scenarios_file, "tracking_circle", duration=4.0, angular_speed=0.5
    )
    result = run_scenario(
        scenario, controller_factory=_factory(drake_diffik.DrakeDiffIkConfig())
    )
    late = result.times >= 3.0
    assert np.max(np.linalg.norm(result.e[late, :3], axis=1)) < 5e-3


def test_regulation_obstacle_runs(scenarios_file):
    # Plain DiffIK has no obstacle term: it goes straight through the
    # obstacle (about -4.7 cm of clearance) and converges.
    result = run_scenario(
        _scenario(scenarios_file, "regulation_obstacle", duration=3.0),
        controller_factory=_factory(drake_diffik.DrakeDiffIkConfig()),
    )
    assert np.isfinite(result.min_clearance)
    assert np.all(np.isfinite(result.u))
    assert result.converged


_ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, width=64)


def _same_bits(a, b) -> bool:
    # (Every value and sign the same; NaN wherever the other has NaN.)
    a, b = np.asarray(a), np.asarray(b)
    nan = np.isnan(a)
    return bool(
        np.array_equal(nan, np.isnan(b))
        and np.array_equal(a[~nan], b[~nan])
        and np.array_equal(np.signbit(a[~nan]), np.signbit(b[~nan]))
    )


@given(
    arrays(float, 6, elements=_ANY_FLOAT),
    arrays(float, 6, elements=_ANY_FLOAT),
    st.floats(0.0, 100.0),
    st.floats(0.0, 100.0),
)
def test_desired_spatial_velocity_is_numpys_expression_bit_for_bit(
    e, twist, position_gain, orientation_gain
):
    with np.errstate(all="ignore"):
        expected = np.concatenate(
            [-orientation_gain * e[3:] + twist[3:], -position_gain * e[:3] + twist[:3]]
        )
    got = drake_diffik.desired_spatial_velocity(
        e, twist, position_gain, orientation_gain
    )
    assert got.shape == (6,)
    assert _same_bits(got, expected)


@given(arrays(float, 6, elements=_ANY_FLOAT), arrays(float, 3, elements=_ANY_FLOAT))
def test_shifted_spatial_velocity_is_numpys_cross_bit_for_bit(V_WE, p_TE_W):
    with np.errstate(all="ignore"):
        expected = np.concatenate([V_WE[:3], V_WE[3:] - np.cross(V_WE[:3], p_TE_W)])
    got = drake_diffik.shift_spatial_velocity(V_WE, p_TE_W)
    assert got.shape == (6,)
    assert _same_bits(got, expected)
