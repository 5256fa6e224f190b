"""The compiled HJB law against the numpy law (issue 15, branch
compiled-tick)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hjb_drake.control.configs import HjbConfig
from hjb_drake.control.hjb_kernel import hjb_feedback
from hjb_drake.control.registry import make_hjb_controller
from hjb_drake.model.arm import make_kinematics_plant
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.task_space import pose_error

KINEMATICS = ArmKinematics(make_kinematics_plant())
LAW = make_hjb_controller(HjbConfig(), KINEMATICS).law

angles = st.lists(st.floats(-np.pi, np.pi), min_size=6, max_size=6)


@settings(max_examples=80, deadline=None)
@given(q=angles, q_target=angles, C_o=st.sampled_from([0.0, 0.3, 5.0]))
def test_the_kernel_is_the_numpy_law(q, q_target, C_o):
    X, J = KINEMATICS.pose_and_jacobian(np.array(q))
    e = pose_error(X, KINEMATICS.pose(np.array(q_target)))
    expected = LAW.command_from_finite(J, e, C_o, None)
    velocity, scale, value, residual = hjb_feedback(
        J,
        e,
        C_o,
        LAW.Q,
        LAW.R,
        LAW.velocity_limits,
        LAW.period,
        LAW.step_fraction or 0.0,
        LAW.feedback_threshold,
    )
    assert np.abs(velocity - expected.velocity).max() < 1e-12
    assert abs(scale - expected.scale) < 1e-12
    assert abs(value - expected.value) < 1e-12 * max(1.0, expected.value)
    assert abs(residual - expected.residual) < 1e-10
