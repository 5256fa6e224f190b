"""Writes what the examples keep of an episode: an offline Meshcat replay, a
PNG of the plots and the resolved scenario."""

from __future__ import annotations

from pathlib import Path

from pydrake.geometry import Meshcat

from hjb_drake.apps.episode.plots import end_effector_positions, plot_episode
from hjb_drake.apps.episode.run import EpisodeResult
from hjb_drake.apps.episode.scenario import dump_scenario
from hjb_drake.sim.viz import (
    draw_end_effector_path,
    draw_target,
    frame_camera,
    write_html_replay,
)


def write_episode_outputs(
    result: EpisodeResult,
    meshcat: Meshcat,
    output_dir,
    *,
    html_path=None,
    png_path=None,
) -> dict[str, Path]:
    """Draws the target and the end-effector path in `meshcat`, then writes
    ``<name>.html`` (the replay), ``<name>.png`` (the plots) and
    ``<name>.scenario.yaml`` (the scenario as run) into `output_dir`.

    Args:
        result: the episode; ``result.scenario.name`` names the files.
        meshcat: the Meshcat the episode was recorded in (see
            ``run_scenario``), so the replay holds the recording.
        output_dir: a folder, created when missing.
        html_path: where to write the replay instead of ``<name>.html``.
        png_path: where to write the plots instead of ``<name>.png``.

    Returns:
        The paths written, under the keys "html", "png" and "scenario".
    """
    output_dir = Path(output_dir)
    output_dir.mkdir(parents=True, exist_ok=True)
    name = result.scenario.name
    positions = end_effector_positions(result)
    draw_target(meshcat, result.desired_pose[:, :3])
    draw_end_effector_path(meshcat, positions)
    frame_camera(meshcat, positions)
    scenario_path = output_dir / f"{name}.scenario.yaml"
    scenario_path.write_text(dump_scenario(result.scenario))
    html_path = Path(html_path) if html_path else output_dir / f"{name}.html"
    png_path = Path(png_path) if png_path else output_dir / f"{name}.png"
    png_path.parent.mkdir(parents=True, exist_ok=True)
    return {
        "html": write_html_replay(meshcat, html_path),
        "png": plot_episode(result, png_path, positions=positions),
        "scenario": scenario_path,
    }
