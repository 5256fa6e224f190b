"""What Meshcat shows besides the arm: the target frame, the obstacles'
influence, the end-effector trail, the value and the clearance."""

import numpy as np
import pytest
from helpers import kinematic_scenario
from pydrake.geometry import Meshcat

from hjb_drake.apps.episode.diagram import build_diagram
from hjb_drake.apps.episode.drawing import draw_scenario, influence_radius
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.control.configs import HjbAvoidConfig, HjbConfig
from hjb_drake.sim.viz import CLEARANCE_SLIDER, VALUE_SLIDER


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


def test_influence_radius(scenarios_file):
    scenario = kinematic_scenario(scenarios_file, "regulation_obstacle")
    (obstacle,) = scenario.obstacles
    scenario.controller = HjbConfig()
    # The paper's C_o = w exp(-k d) falls to 1 % of w at ln(100)/k (9.2 cm).
    assert influence_radius(scenario, obstacle) == pytest.approx(np.log(100) / 50)
    scenario.controller = HjbAvoidConfig()
    # hjb_avoid: radius + the 1 cm margin + the 10 cm influence distance.
    assert influence_radius(scenario, obstacle) == pytest.approx(0.05 + 0.01 + 0.1)


def test_no_overlay_without_meshcat(scenarios_file):
    scenario = kinematic_scenario(scenarios_file, "regulation")
    assert not build_diagram(scenario).diagram.HasSubsystemNamed("meshcat_overlay")
