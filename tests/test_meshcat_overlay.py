"""What Meshcat shows besides the arm: the target frame, the obstacles'
influence, the end-effector trail, the value and the clearance."""

import msgpack
import numpy as np
import pytest
from helpers import kinematic_scenario
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator

from hjb_drake.apps.episode.diagram import build_diagram
from hjb_drake.apps.episode.drawing import (
    draw_scenario,
    influence_halos,
    influence_shape,
)
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.control.configs import HjbAvoidConfig, HjbConfig, HjbReachConfig
from hjb_drake.sim.configs import BoxObstacle, CylinderObstacle, SphereObstacle
from hjb_drake.sim.viz import CLEARANCE_SLIDER, VALUE_SLIDER, MeshcatOverlay


@pytest.fixture(scope="module")
def meshcat():
    return Meshcat()


def test_overlay_draws_while_running(scenarios_file, meshcat):
    meshcat.Delete()
    meshcat.DeleteAddedControls()
    scenario = kinematic_scenario(scenarios_file, "regulation_obstacle", 0.5)
    draw_scenario(meshcat, scenario)
    result = run_scenario(scenario, meshcat=meshcat)
    for path in [
        "hjb/target_frame/x",
        "hjb/target_frame/z",
        "hjb/obstacle_influence/0_sphere",
        "hjb/end_effector_path",
    ]:
        assert meshcat.HasPath(path), path
    assert {VALUE_SLIDER, CLEARANCE_SLIDER} <= set(meshcat.GetSliderNames())
    clearance_cm = meshcat.GetSliderValue(CLEARANCE_SLIDER)
    assert clearance_cm == pytest.approx(100 * result.clearance[-1], abs=1.0)
    value = meshcat.GetSliderValue(VALUE_SLIDER)
    assert value == pytest.approx(np.log10(result.value[-1]), abs=0.2)


def test_influence_shapes(scenarios_file):
    scenario = kinematic_scenario(scenarios_file, "regulation_obstacle")
    (sphere,) = scenario.obstacles
    box = BoxObstacle(center=[-0.3, 0.6, 0.5], size=[0.1, 0.2, 0.3])
    cylinder = CylinderObstacle(center=[-0.3, 0.6, 0.5], radius=0.04, length=0.3)
    scenario.controller = HjbConfig()
    # The paper's C_o = w exp(-k d) about the centre falls to 1 % of w at
    # ln(100)/k (9.2 cm), whatever the shape...
    assert influence_shape(scenario, sphere).radius() == pytest.approx(np.log(100) / 50)
    # ... and a zone inside the obstacle is not drawn (the box's half
    # diagonal is 18.7 cm).
    assert influence_shape(scenario, box) is None
    for controller in (HjbAvoidConfig(), HjbReachConfig()):
        scenario.controller = controller
        # The obstacle-aware laws: the shape grown by the 1 cm margin and
        # the 10 cm influence distance.
        grow = 0.01 + 0.1
        assert influence_shape(scenario, sphere).radius() == pytest.approx(0.05 + grow)
        zone = influence_shape(scenario, box)
        assert [zone.width(), zone.depth(), zone.height()] == pytest.approx(
            [0.1 + 2 * grow, 0.2 + 2 * grow, 0.3 + 2 * grow]
        )
        zone = influence_shape(scenario, cylinder)
        assert (zone.radius(), zone.length()) == pytest.approx(
            (0.04 + grow, 0.3 + 2 * grow)
        )


def test_a_moving_obstacles_zone_moves_with_it(scenarios_file, meshcat):
    meshcat.Delete()
    scenario = kinematic_scenario(scenarios_file, "regulation", 0.5)
    scenario.obstacles = [
        SphereObstacle(center=[-0.6, 0.2, 0.3], radius=0.05, velocity=[0, 0.2, 0]),
        BoxObstacle(name="crate", center=[-0.3, 0.7, 0.5], size=[0.1, 0.1, 0.1]),
    ]
    (moving, fixed) = influence_halos(scenario)
    assert moving.moves and not fixed.moves
    assert moving.pose(0.5).translation() == pytest.approx([-0.6, 0.3, 0.3])
    assert fixed.pose(0.5).translation() == pytest.approx([-0.3, 0.7, 0.5])
    # The overlay alone, run to t = 0.5 s (its last publish): the moving zone is where
    # its obstacle is then, the fixed one where it always was.
    overlay = MeshcatOverlay(meshcat, halos=[moving, fixed])
    context = overlay.CreateDefaultContext()
    overlay.GetInputPort("desired_pose").FixValue(context, [0, 0, 0, 1, 0, 0, 0])
    overlay.GetInputPort("pose_error").FixValue(context, np.zeros(6))
    overlay.GetInputPort("value").FixValue(context, [1.0])
    overlay.GetInputPort("arm_clearance").FixValue(context, [0.1])
    Simulator(overlay, context).AdvanceTo(0.5)
    for halo, expected in [(moving, [-0.6, 0.3, 0.3]), (fixed, [-0.3, 0.7, 0.5])]:
        packed = msgpack.unpackb(meshcat._GetPackedTransform(halo.path))
        assert packed["matrix"][12:15] == pytest.approx(expected, abs=1e-9)
    # And in a run, both are drawn.
    meshcat.Delete()
    run_scenario(scenario, meshcat=meshcat)
    assert meshcat.HasPath("hjb/obstacle_influence/0_obstacle")
    assert meshcat.HasPath("hjb/obstacle_influence/1_crate")


def test_no_overlay_without_meshcat(scenarios_file):
    scenario = kinematic_scenario(scenarios_file, "regulation")
    assert not build_diagram(scenario).diagram.HasSubsystemNamed("meshcat_overlay")
