"""The compiled HJB law and tick against the law and the kinematics as
written in numpy and Drake."""

import math

import numpy as np
import pytest
from helpers import is_half_turn
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hjb_drake.control import hjb_kernel, laws
from hjb_drake.model.arm import make_kinematics_plant
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.model.serial_chain import SerialChain
from hjb_drake.task_space import pose_error

KINEMATICS = ArmKinematics(make_kinematics_plant())
CHAIN = SerialChain.from_plant(KINEMATICS.plant)
Q = np.array([40.0, 40.0, 40.0, 4.0, 4.0, 4.0])
R = np.array([0.5, 0.5, 0.5, 1.0, 1.0, 1.0])
LIMITS = KINEMATICS.velocity_limits()
PERIOD, STEP_FRACTION = 0.008, 0.9

angles = st.lists(st.floats(-np.pi, np.pi), min_size=6, max_size=6).map(np.array)


def _law_as_written(J, e, C_o, twist, guarded):
    """Eq. (16)/(17), the guard, the saturation and the residual in numpy,
    as laws' docstrings write them: the reference the kernel is checked
    against."""
    gradient = J.T @ e
    norm = np.linalg.norm(gradient)
    magnitude_squared = max(e @ (Q * e) + C_o, 0.0)
    feedback = np.zeros(6)
    if norm > laws.DEFAULT_FEEDBACK_THRESHOLD:
        feedback = -gradient / norm * math.sqrt(magnitude_squared) / np.sqrt(R)
    if guarded and norm > 0.0:
        c = math.sqrt(magnitude_squared) / norm
        lam = np.linalg.eigvalsh((J / np.sqrt(R)) @ J.T)[-1]
        loop_gain = PERIOD * c * lam
        if loop_gain > STEP_FRACTION:
            feedback = feedback * STEP_FRACTION / loop_gain
    velocity = feedback
    if twist is not None and twist.any():
        velocity = feedback + laws.damped_pseudoinverse(J) @ twist
    peak = np.max(np.abs(velocity) / LIMITS)
    scale = 1.0 if peak <= 1.0 else 1.0 / peak
    feedback = feedback * scale
    residual = (
        (feedback @ (R * feedback) - magnitude_squared) / magnitude_squared
        if magnitude_squared > 0.0
        else 0.0
    )
    return velocity * scale, scale, 0.5 * e @ (Q * e) + C_o, residual


@settings(max_examples=150, deadline=None)
@given(
    q=angles,
    q_target=angles,
    C_o=st.sampled_from([0.0, 0.3, 5.0]),
    tracking=st.booleans(),
    guarded=st.booleans(),
)
def test_the_law_is_eq_16_as_written(q, q_target, C_o, tracking, guarded):
    X, J = KINEMATICS.pose_and_jacobian(q)
    e = pose_error(X, KINEMATICS.pose(q_target))
    twist = np.array([0.05, -0.02, 0.01, 0.1, 0.0, -0.1]) if tracking else None
    law = laws.HjbLaw(
        Q, R, LIMITS, period=PERIOD, step_fraction=STEP_FRACTION if guarded else None
    )
    command = law(J, e, C_o, twist)
    velocity, scale, value, residual = _law_as_written(J, e, C_o, twist, guarded)
    assert np.abs(command.velocity - velocity).max() <= 1e-12 * max(
        1.0, np.abs(velocity).max()
    )
    assert command.scale == pytest.approx(scale, rel=1e-12)
    assert command.value == pytest.approx(value, rel=1e-12)
    assert command.residual == pytest.approx(residual, rel=1e-9, abs=1e-12)


def test_a_non_finite_input_or_command_is_a_fault():
    J = np.eye(6)
    e = np.full(6, 0.1)
    law = laws.HjbLaw(Q, R, LIMITS, period=PERIOD)
    assert law(J, e, 0.0, np.array([np.inf, 0, 0, 0, 0, 0])).fault
    assert not law(J, e, 0.0, np.zeros(6)).fault
    for value in (np.nan, np.inf, -np.inf):
        velocity = np.array([0.1, value, 0, 0, 0, 0])
        *_, finite = hjb_kernel.saturated_command(velocity, velocity, LIMITS, R, 1.0)
        assert not finite


def _tick(q, X_r, C_o=0.0):
    out = np.full(15, np.nan)
    x = np.concatenate([q, np.zeros(6)])
    code = hjb_kernel.regulation_tick(
        x,
        X_r,
        C_o,
        CHAIN.fixed,
        CHAIN.axes,
        CHAIN.velocity,
        CHAIN.X_CE,
        Q,
        np.sqrt(R),
        R**-0.25,
        R,
        LIMITS,
        np.array([1.0, PERIOD, STEP_FRACTION, laws.DEFAULT_FEEDBACK_THRESHOLD]),
        out,
    )
    return code, out


@settings(max_examples=100, deadline=None)
@given(q=angles, q_target=angles, C_o=st.sampled_from([0.0, 2.0]))
# A half turn between the pose and the target (found by hypothesis on
# drake 1.58: there the kernel's rotation error came out as -r of Drake's r).
@example(
    q=np.array([np.pi, 0.0, 0.0, 1.0, np.pi - 1.0, 2.0]),
    q_target=np.array([1.0, 0.0, 0.0, 1.0, np.pi, 3.0]),
    C_o=0.0,
)
def test_the_tick_is_drakes_kinematics_and_the_law(q, q_target, C_o):
    X_r = KINEMATICS.pose(q_target)
    code, out = _tick(q, X_r, C_o)
    assert code == hjb_kernel.TICK_OK
    X, J = KINEMATICS.pose_and_jacobian(q)
    e = pose_error(X, X_r)
    e_tick = out[6:12].copy()
    if is_half_turn(e):
        # r and -r are the same rotation: the tick may give either, and the
        # law is then checked on its choice.
        flipped = np.concatenate([e[:3], -e[3:]])
        assert min(np.abs(e_tick - e).max(), np.abs(e_tick - flipped).max()) < 1e-12
        e = e_tick
    else:
        assert np.abs(e_tick - e).max() < 1e-12
    command = laws.HjbLaw(Q, R, LIMITS, period=PERIOD)(J, e, C_o)
    assert np.abs(out[:6] - command.velocity).max() < 1e-9 * max(
        1.0, np.abs(command.velocity).max()
    )
    assert out[12] == pytest.approx(command.value, rel=1e-10)
    assert out[14] == float(command.saturated)


def test_the_tick_refuses_what_it_cannot_use():
    q = np.zeros(6)
    X_r = KINEMATICS.pose(q + 0.1)
    for bad in ("nan_state", "inf_pose", "zero_quaternion", "nan_cost"):
        x_q, pose, cost = q.copy(), X_r.copy(), 0.0
        if bad == "nan_state":
            x_q[2] = np.nan
        elif bad == "inf_pose":
            pose[0] = np.inf
        elif bad == "zero_quaternion":
            pose[3:] = 0.0
        else:
            cost = np.nan
        code, out = _tick(x_q, pose, cost)
        assert code == hjb_kernel.TICK_BAD_INPUT, bad
        assert np.isnan(out).all(), bad  # nothing written
