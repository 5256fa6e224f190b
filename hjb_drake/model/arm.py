"""The arm's own model: the UR10 (and the tool it carries) alone, apart from
the simulated plant.

Controllers, pre-flight checks, plots and checkers compute on this model
(Drake's "a separate plant, different from the simulated plant"), so what a
scene adds to the simulation (its objects, its degrees of freedom) never
changes what a controller computes.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

from pydrake.geometry import SceneGraph
from pydrake.multibody.parsing import (
    LoadModelDirectives,
    Parser,
    ProcessModelDirectives,
)
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex

from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.resources import MODELS_DIR, MODELS_PACKAGE_XML

MODEL_URL = "package://hjb_drake_models/ur10.urdf"
# The arm as model directives (the URDF, welded to the world).
ARM_DIRECTIVES = MODELS_DIR / "ur10.dmd.yaml"

# Adds the tool's models to an unfinalized plant that holds the arm.
AddTool = Callable[[MultibodyPlant], object]


def add_directives(plant: MultibodyPlant, filename) -> list:
    """Adds the models of a model-directives file (``package://hjb_drake_models``
    resolved offline) to an unfinalized plant; returns their
    ``ModelInstanceInfo``."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(MODELS_PACKAGE_XML))
    return ProcessModelDirectives(LoadModelDirectives(str(filename)), plant, parser)


def add_ur10_model(plant: MultibodyPlant) -> ModelInstanceIndex:
    """Adds the UR10 (model instance ``ur10``) to an unfinalized plant,
    ``base`` welded to the world, from its directives."""
    (added,) = add_directives(plant, ARM_DIRECTIVES)
    return added.model_instance


@dataclass(frozen=True)
class ArmModel:
    """A finalized arm-only plant, registered with its own SceneGraph (for
    the arm's collision geometry)."""

    plant: MultibodyPlant
    scene_graph: SceneGraph

    def kinematics(self, p_TE=(0.0, 0.0, 0.0)) -> ArmKinematics:
        """The end effector's kinematics at `p_TE` from ``tool0``."""
        return ArmKinematics(self.plant, p_TE=p_TE)


@functools.cache
def make_arm_model(add_tool: AddTool | None = None) -> ArmModel:
    """The UR10 alone (and, with `add_tool`, the tool welded to it).

    Built once per process and tool (it took 4.8 ms, 40 % of building an
    episode's diagram): the finalized plant and its SceneGraph are only read,
    and every user (``ArmKinematics``, ``ArmSpheres``) keeps its own context.
    """
    scene_graph = SceneGraph()
    plant = MultibodyPlant(time_step=0.0)
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    add_ur10_model(plant)
    if add_tool is not None:
        add_tool(plant)
    plant.Finalize()
    return ArmModel(plant, scene_graph)


def make_kinematics_plant() -> MultibodyPlant:
    """A finalized, standalone UR10 plant, for kinematics and IK outside a
    diagram (the arm model's plant)."""
    return make_arm_model().plant
