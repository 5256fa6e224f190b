"""The collision-cost observer: the paper's C_o and honest clearances."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import BasicVector, LeafSystem

from hjb_drake.kinematics import ArmKinematics
from hjb_drake.laws import collision_cost


class CollisionCostObserver(LeafSystem):
    """Computes the paper's collision cost and the clearances to spherical
    obstacles.

    ``collision_cost`` is the paper's ``C_o = Σ_j w exp(-k ‖p_E - p_j‖)``
    from the end-effector position p_E and the obstacle centres p_j: the
    input of the controller. The clearances are what the cost does not see:
    the end effector's distance to each obstacle's surface, and the whole
    arm's minimum signed distance to any obstacle, from SceneGraph's
    proximity geometry of the arm (``ComputeSignedDistanceToPoint`` at each
    sphere centre, minus its radius: exact for spheres; negative inside).

    .. pydrake_system::

        name: CollisionCostObserver
        input_ports:
        - estimated_state
        - query_object
        output_ports:
        - collision_cost
        - end_effector_clearance
        - arm_clearance

    Ports:
        estimated_state (2n): [q ; v].
        query_object: SceneGraph's query object (for the arm's geometry).
        collision_cost (1): C_o.
        end_effector_clearance (O): ‖p_E - p_j‖ - r_j for each obstacle.
        arm_clearance (1): min over the arm's collision geometry and the
            obstacles of the signed distance; +inf with no obstacles.

    Args:
        kinematics: pose of the end effector.
        centers: obstacle centres (O, 3).
        radii: obstacle radii (O,).
        w, k: the collision cost's weight and fall-off.
        arm_geometry_ids: the proximity geometries counted as the arm (all
            proximity geometries when None).
    """

    def __init__(
        self,
        kinematics: ArmKinematics,
        centers,
        radii,
        *,
        w: float = 5.0,
        k: float = 50.0,
        arm_geometry_ids=None,
    ):
        super().__init__()
        self._kinematics = kinematics
        self._centers = np.asarray(centers, dtype=float).reshape(-1, 3)
        self._radii = np.asarray(radii, dtype=float).reshape(-1)
        if self._radii.shape[0] != self._centers.shape[0]:
            raise ValueError("one radius per obstacle centre is needed")
        self._w = float(w)
        self._k = float(k)
        self._arm_ids = None if arm_geometry_ids is None else set(arm_geometry_ids)
        n = kinematics.num_positions
        self._n = n
        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._query_port = self.DeclareAbstractInputPort(
            "query_object", AbstractValue.Make(QueryObject())
        )
        state_only = {self._state_port.ticket()}
        self.DeclareVectorOutputPort(
            "collision_cost", BasicVector(1), self._calc_cost, state_only
        )
        self.DeclareVectorOutputPort(
            "end_effector_clearance",
            BasicVector(self._centers.shape[0]),
            self._calc_end_effector_clearance,
            state_only,
        )
        self.DeclareVectorOutputPort(
            "arm_clearance", BasicVector(1), self._calc_arm_clearance
        )

    @property
    def num_obstacles(self) -> int:
        return self._centers.shape[0]

    def _end_effector_position(self, context) -> np.ndarray:
        q = self._state_port.Eval(context)[: self._n]
        return self._kinematics.transform(q).translation()

    def _calc_cost(self, context, output) -> None:
        if self.num_obstacles == 0:
            output.SetAtIndex(0, 0.0)
            return
        p = self._end_effector_position(context)
        output.SetAtIndex(0, collision_cost(p, self._centers, self._w, self._k))

    def _calc_end_effector_clearance(self, context, output) -> None:
        if self.num_obstacles == 0:
            return
        p = self._end_effector_position(context)
        output.SetFromVector(np.linalg.norm(self._centers - p, axis=1) - self._radii)

    def _calc_arm_clearance(self, context, output) -> None:
        if self.num_obstacles == 0:
            output.SetAtIndex(0, np.inf)
            return
        query_object = self._query_port.Eval(context)
        clearance = np.inf
        for center, radius in zip(self._centers, self._radii):
            for result in query_object.ComputeSignedDistanceToPoint(center):
                if self._arm_ids is not None and result.id_G not in self._arm_ids:
                    continue
                clearance = min(clearance, result.distance - radius)
        output.SetAtIndex(0, clearance)
