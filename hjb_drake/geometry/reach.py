"""How far a joint motion can move a plant's collision geometry: a bound
from the kinematic chain alone, for skipping distance queries that cannot
change a minimum.

A revolute joint turning at rate q̇_j moves a point x at ``|q̇_j|`` times x's
distance from the joint's axis, and that distance is at most the lengths of
the fixed offsets from the joint's frame to x, summed (the triangle
inequality over the chain). So along the straight joint line from q to
q + Δq no point of geometry g moves farther than ``Σ_j ρ_gj |Δq_j|``, and no
signed distance to g changes by more.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.geometry import Box, Capsule, Cylinder, Ellipsoid, Sphere
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointIndex


def bounding_radius(shape) -> float | None:
    """The radius of a ball about the shape's frame origin holding the
    whole shape (Drake's primitives are centred on their frame), or None for
    a shape this does not bound (a mesh, a half space)."""
    if isinstance(shape, Sphere):
        return shape.radius()
    if isinstance(shape, Box):
        return 0.5 * float(
            np.linalg.norm([shape.width(), shape.depth(), shape.height()])
        )
    if isinstance(shape, Cylinder):
        return float(np.hypot(shape.radius(), 0.5 * shape.length()))
    if isinstance(shape, Capsule):
        return shape.radius() + 0.5 * shape.length()
    if isinstance(shape, Ellipsoid):
        return max(shape.a(), shape.b(), shape.c())
    return None


def point_reach(
    plant: MultibodyPlant, body_index, distance: float
) -> np.ndarray | None:
    """ρ (n,): a point of the body at most `distance` from the body's origin
    is never farther than ρ_j from joint j's axis (column: the joint's
    position index; 0 for a joint that does not move the body). None when a
    joint on the body's way to the world is not revolute or welded."""
    inboard = {}
    for index in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(index))
        inboard[joint.child_body().index()] = joint
    world = plant.world_body().index()
    reach = np.zeros(plant.num_positions())
    length = float(distance)
    index = body_index
    while index != world:
        joint = inboard.get(index)
        if joint is None:
            return None
        # From the body's origin to the joint's (its child frame's).
        length += _offset(joint.frame_on_child())
        if joint.type_name() == "revolute":
            reach[joint.position_start()] = length
        elif joint.num_positions() != 0:
            return None
        # On to the parent body's origin.
        length += _offset(joint.frame_on_parent())
        index = joint.parent_body().index()
    return reach


def geometry_reach(
    plant: MultibodyPlant, inspector, geometry_ids: Sequence
) -> np.ndarray | None:
    """ρ (G, n): geometry g's points are never farther than ρ_gj from joint
    j's axis, for `geometry_ids` registered by `plant` (`inspector`:
    SceneGraph's); ``point_reach`` of the ball about the geometry. None when
    a geometry's shape or a joint is not one this bounds."""
    rows = []
    for geometry_id in geometry_ids:
        radius = bounding_radius(inspector.GetShape(geometry_id))
        if radius is None:
            return None
        body = plant.GetBodyFromFrameId(inspector.GetFrameId(geometry_id))
        if body is None:
            # Posed by another source: no joint of this plant moves it.
            rows.append(np.zeros(plant.num_positions()))
            continue
        offset = np.linalg.norm(inspector.GetPoseInFrame(geometry_id).translation())
        row = point_reach(plant, body.index(), radius + float(offset))
        if row is None:
            return None
        rows.append(row)
    return np.array(rows).reshape(-1, plant.num_positions())


def _offset(frame) -> float:
    return float(np.linalg.norm(frame.GetFixedPoseInBodyFrame().translation()))
