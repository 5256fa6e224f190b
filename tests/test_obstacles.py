"""Obstacles of real shapes, and moving ones: scenario, SceneGraph geometry,
the observer's clearances, and the obstacle-aware law in the diagram."""

import numpy as np
import pytest
from helpers import kinematic_scenario, observer_diagram
from pydrake.math import RollPitchYaw

from hjb_drake.apps.episode.preflight import run_preflight
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import (
    StartConfig,
    load_scenario,
    validate_scenario,
)
from hjb_drake.control.baselines.configs import (
    DrakeDiffIkCollisionConfig,
    DrakeDiffIkConfig,
    RrtKdlConfig,
)
from hjb_drake.control.configs import HjbAvoidConfig, HjbConfig
from hjb_drake.geometry import obstacles as obstacle_geometry
from hjb_drake.loading import ScenarioError
from hjb_drake.model.arm import make_kinematics_plant
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.sim.configs import BoxObstacle, CylinderObstacle, SphereObstacle

Q0 = np.array([0.1, -1.2, 1.4, -1.7, -1.5, 0.3])

SCENARIO_YAML = """
shapes:
  name: shapes
  start: {joint_positions: [0.1, -1.2, 1.4, -1.7, -1.5, 0.3]}
  target: !FixedTarget
    pose: {position: [-0.5, 0.5, 0.2], rpy_deg: [180, 0, 0]}
  obstacles:
  - {name: ball, center: [0.3, 0.0, 0.5], radius: 0.05, velocity: [0.0, 0.1, 0.0]}
  - !BoxObstacle {name: crate, center: [0.5, 0.2, 0.1], size: [0.2, 0.1, 0.3],
                  rpy_deg: [0, 0, 30]}
  - !CylinderObstacle {name: post, center: [0.4, -0.3, 0.3], radius: 0.04,
                       length: 0.6}
"""


def test_scenario_holds_spheres_boxes_cylinders_and_velocities(tmp_path):
    path = tmp_path / "shapes.yaml"
    path.write_text(SCENARIO_YAML)
    scenario = load_scenario(path, "shapes")
    ball, crate, post = scenario.obstacles
    assert isinstance(ball, SphereObstacle) and ball.velocity == [0.0, 0.1, 0.0]
    assert isinstance(crate, BoxObstacle) and crate.size == [0.2, 0.1, 0.3]
    assert isinstance(post, CylinderObstacle) and post.length == 0.6
    assert obstacle_geometry.center(ball, 2.0) == pytest.approx([0.3, 0.2, 0.5])


@pytest.mark.parametrize(
    "entry, message",
    [
        (
            "!BoxObstacle {center: [0, 0, 0], sizes: [1, 1, 1]}",
            r"obstacles\[0\]\.sizes",
        ),
        ("!BoxObstacle {center: [0, 0, 0], size: [1, 0, 1]}", r"obstacles\[0\]\.size"),
        ("!Cone {center: [0, 0, 0]}", r"obstacles\[0\]: unknown type !Cone"),
        ("!CylinderObstacle {length: -1}", r"obstacles\[0\]\.length"),
        ("{center: [0, 0, 0], velocity: [1, 2]}", r"obstacles\[0\]\.velocity"),
    ],
)
def test_a_bad_obstacle_names_its_file_and_field(tmp_path, entry, message):
    path = tmp_path / "bad.yaml"
    text = SCENARIO_YAML.split("  obstacles:")[0] + f"  obstacles:\n  - {entry}\n"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=message) as info:
        load_scenario(path, "shapes")
    assert "bad.yaml" in str(info.value)


def test_baselines_written_for_spheres_refuse_other_shapes(scenarios_file):
    scenario = kinematic_scenario(scenarios_file, "regulation_obstacle")
    scenario.controller = RrtKdlConfig()
    validate_scenario(scenario)
    scenario.obstacles = [BoxObstacle(center=[0.2, 0.2, 0.2])]
    with pytest.raises(ScenarioError, match=r"obstacles\[0\]: a !BoxObstacle"):
        validate_scenario(scenario)
    scenario.obstacles = [SphereObstacle(velocity=[0.1, 0.0, 0.0])]
    with pytest.raises(ScenarioError, match="a moving !SphereObstacle"):
        validate_scenario(scenario)
    # The controllers that take any obstacle say so on their config.
    for config in (
        HjbConfig(),
        DrakeDiffIkConfig(),
        DrakeDiffIkCollisionConfig(),
    ):
        scenario.controller = config
        validate_scenario(scenario)


def _observer(obstacles):
    """The shared observer diagram with the arm at Q0."""
    diagram, plant, observer, kinematics = observer_diagram(obstacles)
    context = diagram.CreateDefaultContext()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), Q0)
    return diagram, context, observer, kinematics.transform(Q0)


def _facing_the_flange(X_WE, gap, make):
    """An obstacle on the flange's z axis whose near face is `gap` beyond
    the flange, oriented with the tool frame."""
    rpy = np.degrees(RollPitchYaw(X_WE.rotation()).vector()).tolist()
    return make(
        rpy, lambda depth: X_WE.translation() + X_WE.rotation().col(2) * (gap + depth)
    )


@pytest.mark.parametrize("gap", [0.2, 0.05])
def test_observer_measures_boxes_and_cylinders_with_scene_graph(gap):
    X_WE = ArmKinematics(make_kinematics_plant()).transform(Q0)
    box = _facing_the_flange(
        X_WE,
        gap,
        lambda rpy, at: BoxObstacle(
            center=at(0.05).tolist(), size=[0.3, 0.3, 0.1], rpy_deg=rpy
        ),
    )
    cylinder = _facing_the_flange(
        X_WE,
        gap,
        lambda rpy, at: CylinderObstacle(
            center=at(0.1).tolist(), radius=0.2, length=0.2, rpy_deg=rpy
        ),
    )
    for obstacle in (box, cylinder):
        _diagram, context, observer, _ = _observer([obstacle])
        observer_context = observer.GetMyContextFromRoot(context)
        ee = observer.GetOutputPort("end_effector_clearance").Eval(observer_context)
        arm = observer.GetOutputPort("arm_clearance").Eval(observer_context)[0]
        assert ee[0] == pytest.approx(gap, abs=1e-9)
        # The wrist's last collision cylinder ends at the flange, its end
        # face parallel to the obstacle's near face: the same gap.
        assert arm == pytest.approx(gap, abs=1e-4)


def test_a_box_around_the_wrist_is_a_collision():
    X_WE = ArmKinematics(make_kinematics_plant()).transform(Q0)
    box = BoxObstacle(center=X_WE.translation().tolist(), size=[0.3, 0.3, 0.3])
    _diagram, context, observer, _ = _observer([box])
    arm = observer.GetOutputPort("arm_clearance").Eval(
        observer.GetMyContextFromRoot(context)
    )[0]
    assert arm < -0.05


def test_a_moving_obstacle_moves_in_scene_graph():
    X_WE = ArmKinematics(make_kinematics_plant()).transform(Q0)
    z = X_WE.rotation().col(2)
    # 0.5 m beyond the flange at t = 0, coming at 0.2 m/s along -z.
    ball = SphereObstacle(
        center=(X_WE.translation() + 0.6 * z).tolist(),
        radius=0.1,
        velocity=(-0.2 * z).tolist(),
    )
    _diagram, context, observer, _ = _observer([ball])
    for t, expected in [(0.0, 0.5), (1.0, 0.3), (2.0, 0.1)]:
        context.SetTime(t)
        observer_context = observer.GetMyContextFromRoot(context)
        ee = observer.GetOutputPort("end_effector_clearance").Eval(observer_context)
        arm = observer.GetOutputPort("arm_clearance").Eval(observer_context)[0]
        assert ee[0] == pytest.approx(expected, abs=1e-9)
        assert 0.0 < arm <= ee[0] + 1e-9
        assert arm == pytest.approx(expected, abs=2e-3)


def test_hjb_avoid_goes_around_a_box_on_its_way(scenarios_file):
    """The paper's obstacle start with a goal clear of the obstacle, and a
    7 cm box where the sphere was: the paper's law drives the arm 3.5 cm
    into the box; hjb_avoid goes round it (SceneGraph's whole-arm clearance
    stays above 1 cm) and converges. (The paper's start pose touches the
    obstacle, the box's corner by 0.6 cm, so clearance counts from 0.3 s.)"""
    scenario = kinematic_scenario(scenarios_file, "regulation_obstacle_clear_goal")
    sphere = scenario.obstacles[0]
    scenario.obstacles = [
        BoxObstacle(name="crate", center=list(sphere.center), size=[0.07, 0.07, 0.07])
    ]
    preflight = run_preflight(scenario)
    scenario.controller = HjbConfig()
    paper = run_scenario(scenario, preflight=preflight)
    scenario.controller = HjbAvoidConfig()
    avoid = run_scenario(scenario, preflight=preflight)
    later = avoid.times >= 0.3
    assert np.min(paper.clearance[paper.times >= 0.3]) < -0.02
    assert np.min(avoid.clearance[later]) > 0.01
    assert avoid.converged and avoid.final_sign_flips == 0


def test_hjb_avoid_lets_a_moving_obstacle_pass(scenarios_file):
    """The arm holds the ``regulation`` goal; a 5 cm sphere, a scenario
    obstacle moving at 1.5 m/s along +x, passes 3 cm below the flange at
    t = 1 s. SceneGraph moves it; the paper's law (its C_o follows the
    centre but never steers) is hit, hjb_avoid keeps clear."""
    base = kinematic_scenario(scenarios_file, "regulation")
    q_goal = run_preflight(base).target_ik.q
    velocity = np.array([1.5, 0.0, 0.0])
    c0 = np.array(base.target.pose.position) + [0.0, 0.0, -0.03] - velocity * 1.0
    scenario = kinematic_scenario(
        scenarios_file,
        "regulation",
        2.0,
        start=StartConfig(joint_positions=q_goal.tolist()),
        obstacles=[
            SphereObstacle(
                name="passing",
                center=c0.tolist(),
                radius=0.05,
                velocity=velocity.tolist(),
            )
        ],
    )
    scenario.controller = HjbConfig()
    paper = run_scenario(scenario)
    scenario.controller = HjbAvoidConfig()
    avoid = run_scenario(scenario)
    assert paper.min_clearance < 0.0
    assert avoid.min_clearance >= 0.01
