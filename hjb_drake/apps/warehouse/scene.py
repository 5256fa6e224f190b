"""The warehouse scenes: a cluttered table with a storage box, and a conveyor.

Each scene is a model-directives file in ``hjb_drake/model/models/``
(``table_scene.dmd.yaml``, ``conveyor_scene.dmd.yaml``) whose objects
(SDFormat files in ``models/warehouse/``) are welded to the world; the suction gripper is its own
directives file (``suction_gripper.dmd.yaml``), welded to the arm's ``tool0``.
Everything resolves through the ``hjb_drake_models`` package, offline.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Box, Cylinder, SceneGraph, Sphere
from pydrake.math import RollPitchYaw
from pydrake.multibody.parsing import (
    ModelInstanceInfo,
)
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex

from hjb_drake.model.arm import add_directives
from hjb_drake.resources import MODELS_DIR
from hjb_drake.sim.configs import BoxObstacle, CylinderObstacle, SphereObstacle
from hjb_drake.sim.station import detached_geometry_ids

# Tool centre point of the suction gripper (the cup's face) in tool0, metres:
# the controlled point, ``ArmKinematics(plant, p_TE=TCP_OFFSET)``. The model's
# frame ``suction_gripper::tcp`` is at the same place.
TCP_OFFSET = (0.0, 0.0, 0.13)

# Tool pointing straight down (tool z = -W z, tool x = W x): a 180° roll.
DOWNWARD_QUATERNION_WXYZ = (0.0, 1.0, 0.0, 0.0)

# A collision-free home configuration per scene: the TCP 0.35 m above the
# table (at [-0.75, 0.10, 0.35]) or 0.30 m above the belt's centre (at
# [-0.80, 0.0, 0.30]), pointing down (IK from the UR's usual home).
NOMINAL_POSITIONS = {
    "table": (-0.3510, -1.4492, 1.7372, -1.8588, -1.5708, 1.2198),
    "conveyor": (-0.2064, -1.3532, 1.7152, -1.9328, -1.5708, 1.3644),
}
NOMINAL_TCP_POSITIONS = {
    "table": (-0.75, 0.10, 0.35),
    "conveyor": (-0.80, 0.0, 0.30),
}

SCENE_FILES = {
    "table": "table_scene.dmd.yaml",
    "conveyor": "conveyor_scene.dmd.yaml",
}
GRIPPER_FILE = "suction_gripper.dmd.yaml"


def tcp_offset() -> np.ndarray:
    """Returns p_TE (3,), the gripper's tool centre point in tool0."""
    return np.array(TCP_OFFSET, dtype=float)


def scene_file(scene: str) -> str:
    """Returns the path of a scene's directives file (``table``/``conveyor``)."""
    if scene not in SCENE_FILES:
        raise ValueError(
            f"unknown warehouse scene {scene!r}; one of {list(SCENE_FILES)}"
        )
    return str(MODELS_DIR / SCENE_FILES[scene])


def add_suction_gripper(plant: MultibodyPlant) -> list[ModelInstanceInfo]:
    """Welds the suction gripper to the arm's flange (``ur10::tool0``) of an
    unfinalized plant that holds the arm."""
    return add_directives(plant, MODELS_DIR / GRIPPER_FILE)


def add_warehouse_scene(
    plant: MultibodyPlant, scene: str = "table", *, gripper: bool = True
) -> list[ModelInstanceInfo]:
    """Adds a warehouse scene (and the suction gripper) to an unfinalized plant.

    The arm must already be in the plant (``add_ur10_model``: model instance
    ``ur10``) when `gripper` is true, since the gripper is welded to
    ``ur10::tool0``.

    Args:
        plant: the plant, before ``Finalize``; registered with a SceneGraph
            if the scene's geometry is to be drawn or queried.
        scene: ``"table"`` (case I) or ``"conveyor"`` (case II).
        gripper: also weld the suction gripper to the arm's flange.

    Returns:
        The added model instances (name, instance, parent/child frames).
    """
    added = add_directives(plant, scene_file(scene))
    if gripper:
        added.extend(add_suction_gripper(plant))
    return added


# The storage box's floor (top face) centre per scene, W, m (the box model's
# floor is 1 cm thick; see the directives).
BOX_FLOORS = {
    "table": (-0.75, -0.30, 0.01),
    "conveyor": (-0.15, 0.80, 0.01),
}
# The models that are the scenes' fixed obstacles (clutter and masts): the
# points of the paper's collision cost C_o are their geometries' centres.
OBSTACLE_MODELS = ("clutter_box", "clutter_cylinder", "post")
# The models an obstacle-aware controller steers around: those, and the
# storage box's walls (the paper's C_o leaves the box out: the arm goes into
# it to place).
AVOIDED_MODELS = (*OBSTACLE_MODELS, "storage_box")
# Models that move with the arm.
ARM_MODELS = ("ur10", "suction_gripper")


def _collision_geometries(plant: MultibodyPlant, model_names) -> list:
    ids = []
    for name in model_names:
        if not plant.HasModelInstanceNamed(name):
            continue
        instance = plant.GetModelInstanceByName(name)
        for index in plant.GetBodyIndices(instance):
            body = plant.get_body(index)
            ids.extend(plant.GetCollisionGeometriesForBody(body))
    return ids


def arm_geometry_ids(plant: MultibodyPlant, scene_graph: SceneGraph) -> list:
    """The collision geometries that move with the arm: the UR10's links
    (not its base, which is welded to the world) and the gripper's (detached
    from the plant: ``hjb_drake.sim.station.detached_geometry_ids``)."""
    base = plant.GetBodyByName("base", plant.GetModelInstanceByName("ur10"))
    excluded = set(plant.GetCollisionGeometriesForBody(base))
    return detached_geometry_ids(
        scene_graph,
        [g for g in _collision_geometries(plant, ARM_MODELS) if g not in excluded],
    )


def scene_geometry_ids(plant: MultibodyPlant, scene_graph: SceneGraph) -> list:
    """The scene's collision geometries: every one not of the arm's models
    (detached from the plant, as ``arm_geometry_ids``)."""
    arm = set(_collision_geometries(plant, ARM_MODELS))
    return detached_geometry_ids(
        scene_graph,
        [
            g
            for name in _model_names(plant)
            if name not in ARM_MODELS
            for g in _collision_geometries(plant, [name])
            if g not in arm
        ],
    )


def _model_names(plant: MultibodyPlant) -> list[str]:
    return [
        plant.GetModelInstanceName(ModelInstanceIndex(i))
        for i in range(plant.num_model_instances())
    ]


def _fixed_geometry_poses(plant: MultibodyPlant, scene_graph, model_names):
    """(geometry id, X_WG) of the collision geometries of the named (welded)
    models, at the plant's default configuration."""
    context = plant.CreateDefaultContext()
    inspector = scene_graph.model_inspector()
    for geometry_id in _collision_geometries(plant, model_names):
        body = plant.GetBodyFromFrameId(inspector.GetFrameId(geometry_id))
        X_WB = plant.EvalBodyPoseInWorld(context, body)
        yield geometry_id, X_WB @ inspector.GetPoseInFrame(geometry_id)


def obstacle_centers(plant: MultibodyPlant, scene_graph) -> np.ndarray:
    """The centres (O, 3) of the scene's fixed obstacles' collision
    geometries in W (``OBSTACLE_MODELS``), for the collision cost."""
    centers = [
        X_WG.translation()
        for _, X_WG in _fixed_geometry_poses(plant, scene_graph, OBSTACLE_MODELS)
    ]
    return np.array(centers, dtype=float).reshape(-1, 3)


def scene_obstacles(plant: MultibodyPlant, scene_graph) -> list:
    """The scene's fixed obstacles (``AVOIDED_MODELS``) as scenario obstacle
    entries, one per collision geometry (boxes, cylinders and spheres), for
    a controller that steers around obstacles (``!HjbAvoidConfig``, the
    obstacle-aware baselines)."""
    inspector = scene_graph.model_inspector()
    obstacles = []
    for geometry_id, X_WG in _fixed_geometry_poses(plant, scene_graph, AVOIDED_MODELS):
        center = X_WG.translation().tolist()
        rpy_deg = np.degrees(RollPitchYaw(X_WG.rotation()).vector()).tolist()
        shape = inspector.GetShape(geometry_id)
        name = inspector.GetName(geometry_id)
        if isinstance(shape, Box):
            obstacles.append(
                BoxObstacle(
                    name=name, center=center, size=list(shape.size()), rpy_deg=rpy_deg
                )
            )
        elif isinstance(shape, Cylinder):
            obstacles.append(
                CylinderObstacle(
                    name=name,
                    center=center,
                    radius=shape.radius(),
                    length=shape.length(),
                    rpy_deg=rpy_deg,
                )
            )
        elif isinstance(shape, Sphere):
            obstacles.append(
                SphereObstacle(name=name, center=center, radius=shape.radius())
            )
        else:
            raise TypeError(
                f"scene obstacle {name}: a {type(shape).__name__}, not a box, "
                "cylinder or sphere"
            )
    return obstacles


# The eye-to-hand camera of each scene: where it is and the point it looks
# at (W, m), on the side away from the arm's base, looking down at about
# 50 deg so the gripper over an item hides little of its top face.
CAMERA_VIEWS = {
    "table": ((-0.80, 0.55, 1.30), (-0.78, 0.10, 0.0)),
    "conveyor": ((-1.25, -0.10, 1.50), (-0.80, 0.02, 0.0)),
}
# Where the items are picked from, ((x_min, x_max), (y_min, y_max)) in W,
# m: the detector ignores blobs elsewhere (items in the box or the cup).
PICK_REGIONS = {
    "table": ((-1.10, -0.45), (-0.15, 0.45)),
    "conveyor": ((-1.00, -0.60), (-1.00, 1.00)),
}
