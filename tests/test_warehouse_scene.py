"""Tests of the warehouse scenes (models/*_scene.dmd.yaml) and the gripper."""

import numpy as np
import pytest
from pydrake.multibody.parsing import LoadModelDirectives
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from hjb_drake.apps.warehouse.config import ConveyorConfig
from hjb_drake.apps.warehouse.scene import (
    NOMINAL_POSITIONS,
    NOMINAL_TCP_POSITIONS,
    TCP_OFFSET,
    add_warehouse_scene,
    scene_file,
    tcp_offset,
)
from hjb_drake.model.arm import add_ur10_model
from hjb_drake.model.kinematics import ArmKinematics

SCENES = ["table", "conveyor"]


def _build(scene):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    add_ur10_model(plant)
    added = add_warehouse_scene(plant, scene)
    plant.Finalize()
    diagram = builder.Build()
    return plant, scene_graph, diagram, added


def _expected_welds(scene):
    """(child frame name, X_WC) of every weld to the world in the file."""
    welds = {}
    for directive in LoadModelDirectives(scene_file(scene)).directives:
        weld = directive.add_weld
        if weld is None or weld.parent != "world":
            continue
        welds[weld.child] = weld.X_PC.GetDeterministicValue()
    return welds


@pytest.mark.parametrize("scene", SCENES)
def test_scene_bodies_are_where_the_directives_say(scene):
    plant, _, diagram, added = _build(scene)
    context = plant.GetMyContextFromRoot(diagram.CreateDefaultContext())
    welds = _expected_welds(scene)
    assert len(welds) >= 3
    world_children = {info.child_frame_name for info in added}
    for child, X_WC_expected in welds.items():
        model, frame = child.split("::")
        assert frame in world_children
        body = plant.GetBodyByName(frame, plant.GetModelInstanceByName(model))
        X_WB = plant.EvalBodyPoseInWorld(context, body)
        assert np.allclose(
            X_WB.GetAsMatrix4(), X_WC_expected.GetAsMatrix4(), atol=1e-12
        ), child


@pytest.mark.parametrize("scene", SCENES)
def test_gripper_is_welded_to_tool0_with_the_tcp_at_the_offset(scene):
    plant, _, diagram, _ = _build(scene)
    context = plant.GetMyContextFromRoot(diagram.CreateDefaultContext())
    tool0 = plant.GetFrameByName("tool0")
    gripper = plant.GetBodyByName("suction_gripper")
    # The gripper's parent in the tree is the flange (a weld, no dof).
    parent_joints = [
        plant.get_joint(index)
        for index in plant.GetJointIndices()
        if plant.get_joint(index).child_body().index() == gripper.index()
    ]
    assert len(parent_joints) == 1
    assert parent_joints[0].type_name() == "weld"
    assert parent_joints[0].parent_body().index() == tool0.body().index()
    X_TG = plant.CalcRelativeTransform(context, tool0, gripper.body_frame())
    assert np.allclose(X_TG.GetAsMatrix4(), np.eye(4), atol=1e-12)
    X_T_tcp = plant.CalcRelativeTransform(context, tool0, plant.GetFrameByName("tcp"))
    assert np.allclose(X_T_tcp.translation(), TCP_OFFSET, atol=1e-12)
    assert np.allclose(X_T_tcp.rotation().matrix(), np.eye(3), atol=1e-12)
    assert np.allclose(tcp_offset(), [0.0, 0.0, 0.13])


@pytest.mark.parametrize("scene", SCENES)
def test_nominal_configuration_is_collision_free(scene):
    plant, scene_graph, diagram, _ = _build(scene)
    root = diagram.CreateDefaultContext()
    q = np.array(NOMINAL_POSITIONS[scene])
    plant.SetPositions(plant.GetMyMutableContextFromRoot(root), q)
    query = scene_graph.get_query_output_port().Eval(
        scene_graph.GetMyContextFromRoot(root)
    )
    assert query.ComputePointPairPenetration() == []
    inspector = query.inspector()

    def is_robot(geometry_id):
        name = inspector.GetName(geometry_id)
        return name.startswith(("ur10::", "suction_gripper::"))

    robot_scene = [
        pair.distance
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(0.5)
        if is_robot(pair.id_A) != is_robot(pair.id_B)
    ]
    assert robot_scene and min(robot_scene) > 0.02
    # The documented hover point, at the TCP, tool pointing down.
    kinematics = ArmKinematics(plant, p_TE=TCP_OFFSET)
    X_WE = kinematics.transform(q)
    assert np.allclose(X_WE.translation(), NOMINAL_TCP_POSITIONS[scene], atol=1e-3)
    assert X_WE.rotation().matrix()[2, 2] == pytest.approx(-1.0, abs=1e-3)


def test_unknown_scene_is_rejected():
    with pytest.raises(ValueError, match="unknown warehouse scene"):
        scene_file("kitchen")


def test_conveyor_config_defaults_match_the_scene_belt():
    plant, _, diagram, _ = _build("conveyor")
    context = plant.GetMyContextFromRoot(diagram.CreateDefaultContext())
    X_WB = plant.EvalBodyPoseInWorld(context, plant.GetBodyByName("conveyor"))
    config = ConveyorConfig()
    # The belt's link frame is the centre of its top surface, x downstream.
    centre = np.asarray(config.start) + 0.5 * config.length * np.asarray(
        config.direction
    )
    assert np.allclose(X_WB.translation(), centre, atol=1e-12)
    assert np.allclose(X_WB.rotation().col(0), config.direction, atol=1e-12)
