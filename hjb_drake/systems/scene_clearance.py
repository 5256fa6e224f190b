"""How close the arm comes to a fixed scene (the warehouse's table, box,
conveyor and posts)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import GeometryId, QueryObject
from pydrake.systems.framework import BasicVector, LeafSystem

from hjb_drake.systems.callbacks import weak_method


class SceneClearanceObserver(LeafSystem):
    """The smallest signed distance between the arm's collision geometry
    and the scene's, from SceneGraph's broad-phase query
    ``ComputeSignedDistancePairwiseClosestPoints(max_distance)`` (which
    honours the collision filters: the scene is real geometry here, not the
    virtual obstacles of the paper's cases). Pairs farther apart than
    `max_distance` are not measured: the output is then `max_distance`, a
    lower bound.

    .. pydrake_system::

        name: SceneClearanceObserver
        input_ports:
        - query_object
        output_ports:
        - arm_clearance

    Ports:
        query_object: SceneGraph's query object.
        arm_clearance (1): min signed distance (m; negative: penetration),
            capped at `max_distance`.

    Args:
        arm_geometry_ids: the proximity geometries of the moving arm (and
            its tool).
        scene_geometry_ids: the scene's proximity geometries.
        max_distance: the query's cut-off, m.
    """

    __slots__ = ()

    def __init__(
        self,
        arm_geometry_ids: Sequence[GeometryId],
        scene_geometry_ids: Sequence[GeometryId],
        *,
        max_distance: float = 0.2,
    ):
        super().__init__()
        self._arm = set(arm_geometry_ids)
        self._scene = set(scene_geometry_ids)
        if not self._arm or not self._scene:
            raise ValueError("SceneClearanceObserver needs arm and scene geometry")
        self._max_distance = float(max_distance)
        self._query_port = self.DeclareAbstractInputPort(
            "query_object", AbstractValue.Make(QueryObject())
        )
        self.DeclareVectorOutputPort(
            "arm_clearance", BasicVector(1), weak_method(self._calc_clearance)
        )

    @property
    def max_distance(self) -> float:
        return self._max_distance

    def _calc_clearance(self, context, output) -> None:
        query_object = self._query_port.Eval(context)
        clearance = self._max_distance
        for pair in query_object.ComputeSignedDistancePairwiseClosestPoints(
            self._max_distance
        ):
            a, b = pair.id_A, pair.id_B
            if (a in self._arm and b in self._scene) or (
                b in self._arm and a in self._scene
            ):
                clearance = min(clearance, pair.distance)
        output.SetAtIndex(0, float(np.minimum(clearance, self._max_distance)))
