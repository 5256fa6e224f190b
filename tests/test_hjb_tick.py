"""The HJB controller's compiled regulation tick against its general update
(the law in numpy around Drake's kinematics): the same ports, to rounding,
with and without the command stage; inputs it does not take go to the
general update."""

import numpy as np
import pytest
from helpers import is_half_turn
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from hjb_drake.control.command_stage import CommandLimits
from hjb_drake.control.configs import HjbConfig
from hjb_drake.control.ours import make_hjb_controller
from hjb_drake.model.arm import make_kinematics_plant
from hjb_drake.model.kinematics import ArmKinematics

KINEMATICS = ArmKinematics(make_kinematics_plant())
PORTS = (
    "velocity_command",
    "pose_error",
    "value",
    "hjb_residual",
    "saturated",
    "fault",
    "command_limited",
)
angles = st.lists(st.floats(-np.pi, np.pi), min_size=6, max_size=6).map(np.array)


def _pair(stage: bool):
    """A controller on the compiled tick and one on the general update."""
    controllers = []
    for compiled in (True, False):
        controller = make_hjb_controller(HjbConfig(), KINEMATICS)
        if not compiled:
            controller._tick_arrays = None
        if stage:
            lower, upper = KINEMATICS.position_limits()
            controller.set_command_stage(
                CommandLimits(
                    velocity=KINEMATICS.velocity_limits(),
                    acceleration=np.full(6, 4.0),
                    lower=lower,
                    upper=upper,
                    period=controller.period,
                )
            )
        controllers.append(controller)
    return controllers


def _ticks(controller, q, X_r, C_o, twist, ticks=3):
    """The output ports after `ticks` updates at a fixed input."""
    context = controller.CreateDefaultContext()
    controller.GetInputPort("estimated_state").FixValue(
        context, np.concatenate([q, np.zeros(6)])
    )
    controller.GetInputPort("desired_pose").FixValue(context, X_r)
    controller.GetInputPort("desired_twist").FixValue(context, twist)
    controller.GetInputPort("collision_cost").FixValue(context, [C_o])
    for _ in range(ticks):
        controller._update(context, context.get_mutable_state())
    return {
        name: controller.GetOutputPort(name).Eval(context).copy()
        for name in PORTS
        if controller.HasOutputPort(name)
    }


@settings(max_examples=60, deadline=None)
@given(
    q=angles,
    q_target=angles,
    C_o=st.sampled_from([0.0, 1.5]),
    stage=st.booleans(),
)
def test_the_compiled_tick_is_the_general_update(q, q_target, C_o, stage):
    compiled, general = _pair(stage)
    X_r = KINEMATICS.pose(q_target)
    got = _ticks(compiled, q, X_r, C_o, np.zeros(6))
    expected = _ticks(general, q, X_r, C_o, np.zeros(6))
    # (At the goal itself e is rounding, and its two roundings can differ
    # between exactly zero and not: the residual's 0/0 is taken as 0, its
    # 0/ε as -1. Compared there below.)
    assume(np.abs(expected["pose_error"]).max() > 1e-9)
    # (At a half turn the rotation error's sign is rounding's, either of
    # the same rotation: test_hjb_kernel checks the tick there.)
    assume(not is_half_turn(expected["pose_error"]))
    assert got.keys() == expected.keys()
    for name in expected:
        scale = max(1.0, float(np.abs(expected[name]).max()))
        assert np.abs(got[name] - expected[name]).max() <= 1e-9 * scale, name


@pytest.mark.parametrize(
    "bad", ["nan_state", "inf_pose", "zero_quaternion", "nan_cost"]
)
def test_bad_input_on_the_compiled_tick_is_a_zero_command_and_a_fault(bad):
    compiled, general = _pair(stage=False)
    q, X_r, C_o = np.full(6, 0.3), KINEMATICS.pose(np.full(6, 0.5)), 0.0
    if bad == "nan_state":
        q[1] = np.nan
    elif bad == "inf_pose":
        X_r[2] = np.inf
    elif bad == "zero_quaternion":
        X_r[3:] = 0.0
    else:
        C_o = np.nan
    got = _ticks(compiled, q, X_r, C_o, np.zeros(6), ticks=1)
    expected = _ticks(general, q, X_r, C_o, np.zeros(6), ticks=1)
    assert got["fault"][0] == 1.0
    assert not got["velocity_command"].any()
    for name in expected:
        np.testing.assert_array_equal(got[name], expected[name])


def test_tracking_takes_the_general_update():
    compiled, general = _pair(stage=False)
    q, X_r = np.full(6, 0.3), KINEMATICS.pose(np.full(6, 0.5))
    twist = np.array([0.05, 0.0, -0.02, 0.0, 0.1, 0.0])
    got = _ticks(compiled, q, X_r, 0.0, twist)
    expected = _ticks(general, q, X_r, 0.0, twist)
    for name in expected:
        np.testing.assert_array_equal(got[name], expected[name])


def test_at_the_goal_the_compiled_tick_commands_nothing():
    compiled, general = _pair(stage=False)
    q = np.array([0.1, -1.2, 1.0, -0.5, 1.4, 0.2])
    X_r = KINEMATICS.pose(q)
    for controller in (compiled, general):
        ports = _ticks(controller, q, X_r, 0.0, np.zeros(6))
        assert np.abs(ports["velocity_command"]).max() < 1e-12
        assert np.abs(ports["pose_error"]).max() < 1e-12
        assert ports["fault"][0] == 0.0
        assert ports["hjb_residual"][0] in (0.0, -1.0)
