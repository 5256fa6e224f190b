"""The obstacles as SceneGraph geometry: drawn, queried, and moving."""

from __future__ import annotations

from collections.abc import Sequence

from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    CollisionFilterDeclaration,
    FramePoseVector,
    GeometryFrame,
    GeometryId,
    GeometryInstance,
    GeometrySet,
    IllustrationProperties,
    ProximityProperties,
    Rgba,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from hjb_drake.geometry import obstacles as obstacle_geometry
from hjb_drake.systems.callbacks import weak_method

OBSTACLE_RGBA = Rgba(0.9, 0.25, 0.2, 0.55)


class ObstacleGeometry(LeafSystem):
    """A SceneGraph geometry source holding a scenario's obstacles, each on
    its own frame, posed where its centre's motion puts it at t
    (``center + velocity·t`` and its waypoint script).

    The obstacles are virtual, as in the paper: they have proximity geometry
    (so SceneGraph measures the arm's true signed distance to them) but are
    excluded from collision with everything, so a dynamic plant is never
    pushed by them; the clearance reports how close the arm came.

    .. pydrake_system::

        name: ObstacleGeometry
        output_ports:
        - geometry_pose

    Ports:
        geometry_pose: the FramePoseVector of the obstacles' frames, for
            SceneGraph's source pose input (``source_id``).

    Args:
        scene_graph: the diagram's SceneGraph (every other geometry, i.e. the
            arm's, registered already).
        obstacles: the scenario's obstacles (spheres, boxes, cylinders).
    """

    __slots__ = ()

    def __init__(self, scene_graph: SceneGraph, obstacles: Sequence):
        super().__init__()
        self._obstacles = list(obstacles)
        self._source_id = scene_graph.RegisterSource("obstacles")
        self._frame_ids = []
        self._geometry_ids: list[GeometryId] = []
        for i, obstacle in enumerate(self._obstacles):
            name = f"obstacle_{i}_{obstacle.name}"
            frame_id = scene_graph.RegisterFrame(self._source_id, GeometryFrame(name))
            geometry_id = scene_graph.RegisterGeometry(
                self._source_id,
                frame_id,
                GeometryInstance(
                    RigidTransform(), obstacle_geometry.shape(obstacle), name
                ),
            )
            scene_graph.AssignRole(self._source_id, geometry_id, ProximityProperties())
            illustration = IllustrationProperties()
            illustration.AddProperty("phong", "diffuse", OBSTACLE_RGBA)
            scene_graph.AssignRole(self._source_id, geometry_id, illustration)
            self._frame_ids.append(frame_id)
            self._geometry_ids.append(geometry_id)
        # Each frame moves by translation only: X_WO(t) = [R ; p(t)], p(t)
        # the centre's motion (a constant velocity and a waypoint script).
        self._rotations = [obstacle_geometry.rotation(o) for o in self._obstacles]
        self._motions = [obstacle_geometry.motion(o) for o in self._obstacles]
        if self._geometry_ids:
            mine = GeometrySet(self._geometry_ids)
            others = GeometrySet(
                [
                    g
                    for g in scene_graph.model_inspector().GetAllGeometryIds()
                    if g not in set(self._geometry_ids)
                ]
            )
            scene_graph.collision_filter_manager().Apply(
                CollisionFilterDeclaration()
                .ExcludeWithin(mine)
                .ExcludeBetween(mine, others)
            )
        self.DeclareAbstractOutputPort(
            "geometry_pose",
            lambda: AbstractValue.Make(FramePoseVector()),
            # (Not the bound method itself: it would keep the diagram alive.)
            weak_method(self._calc_poses),
            {self.time_ticket()},
        )

    @property
    def source_id(self):
        return self._source_id

    @property
    def obstacles(self) -> list:
        return list(self._obstacles)

    @property
    def geometry_ids(self) -> list[GeometryId]:
        """One proximity geometry per obstacle, in the scenario's order."""
        return list(self._geometry_ids)

    def _calc_poses(self, context, output) -> None:
        poses = output.get_mutable_value()
        t = context.get_time()
        for frame_id, R_WO, motion in zip(
            self._frame_ids, self._rotations, self._motions, strict=True
        ):
            poses.set_value(frame_id, RigidTransform(R_WO, motion.center(t)))
