"""The compiled serial chain against Drake's kinematics."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hjb_drake.model.arm import make_kinematics_plant
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.model.serial_chain import SerialChain

PLANT = make_kinematics_plant()
OFFSETS = {"flange": (0.0, 0.0, 0.0), "tool": (0.01, -0.02, 0.15)}


def _same_rotation(a, b):
    # q and -q are one rotation.
    return min(np.abs(a - b).max(), np.abs(a + b).max())


@pytest.mark.parametrize("offset", sorted(OFFSETS))
@settings(max_examples=60, deadline=None)
@given(q=st.lists(st.floats(-2 * np.pi, 2 * np.pi), min_size=6, max_size=6))
def test_pose_and_jacobian_are_drakes(offset, q):
    p_TE = OFFSETS[offset]
    kinematics = ArmKinematics(PLANT, p_TE=p_TE)
    chain = SerialChain.from_plant(PLANT, "tool0", p_TE)
    X_drake, J_drake = kinematics.pose_and_jacobian(np.array(q))
    X, J = chain.pose_and_jacobian(np.array(q))
    assert np.abs(X[:3] - X_drake[:3]).max() < 1e-12
    assert _same_rotation(X[3:], X_drake[3:]) < 1e-12
    assert X[3] >= 0.0
    assert np.abs(J - J_drake).max() < 1e-12


def test_a_chain_with_a_joint_it_cannot_take_is_refused():
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import PrismaticJoint, SpatialInertia

    plant = MultibodyPlant(0.0)
    body = plant.AddRigidBody("slider", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    plant.AddJoint(
        PrismaticJoint("rail", plant.world_frame(), body.body_frame(), [1.0, 0, 0])
    )
    plant.Finalize()
    with pytest.raises(ValueError, match="rail is a prismatic joint"):
        SerialChain.from_plant(plant, "slider")
