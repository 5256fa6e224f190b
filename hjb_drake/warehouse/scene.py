"""The warehouse scenes: a cluttered table with a storage box, and a conveyor.

Each scene is a model-directives file in ``models/`` (``table_scene.dmd.yaml``,
``conveyor_scene.dmd.yaml``) whose objects (SDFormat files in
``models/warehouse/``) are welded to the world; the suction gripper is its own
directives file (``suction_gripper.dmd.yaml``), welded to the arm's ``tool0``.
Everything resolves through the ``hjb_drake_models`` package, offline.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.parsing import (
    LoadModelDirectives,
    ModelInstanceInfo,
    Parser,
    ProcessModelDirectives,
)
from pydrake.multibody.plant import MultibodyPlant

from hjb_drake.station import MODELS_DIR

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
    files = [scene_file(scene)]
    if gripper:
        files.append(str(MODELS_DIR / GRIPPER_FILE))
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(MODELS_DIR / "package.xml"))
    added = []
    for filename in files:
        directives = LoadModelDirectives(filename)
        added.extend(ProcessModelDirectives(directives, plant, parser))
    return added
