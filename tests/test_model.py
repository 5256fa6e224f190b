"""Tests of the UR10 model in hjb_drake/model/models/ur10.urdf.

The expected kinematics come from the published UR10 standard DH parameters,
recomputed here in numpy independently of the URDF.
"""

import types

import numpy as np
import pytest
from pydrake.geometry import (
    Box,
    Capsule,
    Convex,
    Cylinder,
    Ellipsoid,
    Mesh,
    Role,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from hjb_drake.resources import MODELS_DIR

MODELS = MODELS_DIR
URL = "package://hjb_drake_models/ur10.urdf"

# Published UR10 standard DH parameters.
DH_D = np.array([0.1273, 0.0, 0.0, 0.163941, 0.1157, 0.0922])
DH_A = np.array([0.0, -0.612, -0.5723, 0.0, 0.0, 0.0])
DH_ALPHA = np.array([np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0])

# Physical offsets of the UR10 tubes from the DH line, measured along the
# (parallel) J2/J3/J4 axes: upper arm at the shoulder offset, forearm at the
# shoulder offset minus the elbow offset.
SHOULDER_OFFSET = 0.220941
FOREARM_OFFSET = 0.220941 - 0.1719

JOINTS = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
]
LINKS = [
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
]
MASSES = {
    "shoulder_link": 7.1,
    "upper_arm_link": 12.7,
    "forearm_link": 4.27,
    "wrist_1_link": 2.0,
    "wrist_2_link": 2.0,
    "wrist_3_link": 0.365,
}
POSITION_LIMITS = [2 * np.pi, 2 * np.pi, np.pi, 2 * np.pi, 2 * np.pi, 2 * np.pi]
VELOCITY_LIMITS = np.deg2rad([120.0, 120.0, 180.0, 180.0, 180.0, 180.0])
EFFORT_LIMITS = [330.0, 330.0, 150.0, 54.0, 54.0, 54.0]


def dh_frames(q):
    """Returns [T_00, T_01, ..., T_06] (4x4) for T_{i-1,i} = Rz Tz Tx Rx."""
    frames = [np.eye(4)]
    for qi, d, a, alpha in zip(q, DH_D, DH_A, DH_ALPHA):
        ct, st = np.cos(qi), np.sin(qi)
        ca, sa = np.cos(alpha), np.sin(alpha)
        T = np.array(
            [
                [ct, -st * ca, st * sa, a * ct],
                [st, ct * ca, -ct * sa, a * st],
                [0.0, sa, ca, d],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
        frames.append(frames[-1] @ T)
    return frames


def _new_parser(plant):
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(MODELS / "package.xml"))
    return parser


@pytest.fixture(scope="module")
def arm():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    (model,) = _new_parser(plant).AddModels(url=URL)
    plant.WeldFrames(
        plant.world_frame(), plant.GetFrameByName("base", model), RigidTransform()
    )
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    return types.SimpleNamespace(
        plant=plant,
        scene_graph=scene_graph,
        model=model,
        diagram=diagram,
        context=context,
        plant_context=plant.GetMyContextFromRoot(context),
        sg_context=scene_graph.GetMyContextFromRoot(context),
    )


def _random_configs(plant, n, seed):
    """n configurations, in JOINTS order, uniformly within the joint limits."""
    rng = np.random.default_rng(seed)
    joints = [plant.GetJointByName(name) for name in JOINTS]
    lo = np.array([j.position_lower_limits()[0] for j in joints])
    hi = np.array([j.position_upper_limits()[0] for j in joints])
    return [rng.uniform(lo, hi) for _ in range(n)]


def _joint_positions(arm, q):
    """Sets q in joint order (independent of the plant's position ordering)."""
    plant = arm.plant
    for name, qi in zip(JOINTS, q):
        plant.GetJointByName(name).set_angle(arm.plant_context, qi)


# ---------------------------------------------------------------- structure


def test_urdf_has_no_world_joint():
    plant = MultibodyPlant(time_step=0.0)
    (model,) = _new_parser(plant).AddModels(url=URL)
    joints = [plant.get_joint(i) for i in plant.GetJointIndices(model)]
    assert sorted(j.name() for j in joints if j.type_name() == "revolute") == sorted(
        JOINTS
    )
    assert len(joints) == 7  # six revolute joints plus the tool0 weld
    for j in joints:
        assert j.parent_body().index() != plant.world_body().index()
    fixed = [j for j in joints if j.type_name() == "weld"]
    assert len(fixed) == 1 and fixed[0].child_body().name() == "tool0"


def test_sizes_and_frames(arm):
    plant = arm.plant
    assert plant.num_actuators() == 6
    assert plant.num_positions() == 6
    assert plant.num_velocities() == 6
    assert plant.HasFrameNamed("base", arm.model)
    assert plant.HasFrameNamed("tool0", arm.model)
    actuated = sorted(
        plant.get_joint_actuator(i).joint().name()
        for i in plant.GetJointActuatorIndices()
    )
    assert actuated == sorted(JOINTS)
    for name in JOINTS:
        assert plant.HasJointActuatorNamed(name + "_actuator", arm.model)
    for name in LINKS:
        assert plant.HasBodyNamed(name, arm.model)


def test_limits(arm):
    plant = arm.plant
    for i, name in enumerate(JOINTS):
        joint = plant.GetJointByName(name, arm.model)
        assert joint.type_name() == "revolute"
        np.testing.assert_allclose(joint.position_lower_limits(), [-POSITION_LIMITS[i]])
        np.testing.assert_allclose(joint.position_upper_limits(), [POSITION_LIMITS[i]])
        np.testing.assert_allclose(
            joint.velocity_lower_limits(), [-VELOCITY_LIMITS[i]], rtol=1e-12
        )
        np.testing.assert_allclose(
            joint.velocity_upper_limits(), [VELOCITY_LIMITS[i]], rtol=1e-12
        )
        np.testing.assert_allclose(joint.revolute_axis(), [0.0, 0.0, 1.0])
        actuator = plant.GetJointActuatorByName(name + "_actuator", arm.model)
        assert actuator.joint().name() == name
        assert actuator.effort_limit() == pytest.approx(EFFORT_LIMITS[i])


def test_masses_and_inertias(arm):
    plant = arm.plant
    for name, mass in MASSES.items():
        assert plant.GetBodyByName(name).default_mass() == pytest.approx(mass)
    assert plant.GetBodyByName("base").default_mass() == pytest.approx(4.0)
    assert plant.GetBodyByName("tool0").default_mass() == 0.0
    for name in ["base"] + LINKS:
        M = plant.GetBodyByName(name).default_spatial_inertia()
        assert M.IsPhysicallyValid()
        moments = np.sort(M.CalcRotationalInertia().CalcPrincipalMomentsOfInertia())
        assert moments[0] > 0.0
        assert moments[0] + moments[1] >= moments[2]


# --------------------------------------------------------------- kinematics


def test_forward_kinematics_matches_dh(arm):
    plant = arm.plant
    base = plant.GetFrameByName("base")
    tool0 = plant.GetFrameByName("tool0")
    configs = [np.zeros(6)] + _random_configs(plant, 50, seed=1234)
    for q in configs:
        _joint_positions(arm, q)
        X = plant.CalcRelativeTransform(arm.plant_context, base, tool0)
        T = dh_frames(q)[-1]
        np.testing.assert_allclose(X.rotation().matrix(), T[:3, :3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(X.translation(), T[:3, 3], rtol=0, atol=1e-12)


def test_zero_pose_is_the_ur10_home_flange_pose(arm):
    # Well-known UR10 flange position with all joints at zero.
    _joint_positions(arm, np.zeros(6))
    X = arm.plant.CalcRelativeTransform(
        arm.plant_context,
        arm.plant.GetFrameByName("base"),
        arm.plant.GetFrameByName("tool0"),
    )
    np.testing.assert_allclose(
        X.translation(), [-1.1843, -0.256141, 0.0116], rtol=0, atol=1e-12
    )


def test_link_frames_sit_on_dh_joint_axes(arm):
    """Link i's frame has DH frame i-1's origin and z axis (joint i's axis)."""
    plant = arm.plant
    base = plant.GetFrameByName("base")
    for q in [np.zeros(6)] + _random_configs(plant, 5, seed=7):
        _joint_positions(arm, q)
        T = dh_frames(q)
        for i, name in enumerate(LINKS):
            X = plant.CalcRelativeTransform(
                arm.plant_context, base, plant.GetFrameByName(name)
            )
            np.testing.assert_allclose(X.translation(), T[i][:3, 3], atol=1e-12)
            np.testing.assert_allclose(
                X.rotation().matrix()[:, 2], T[i][:3, 2], atol=1e-12
            )


# ------------------------------------------------------------------ geometry


def _collision_ids(arm, body_name):
    body = arm.plant.GetBodyByName(body_name)
    return set(arm.plant.GetCollisionGeometriesForBody(body))


def test_every_link_has_collision_geometry(arm):
    for name in ["base"] + LINKS:
        assert len(_collision_ids(arm, name)) >= 1, name


def test_geometry_is_only_primitives(arm):
    inspector = arm.scene_graph.model_inspector()
    plant = arm.plant
    n = 0
    for index in plant.GetBodyIndices(arm.model):
        frame_id = plant.GetBodyFrameIdOrThrow(index)
        for role in (Role.kProximity, Role.kIllustration, Role.kPerception):
            for gid in inspector.GetGeometries(frame_id, role):
                shape = inspector.GetShape(gid)
                assert not isinstance(shape, (Mesh, Convex)), inspector.GetName(gid)
                assert isinstance(shape, (Sphere, Box, Cylinder, Capsule, Ellipsoid))
                n += 1
    assert n > 0


def _centreline(q):
    """Points (in base) on the physical UR10 centre line, base to flange.

    Returns a list of (point, allowed body names, strict) where "strict" marks
    points on the axis of a link's main body (tube or joint housing), which
    must lie well inside that link's own collision geometry.  The remaining
    points (junctions between bodies) must be covered by any arm geometry.
    """
    T = dh_frames(q)
    o = [Ti[:3, 3] for Ti in T]
    z = [Ti[:3, 2] for Ti in T]
    s, e = SHOULDER_OFFSET, FOREARM_OFFSET
    pts = []

    def seg(p0, p1, bodies, strict, n=12):
        for t in np.linspace(0.0, 1.0, n):
            pts.append(((1 - t) * p0 + t * p1, bodies, strict))

    # Base and shoulder along J1 (vertical), then along J2 out to the arm.
    seg(o[0] + 0.022 * z[0], o[0] + 0.028 * z[0], {"base"}, True, 3)
    seg(o[0] + 0.075 * z[0], o[1] + 0.05 * z[0], {"shoulder_link"}, True, 6)
    seg(o[1] - 0.05 * z[1], o[1] + 0.13 * z[1], {"shoulder_link"}, True, 8)
    seg(o[1], o[1] + s * z[1], {"shoulder_link", "upper_arm_link"}, False)
    # Upper arm tube: parallel to the DH line o1 -> o2, offset s along J2.
    seg(o[1] + s * z[1], o[2] + s * z[2], {"upper_arm_link"}, True, 20)
    # Elbow: along J3 from the upper arm back in to the forearm.
    seg(o[2] + s * z[2], o[2] + e * z[2], {"upper_arm_link", "forearm_link"}, False)
    # Forearm tube: parallel to o2 -> o3, offset e along J3.
    # (its far end face is inside the wrist 1 housing, a different link).
    back = 0.03 * (o[2] - o[3]) / np.linalg.norm(o[2] - o[3])
    seg(o[2] + e * z[2], o[3] + e * z[3] + back, {"forearm_link"}, True, 20)
    # Wrist 1 housing along J4, wrist 2 along J5, wrist 3 along J6.
    seg(o[3] + e * z[3], o[3] + 0.09 * z[3], {"wrist_1_link"}, True, 5)
    seg(o[3] + e * z[3], o[4], {"wrist_1_link", "wrist_2_link"}, False)
    seg(o[4], o[4] + 0.05 * z[4], {"wrist_2_link"}, True, 5)
    seg(o[4], o[5], {"wrist_2_link", "wrist_3_link"}, False)
    seg(o[5], o[5] + 0.07 * z[5], {"wrist_3_link"}, True, 5)
    seg(o[5], o[6] - 0.002 * z[5], {"wrist_3_link"}, False)
    return pts


def test_collision_geometry_covers_the_physical_links(arm):
    plant = arm.plant
    ids = {name: _collision_ids(arm, name) for name in ["base"] + LINKS}
    all_ids = set().union(*ids.values())
    query_port = arm.scene_graph.get_query_output_port()
    home = np.array([0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0, 0.0])
    configs = [np.zeros(6), home] + _random_configs(plant, 5, seed=99)
    for q in configs:
        _joint_positions(arm, q)
        query = query_port.Eval(arm.sg_context)
        for p, bodies, strict in _centreline(q):
            phi = {
                r.id_G: r.distance
                for r in query.ComputeSignedDistanceToPoint(p, threshold=0.1)
            }
            assert all_ids & set(phi)
            own = [phi[g] for b in bodies for g in ids[b] if g in phi]
            if strict:
                # Well inside (>= 2 cm) the expected link's own geometry.
                assert own and min(own) <= -0.02, (q, p, bodies, own)
            else:
                # Covered by the arm (junctions may be touching faces).
                best = min(phi[g] for g in all_ids if g in phi)
                assert best <= 1e-9, (q, p, bodies, best)


def test_tubes_are_not_oversized(arm):
    """Points 10 cm / 8 cm off the upper-arm / forearm tube axes (normal to
    both tube and joint axis) are outside that link's geometry."""
    plant = arm.plant
    query_port = arm.scene_graph.get_query_output_port()
    cases = [
        ("upper_arm_link", 1, SHOULDER_OFFSET, 0.10),
        ("forearm_link", 2, FOREARM_OFFSET, 0.08),
    ]
    for q in [np.zeros(6)] + _random_configs(plant, 5, seed=5):
        _joint_positions(arm, q)
        query = query_port.Eval(arm.sg_context)
        T = dh_frames(q)
        for name, i, offset, off_axis in cases:
            ids = _collision_ids(arm, name)
            mid = 0.5 * (T[i][:3, 3] + T[i + 1][:3, 3]) + offset * T[i][:3, 2]
            # y_{i+1} is normal to the tube (x_{i+1}) and to the joint axis.
            normal = T[i + 1][:3, 1]
            for sign in (1.0, -1.0):
                p = mid + sign * off_axis * normal
                phi = [
                    r.distance
                    for r in query.ComputeSignedDistanceToPoint(p)
                    if r.id_G in ids
                ]
                assert min(phi) > 0.01, (name, q, min(phi))
            # Sanity: the tube axis itself is inside.
            phi_mid = [
                r.distance
                for r in query.ComputeSignedDistanceToPoint(mid)
                if r.id_G in ids
            ]
            assert min(phi_mid) < -0.04


def test_centres_of_mass_inside_own_geometry(arm):
    plant = arm.plant
    query_port = arm.scene_graph.get_query_output_port()
    for q in [np.zeros(6)] + _random_configs(plant, 3, seed=3):
        _joint_positions(arm, q)
        query = query_port.Eval(arm.sg_context)
        for name in ["base"] + LINKS:
            body = plant.GetBodyByName(name)
            X_WB = plant.EvalBodyPoseInWorld(arm.plant_context, body)
            p_com = X_WB.multiply(body.default_com())
            ids = _collision_ids(arm, name)
            phi = [
                r.distance
                for r in query.ComputeSignedDistanceToPoint(p_com)
                if r.id_G in ids
            ]
            assert min(phi) < 0.0, name


def test_no_self_penetration_at_nominal_poses(arm):
    query_port = arm.scene_graph.get_query_output_port()
    inspector = arm.scene_graph.model_inspector()
    home = np.array([0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0, 0.0])
    ready = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])
    for q in [np.zeros(6), home, ready]:
        _joint_positions(arm, q)
        query = query_port.Eval(arm.sg_context)
        pairs = query.ComputePointPairPenetration()
        names = [(inspector.GetName(p.id_A), inspector.GetName(p.id_B)) for p in pairs]
        assert not names, (q, names)
        # Whole-arm distance queries work on every (unfiltered) pair.
        assert len(query.ComputeSignedDistancePairwiseClosestPoints()) > 0
