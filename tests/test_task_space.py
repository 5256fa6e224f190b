import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from hjb_drake.apps.episode.metrics import rms_error
from hjb_drake.task_space import (
    InvalidQuaternionError,
    make_pose,
    normalized_quaternion,
    pose_error,
    pose_from_rigid_transform,
    rigid_transform_from_pose,
    rms,
    rotation_vector,
    wxyz_from_xyzw,
)


def _random_transform(rng) -> RigidTransform:
    return RigidTransform(
        RollPitchYaw(rng.uniform(-np.pi, np.pi, 3)), rng.normal(size=3)
    )


def test_pose_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(20):
        X_WE = _random_transform(rng)
        back = rigid_transform_from_pose(pose_from_rigid_transform(X_WE))
        assert back.IsNearlyEqualTo(X_WE, 1e-12)


def test_quaternion_order():
    assert np.allclose(wxyz_from_xyzw([1, 2, 3, 4]), [4, 1, 2, 3])


def test_quaternion_validation():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # Off by less than 1e-3: normalized silently.
        q = normalized_quaternion([1.0005, 0, 0, 0])
    assert np.isclose(np.linalg.norm(q), 1.0)
    with pytest.warns(UserWarning, match="norm 2"):
        q = normalized_quaternion([2.0, 0, 0, 0])
    assert np.allclose(q, [1, 0, 0, 0])
    with pytest.raises(InvalidQuaternionError, match="zero norm"):
        normalized_quaternion([0, 0, 0, 0])
    with pytest.raises(InvalidQuaternionError, match="not finite"):
        normalized_quaternion([np.nan, 0, 0, 1])
    with pytest.raises(InvalidQuaternionError, match="4 elements"):
        normalized_quaternion([1, 0, 0])
    with pytest.raises(InvalidQuaternionError):
        make_pose([0, 0, 0], [0, 0, 0, 0])


def test_pose_error_matches_drake_rotation():
    rng = np.random.default_rng(1)
    for _ in range(50):
        X, X_r = _random_transform(rng), _random_transform(rng)
        e = pose_error(pose_from_rigid_transform(X), pose_from_rigid_transform(X_r))
        assert np.allclose(e[:3], X.translation() - X_r.translation())
        # rotvec(R R_rᵀ), expressed in W.
        R_err = X.rotation() @ X_r.rotation().inverse()
        angle_axis = R_err.ToAngleAxis()
        assert np.allclose(e[3:], angle_axis.axis() * angle_axis.angle(), atol=1e-9)


def test_pose_error_is_zero_at_target_and_sign_invariant():
    X = pose_from_rigid_transform(
        RigidTransform(RollPitchYaw(0.3, -0.2, 1.0), [1, 2, 3])
    )
    assert np.allclose(pose_error(X, X), 0.0)
    flipped = X.copy()
    flipped[3:] *= -1.0
    assert np.allclose(pose_error(X, flipped), 0.0, atol=1e-12)


def test_rotation_vector_small_angles():
    angle = 1e-9
    q = [np.cos(angle / 2), np.sin(angle / 2), 0, 0]
    assert np.allclose(rotation_vector(q), [angle, 0, 0], rtol=1e-6, atol=0)
    R = RotationMatrix.MakeZRotation(np.pi - 1e-6)
    quaternion = R.ToQuaternion()
    rv = rotation_vector(
        [quaternion.w(), quaternion.x(), quaternion.y(), quaternion.z()]
    )
    assert np.isclose(np.linalg.norm(rv), np.pi - 1e-6)


@given(
    arrays(
        np.float64,
        6,
        elements=st.floats(allow_nan=True, allow_infinity=True, width=64),
    )
)
def test_rms_of_one_error_is_the_logs_rms_error(e):
    """The settle check's RMS is the number the scoring's
    ``metrics.rms_error`` gives the same row, bit for bit, NaN and inf
    included, whatever order this numpy sums in: a run stops where its
    score says it settled."""
    with np.errstate(over="ignore"):
        expected = rms_error(e[None, :])[0]
        got = rms(e)
    if np.isnan(expected):
        assert np.isnan(got)
    else:
        assert got == expected
