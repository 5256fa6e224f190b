"""The arm's clearance to itself, from Drake's own collision geometry.

``SelfContact`` holds a small diagram of the arm alone (its plant and
SceneGraph, the UR10's collision cylinders) and asks SceneGraph for the
signed distance of every geometry pair it does not filter: MultibodyPlant
filters the pairs of bodies joined by a joint (adjacent links), so what is
left is the pairs of non-adjacent links, the pairs that can meet when the
arm folds onto itself. A negative distance is self-contact.

This is the checker's view (task samplers, episode records): the exact
geometry, one SceneGraph query per configuration. The law and the planner
use the sphere cover of the same pairs (``ArmSpheres.self_pairs``).
"""

from __future__ import annotations

import functools

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from hjb_drake.model.arm import add_ur10_model


class SelfContact:
    """Signed distances between the arm's non-adjacent links.

    Args:
        max_distance: pairs farther apart than this (m) are not reported
            (their distance counts as +inf); the query is cheaper the
            smaller it is.
    """

    def __init__(self, max_distance: float = 0.5):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        add_ur10_model(plant)
        plant.Finalize()
        self._diagram = builder.Build()
        self._plant = plant
        self._scene_graph: SceneGraph = scene_graph
        self._context = self._diagram.CreateDefaultContext()
        self._plant_context = plant.GetMyMutableContextFromRoot(self._context)
        self._sg_context = scene_graph.GetMyContextFromRoot(self._context)
        self._max_distance = float(max_distance)
        inspector = scene_graph.model_inspector()
        self._body_of = {}
        for geometry_id in inspector.GetAllGeometryIds():
            frame = inspector.GetFrameId(geometry_id)
            body = plant.GetBodyFromFrameId(frame)
            if body is not None:
                self._body_of[geometry_id] = body.name()

    @property
    def num_positions(self) -> int:
        return self._plant.num_positions()

    def _pairs(self, q):
        self._plant.SetPositions(self._plant_context, np.asarray(q, dtype=float))
        query = self._scene_graph.get_query_output_port().Eval(self._sg_context)
        return query.ComputeSignedDistancePairwiseClosestPoints(self._max_distance)

    def clearance(self, q) -> float:
        """The smallest signed distance between two non-adjacent links at q
        (m; negative: self-contact; +inf when none is within max_distance)."""
        distances = [pair.distance for pair in self._pairs(q)]
        return float(min(distances)) if distances else float("inf")

    def closest_pair(self, q) -> tuple[str, str, float] | None:
        """The two links (body names) nearest each other at q and their
        distance, m; None when no pair is within max_distance."""
        pairs = list(self._pairs(q))
        if not pairs:
            return None
        pair = min(pairs, key=lambda p: p.distance)
        return self._body_of[pair.id_A], self._body_of[pair.id_B], float(pair.distance)

    def body_pairs(self) -> set[frozenset[str]]:
        """The pairs of links (body names) SceneGraph checks against each
        other (the non-adjacent ones), read at a configuration where every
        pair is within reach of a 10 m query."""
        checker = SelfContact.__new__(SelfContact)
        checker.__dict__.update(self.__dict__)
        checker._max_distance = 10.0
        return {
            frozenset((self._body_of[p.id_A], self._body_of[p.id_B]))
            for p in checker._pairs(np.zeros(self.num_positions))
        }

    def path_clearance(self, Q) -> float:
        """The smallest ``clearance`` over the configurations Q (K, n)."""
        return float(min((self.clearance(q) for q in np.asarray(Q)), default=np.inf))


@functools.cache
def self_contact_checker() -> SelfContact:
    """One checker per process (its diagram is built once)."""
    return SelfContact()
