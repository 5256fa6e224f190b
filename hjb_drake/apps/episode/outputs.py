"""Writes what the examples keep of an episode: an offline Meshcat replay, a
PNG of the plots and the resolved scenario."""

from __future__ import annotations

from pathlib import Path

from pydrake.geometry import Meshcat

from hjb_drake.apps.episode.plots import end_effector_positions, plot_episode
from hjb_drake.apps.episode.run import EpisodeResult
from hjb_drake.apps.episode.scenario import dump_scenario
from hjb_drake.output_files import plan_output_files, write_atomically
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
    ``<name>.scenario.yaml`` (the scenario as run) into `output_dir`, each
    whole or not at all (`hjb_drake.output_files`); the name is made a file
    name inside `output_dir` (``file_stem``).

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
    name = result.scenario.name
    positions = end_effector_positions(result)
    draw_target(meshcat, result.desired_pose[:, :3])
    draw_end_effector_path(meshcat, positions)
    frame_camera(meshcat, positions)
    paths = episode_output_files(output_dir, name, html_path, png_path)
    text = dump_scenario(result.scenario)
    write_atomically(paths["scenario"], lambda temporary: temporary.write_text(text))
    return {
        "html": write_html_replay(meshcat, paths["html"]),
        "png": plot_episode(result, paths["png"], positions=positions),
        "scenario": paths["scenario"],
    }


def episode_output_files(output_dir, name: str, html_path=None, png_path=None):
    """The files `write_episode_outputs` writes, checked and their folders
    created (``hjb_drake.output_files.plan_output_files``): call it before
    the run, so a path that cannot be written is found before anything is
    simulated. Raises ``OutputPathError`` naming it."""
    return plan_output_files(
        output_dir,
        name,
        {"html": ".html", "png": ".png", "scenario": ".scenario.yaml"},
        {"html": html_path, "png": png_path},
        flags={"png": "--plot"},
    )
