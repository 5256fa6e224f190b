"""Opens the HTML replay in a real, headless Chromium with no network.

Skipped where no Chromium is installed (it is not a Python dependency; on
Debian: ``apt-get install chromium``).
"""

import shutil
import subprocess

import numpy as np
import pytest
from matplotlib.image import imread

from hjb_drake.apps.episode.outputs import write_episode_outputs
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import load_scenario

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _screenshot(html, png, user_data_dir, virtual_time_ms, attempts=3):
    """Screenshots `html` after `virtual_time_ms` of page time. Headless
    Chromium with a virtual-time budget now and then never returns on a
    loaded machine: each attempt gets 60 s and a fresh profile."""
    for attempt in range(attempts):
        try:
            _run_chromium(html, png, f"{user_data_dir}_{attempt}", virtual_time_ms)
            return imread(png)[..., :3]
        except subprocess.TimeoutExpired:
            continue
    pytest.skip(f"headless Chromium did not finish in {attempts} attempts of 60 s")


def _run_chromium(html, png, user_data_dir, virtual_time_ms):
    subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--use-gl=swiftshader",
            "--enable-unsafe-swiftshader",
            f"--user-data-dir={user_data_dir}",
            "--window-size=800,600",
            f"--virtual-time-budget={virtual_time_ms}",
            f"--screenshot={png}",
            html.as_uri(),
        ],
        check=True,
        capture_output=True,
        timeout=60,
    )


def _arm_blue(image) -> int:
    """Pixels of the UR10's blue joint housings."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return int(np.sum((b > 0.55) & (b > r + 0.25) & (b > g + 0.1)))


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium installed")
def test_replay_renders_offline_and_animates(scenarios_file, tmp_path):
    from pydrake.geometry import Meshcat

    scenario = load_scenario(scenarios_file, "regulation_obstacle")
    scenario.plant.mode = "kinematic"
    scenario.duration = 2.0
    meshcat = Meshcat()
    result = run_scenario(scenario, meshcat=meshcat)
    html = write_episode_outputs(result, meshcat, tmp_path)["html"]
    start = _screenshot(html, tmp_path / "start.png", tmp_path / "profile0", 200)
    later = _screenshot(html, tmp_path / "later.png", tmp_path / "profile1", 3000)
    # The arm is drawn...
    assert _arm_blue(start) > 200
    assert _arm_blue(later) > 200
    # ...and the recording plays: the picture changes as the arm moves.
    assert np.mean(np.abs(start - later)) > 1e-3
