"""Forward kinematics and the geometric Jacobian of the end effector.

``ArmKinematics`` wraps a finalized ``MultibodyPlant`` with a private scratch
context that is fully overwritten (positions set) on every call, so systems can
share the diagram's plant without touching the diagram's own context.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from hjb_drake.model.serial_chain import SerialChain
from hjb_drake.task_space import pose_from_rigid_transform

# The rows of a spatial-velocity Jacobian, translational first.
_LINEAR_FIRST = np.array([3, 4, 5, 0, 1, 2])


class ArmKinematics:
    """Pose X_WE and Jacobian J_WE = [Jv ; Jw] of the end effector E.

    E is the ``tool0`` frame (UR flange) translated by ``p_TE`` (a tool offset
    expressed in tool0). W is the plant's world frame (the UR ``base`` frame).

    Args:
        plant: a finalized plant holding the arm (only read).
        end_effector_frame: name of the flange frame.
        p_TE: tool offset in the flange frame (3,), zeros by default.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        *,
        end_effector_frame: str = "tool0",
        p_TE=(0.0, 0.0, 0.0),
    ):
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self._frame_T = plant.GetFrameByName(end_effector_frame)
        self._frame_W = plant.world_frame()
        self._p_TE = np.asarray(p_TE, dtype=float).reshape(3)
        self._X_TE = RigidTransform(self._p_TE)
        self._has_offset = bool(self._p_TE.any())

    @property
    def num_positions(self) -> int:
        return self._plant.num_positions()

    @property
    def plant(self) -> MultibodyPlant:
        return self._plant

    @property
    def p_TE(self) -> np.ndarray:
        """The end effector's offset from the flange, in the flange frame."""
        return self._p_TE.copy()

    def serial_chain(self) -> SerialChain:
        """The chain from W to E as arrays, for the compiled per-tick path
        (``SerialChain``: the same pose and Jacobian to rounding).

        Raises:
            ValueError: when the plant's chain to E is not revolute joints
                and welds.
        """
        return SerialChain.from_plant(self._plant, self._frame_T, self._p_TE)

    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        return (
            self._plant.GetPositionLowerLimits(),
            self._plant.GetPositionUpperLimits(),
        )

    def velocity_limits(self) -> np.ndarray:
        """Symmetric joint-velocity limits (the upper limits), rad/s."""
        return self._plant.GetVelocityUpperLimits()

    def _set(self, q) -> None:
        self._plant.SetPositions(self._context, q)

    def transform(self, q) -> RigidTransform:
        """Returns X_WE at q."""
        self._set(q)
        X_WT = self._plant.CalcRelativeTransform(
            self._context, self._frame_W, self._frame_T
        )
        return X_WT @ self._X_TE

    def pose(self, q) -> np.ndarray:
        """Returns the pose vector X (7,) of E at q."""
        return pose_from_rigid_transform(self.transform(q))

    def jacobian(self, q) -> np.ndarray:
        """Returns J_WE (6, n), translational rows first, expressed in W."""
        self._set(q)
        return self._jacobian_at_set_positions()

    def pose_and_jacobian(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Returns (X, J) at q with one position update."""
        self._set(q)
        X_WE = self._plant.CalcRelativeTransform(
            self._context, self._frame_W, self._frame_T
        )
        if self._has_offset:
            X_WE = X_WE @ self._X_TE
        return pose_from_rigid_transform(X_WE), self._jacobian_at_set_positions()

    def _jacobian_at_set_positions(self) -> np.ndarray:
        J_spatial = self._plant.CalcJacobianSpatialVelocity(
            self._context,
            JacobianWrtVariable.kV,
            self._frame_T,
            self._p_TE,
            self._frame_W,
            self._frame_W,
        )
        # Drake orders spatial velocity [ω ; v]; the paper and e use [v ; ω].
        return J_spatial.take(_LINEAR_FIRST, axis=0)
