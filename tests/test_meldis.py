"""Meldis: the diagram publishes the scene over LCM (an in-process memq://
LCM here, so nothing leaves the process)."""

import pytest
from drake import lcmt_viewer_draw, lcmt_viewer_load_robot
from helpers import kinematic_scenario
from pydrake.lcm import DrakeLcm

from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.sim.viz import meldis_lcm

CHANNELS = ["DRAKE_VIEWER_LOAD_ROBOT", "DRAKE_VIEWER_DRAW"]


def test_meldis_publishes_the_scene(scenarios_file):
    lcm = DrakeLcm("memq://")
    received = {channel: [] for channel in CHANNELS}
    for channel in CHANNELS:
        lcm.Subscribe(channel, received[channel].append)
    scenario = kinematic_scenario(scenarios_file, "regulation_obstacle", 0.25)
    run_scenario(scenario, meldis=lcm)
    lcm.HandleSubscriptions(0)

    assert received["DRAKE_VIEWER_LOAD_ROBOT"], "no scene loaded over LCM"
    load = lcmt_viewer_load_robot.decode(received["DRAKE_VIEWER_LOAD_ROBOT"][0])
    names = [link.name for link in load.link]
    assert any("ur10" in name for name in names), names
    # Drawn at the visualizer's 32 Hz over 0.25 s (and at initialization).
    draws = [lcmt_viewer_draw.decode(m) for m in received["DRAKE_VIEWER_DRAW"]]
    assert len(draws) >= 8
    assert draws[-1].timestamp > draws[0].timestamp
    assert draws[-1].position != draws[0].position, "the arm did not move"


@pytest.mark.parametrize("meldis", [False, None])
def test_meldis_off(meldis):
    assert meldis_lcm(meldis) is None


def test_meldis_url_and_object():
    assert meldis_lcm("memq://").get_lcm_url() == "memq://"
    lcm = DrakeLcm("memq://")
    assert meldis_lcm(lcm) is lcm
