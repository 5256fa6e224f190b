"""The collision-cost observer: the paper's C_o and honest clearances."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import GeometryId, QueryObject, Role
from pydrake.systems.framework import BasicVector, LeafSystem

from hjb_drake.control.laws import collision_cost
from hjb_drake.geometry import obstacles as obstacle_geometry
from hjb_drake.geometry.shapes import SphereShape, signed_distance_to_obstacle
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.systems.callbacks import weak_method


class CollisionCostObserver(LeafSystem):
    """Computes the paper's collision cost and the clearances to the
    obstacles.

    ``collision_cost`` is the paper's ``C_o = Σ_j w exp(-k ‖p_E - p_j‖)``
    from the end-effector position p_E and the obstacle centres p_j at the
    current time (a moving obstacle's centre moves): the input of the
    controller. The clearances are what the cost does not see: the end
    effector's signed distance to each obstacle's surface (analytic, exact
    for spheres, boxes and cylinders), and the whole arm's minimum signed
    distance to any obstacle, from SceneGraph: the signed distance of every
    (arm collision geometry, obstacle geometry) pair
    (``ComputeSignedDistancePairClosestPoints``, which ignores the collision
    filters that keep the obstacles virtual); negative inside.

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
        end_effector_clearance (O): signed distance of p_E to each obstacle.
        arm_clearance (1): min over the arm's collision geometry and the
            obstacles of the signed distance; +inf with no obstacles.

    Args:
        kinematics: pose of the end effector.
        obstacles: the scenario's obstacles (spheres, boxes, cylinders).
        w, k: the collision cost's weight and fall-off.
        obstacle_geometry_ids: the obstacles' proximity geometries in
            SceneGraph, one per obstacle (``ObstacleGeometry.geometry_ids``);
            needed when there are obstacles.
        arm_geometry_ids: the proximity geometries counted as the arm (every
            proximity geometry that is not an obstacle's when None).
    """

    __slots__ = ()

    def __init__(
        self,
        kinematics: ArmKinematics,
        obstacles: Sequence = (),
        *,
        w: float = 5.0,
        k: float = 50.0,
        obstacle_geometry_ids: Sequence[GeometryId] | None = None,
        arm_geometry_ids: Sequence[GeometryId] | None = None,
    ):
        super().__init__()
        self._kinematics = kinematics
        self._obstacles = list(obstacles)
        # The law's analytic geometry of each obstacle, built once.
        self._law_obstacles = [obstacle_geometry.law_obstacle(o) for o in obstacles]
        # Where each obstacle's centre is over time, built once.
        self._motions = [obstacle_geometry.motion(o) for o in self._obstacles]
        self._moving = any(m.moving for m in self._motions)
        self._centers = obstacle_geometry.centers(self._obstacles)
        if self._obstacles and obstacle_geometry_ids is None:
            raise ValueError(
                "CollisionCostObserver needs the obstacles' SceneGraph geometry "
                "ids (see hjb_drake.sim.station.add_obstacle_geometry)"
            )
        self._obstacle_ids = list(obstacle_geometry_ids or [])
        if len(self._obstacle_ids) != len(self._obstacles):
            raise ValueError("one geometry id per obstacle is needed")
        self._arm_ids = None if arm_geometry_ids is None else list(arm_geometry_ids)
        self._w = float(w)
        self._k = float(k)
        n = kinematics.num_positions
        self._n = n
        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._query_port = self.DeclareAbstractInputPort(
            "query_object", AbstractValue.Make(QueryObject())
        )
        state_and_time = {self._state_port.ticket(), self.time_ticket()}
        # (p_E is computed by each output that needs it, not kept in a cache
        # entry: a loop evaluates collision_cost alone, at every tick, and a
        # Python cache entry's evaluation cost several times the forward
        # kinematics it would save.)
        self.DeclareVectorOutputPort(
            "collision_cost",
            BasicVector(1),
            weak_method(self._calc_cost),
            state_and_time,
        )
        self.DeclareVectorOutputPort(
            "end_effector_clearance",
            BasicVector(len(self._obstacles)),
            weak_method(self._calc_end_effector_clearance),
            state_and_time,
        )
        self.DeclareVectorOutputPort(
            "arm_clearance", BasicVector(1), weak_method(self._calc_arm_clearance)
        )

    @property
    def num_obstacles(self) -> int:
        return len(self._obstacles)

    @property
    def obstacle_speed(self) -> float:
        """The fastest obstacle's speed, m/s (0 when none moves; a scripted
        one's largest)."""
        return max((m.max_speed() for m in self._motions), default=0.0)

    def _centers_at(self, context) -> np.ndarray:
        if not self._moving:
            return self._centers
        t = context.get_time()
        return np.array([m.center(t) for m in self._motions]).reshape(-1, 3)

    def _end_effector_at(self, q) -> np.ndarray:
        return self._kinematics.transform(q).translation()

    def _end_effector_position(self, context) -> np.ndarray:
        return self._end_effector_at(self._state_port.Eval(context)[: self._n])

    def _calc_cost(self, context, output) -> None:
        if self.num_obstacles == 0:
            output.SetAtIndex(0, 0.0)
            return
        p = self._end_effector_position(context)
        output.SetAtIndex(
            0, collision_cost(p, self._centers_at(context), self._w, self._k)
        )

    def _calc_end_effector_clearance(self, context, output) -> None:
        if self.num_obstacles == 0:
            return
        p = self._end_effector_position(context).reshape(1, 3)
        output.SetFromVector(self._end_effector_distances(p, [context.get_time()])[0])

    def end_effector_clearances(self, times, q) -> np.ndarray:
        """The ``end_effector_clearance`` port at samples: (N, O) for joint
        positions `q` (N, n) at `times` (N,), the port's numbers exactly
        (each sample's end effector as the port computes it; a fixed
        obstacle's distances for every sample in one call)."""
        q = np.asarray(q, dtype=float).reshape(-1, self._n)
        positions = np.array([self._end_effector_at(q_k) for q_k in q]).reshape(-1, 3)
        return self._end_effector_distances(positions, times)

    def _end_effector_distances(self, positions, times) -> np.ndarray:
        """Signed distances (N, O) of end-effector `positions` (N, 3) at
        `times` (N,) to each obstacle. (A fixed sphere's are elementwise
        arithmetic, so all rows at once give each row's numbers; a box or
        cylinder rotates the points by a matrix product, whose rounding may
        depend on the number of rows, and a moving obstacle is where it is
        at each time: those go row by row.)"""
        distances = np.empty((len(positions), self.num_obstacles))
        for j, (motion, shape) in enumerate(
            zip(self._motions, self._law_obstacles, strict=True)
        ):
            if isinstance(shape, SphereShape) and not motion.moving:
                distances[:, j] = signed_distance_to_obstacle(positions, shape)[0]
                continue
            for k, (p, t) in enumerate(zip(positions, times, strict=True)):
                distances[k, j] = signed_distance_to_obstacle(p, shape, t)[0][0]
        return distances

    def _arm_geometry_ids(self, query_object) -> list[GeometryId]:
        if self._arm_ids is None:
            obstacle_ids = set(self._obstacle_ids)
            inspector = query_object.inspector()
            self._arm_ids = [
                g
                for g in inspector.GetAllGeometryIds(Role.kProximity)
                if g not in obstacle_ids
            ]
        return self._arm_ids

    def _calc_arm_clearance(self, context, output) -> None:
        if self.num_obstacles == 0:
            output.SetAtIndex(0, np.inf)
            return
        query_object = self._query_port.Eval(context)
        clearance = np.inf
        for arm_id in self._arm_geometry_ids(query_object):
            for obstacle_id in self._obstacle_ids:
                pair = query_object.ComputeSignedDistancePairClosestPoints(
                    arm_id, obstacle_id
                )
                clearance = min(clearance, pair.distance)
        output.SetAtIndex(0, clearance)
