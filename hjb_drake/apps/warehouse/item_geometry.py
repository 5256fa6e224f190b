"""The warehouse items as SceneGraph geometry, for drawing."""

from __future__ import annotations

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    Box,
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    IllustrationProperties,
    PerceptionProperties,
    RenderLabel,
    Rgba,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from hjb_drake.apps.warehouse.item_detector import item_color
from hjb_drake.systems.callbacks import weak_method

# Item i's render label (in the camera's label image) is FIRST_ITEM_LABEL + i.
FIRST_ITEM_LABEL = 1000


def item_rgba(index: int) -> Rgba:
    """Item `index`'s colour (``item_detector.ITEM_COLORS``)."""
    return Rgba(*item_color(index), 1.0)


class ItemGeometry(LeafSystem):
    """A SceneGraph source drawing N items as boxes, each on its own frame
    posed by the ``item_poses`` input (the grasp point, the centre of the
    item's top face), item i in colour ``item_rgba(i)``, for the viewer
    (illustration) and the camera (perception, render label
    ``FIRST_ITEM_LABEL + i``). The items are not simulated physically, so
    they have no proximity geometry.

    .. pydrake_system::

        name: ItemGeometry
        input_ports:
        - item_poses
        output_ports:
        - geometry_pose

    Ports:
        item_poses (7N): every item's grasp pose [p ; q_wxyz] in W.
        geometry_pose: the FramePoseVector for SceneGraph (``source_id``).

    Args:
        scene_graph: the diagram's SceneGraph.
        num_items: N.
        size: the items' box (x, y, height), m.
    """

    __slots__ = ()

    def __init__(
        self, scene_graph: SceneGraph, num_items: int, size=(0.06, 0.06, 0.05)
    ):
        super().__init__()
        self._num_items = int(num_items)
        width, depth, height = (float(s) for s in size)
        self._source_id = scene_graph.RegisterSource("items")
        # The box hangs below its grasp point: its centre is half its height
        # down the frame's z (the frame is the tool's: z points down).
        X_FG = RigidTransform(p=[0.0, 0.0, 0.5 * height])
        self._frame_ids = []
        for i in range(self._num_items):
            frame_id = scene_graph.RegisterFrame(
                self._source_id, GeometryFrame(f"item_{i}")
            )
            geometry_id = scene_graph.RegisterGeometry(
                self._source_id,
                frame_id,
                GeometryInstance(X_FG, Box(width, depth, height), f"item_{i}"),
            )
            illustration = IllustrationProperties()
            illustration.AddProperty("phong", "diffuse", item_rgba(i))
            scene_graph.AssignRole(self._source_id, geometry_id, illustration)
            perception = PerceptionProperties()
            perception.AddProperty("phong", "diffuse", item_rgba(i))
            perception.AddProperty("label", "id", RenderLabel(FIRST_ITEM_LABEL + i))
            scene_graph.AssignRole(self._source_id, geometry_id, perception)
            self._frame_ids.append(frame_id)
        self._poses_port = self.DeclareVectorInputPort(
            "item_poses", 7 * self._num_items
        )
        self.DeclareAbstractOutputPort(
            "geometry_pose",
            lambda: AbstractValue.Make(FramePoseVector()),
            # (Not the bound method itself: it would keep the diagram alive.)
            weak_method(self._calc_poses),
            {self._poses_port.ticket()},
        )

    @property
    def source_id(self):
        return self._source_id

    def _calc_poses(self, context, output) -> None:
        poses = np.asarray(self._poses_port.Eval(context), dtype=float).reshape(-1, 7)
        frames = output.get_mutable_value()
        for frame_id, pose in zip(self._frame_ids, poses, strict=True):
            quaternion = pose[3:] / np.linalg.norm(pose[3:])
            frames.set_value(frame_id, RigidTransform(Quaternion(quaternion), pose[:3]))
