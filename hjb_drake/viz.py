"""Visualization: Meshcat (live, or an offline HTML replay) and Meldis."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydrake.geometry import (
    DrakeVisualizer,
    DrakeVisualizerParams,
    Meshcat,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    SceneGraph,
    Sphere,
)
from pydrake.lcm import DrakeLcm, DrakeLcmInterface
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder

TARGET_RGBA = Rgba(0.1, 0.7, 0.2, 0.8)
PATH_RGBA = Rgba(0.1, 0.3, 0.9, 1.0)


def meldis_lcm(meldis: bool | str | DrakeLcmInterface) -> DrakeLcmInterface | None:
    """The LCM a ``meldis`` argument names: None for False, Drake's default
    LCM (UDP multicast, what Meldis listens to) for True, ``DrakeLcm(url)``
    for a URL string (e.g. ``"memq://"`` for an in-process queue), or the
    LCM object itself."""
    if meldis is False or meldis is None:
        return None
    if meldis is True:
        return DrakeLcm()
    if isinstance(meldis, str):
        return DrakeLcm(meldis)
    return meldis


def add_visualization(
    builder: DiagramBuilder,
    scene_graph: SceneGraph,
    *,
    meshcat: Meshcat | None = None,
    meldis: bool | str | DrakeLcmInterface = False,
    publish_period: float = 1.0 / 32.0,
) -> None:
    """Adds a MeshcatVisualizer (when `meshcat` is given) and a DrakeVisualizer
    publishing the scene over LCM for Meldis (when `meldis` is true, an LCM
    URL or an LCM object; see `meldis_lcm`)."""
    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(
            builder,
            scene_graph,
            meshcat,
            MeshcatVisualizerParams(publish_period=publish_period),
        )
    lcm = meldis_lcm(meldis)
    if lcm is not None:
        DrakeVisualizer.AddToBuilder(
            builder,
            scene_graph,
            lcm=lcm,
            params=DrakeVisualizerParams(publish_period=publish_period),
        )


def draw_target(meshcat: Meshcat, target_positions: np.ndarray) -> None:
    """Draws the target: a sphere at a fixed target, or the path it follows."""
    target_positions = np.asarray(target_positions, dtype=float).reshape(-1, 3)
    if np.ptp(target_positions, axis=0).max() < 1e-9:
        meshcat.SetObject("hjb/target", Sphere(0.012), TARGET_RGBA)
        meshcat.SetTransform("hjb/target", RigidTransform(target_positions[0]))
    else:
        meshcat.SetLine("hjb/target_path", target_positions.T, 2.0, TARGET_RGBA)


def draw_end_effector_path(meshcat: Meshcat, positions: np.ndarray) -> None:
    """Draws the end effector's path as a line."""
    meshcat.SetLine(
        "hjb/end_effector_path", np.asarray(positions, float).T, 2.0, PATH_RGBA
    )


def write_html_replay(meshcat: Meshcat, path) -> Path:
    """Writes Meshcat's self-contained HTML (with the published recording),
    which opens in a browser with no server and no network."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(meshcat.StaticHtml())
    return path


def frame_camera(meshcat: Meshcat, points, *, offset=(0.9, -1.3, 0.8)) -> None:
    """Points Meshcat's camera at the middle of the arm's base and `points`
    (e.g. the end-effector path), from `offset` away."""
    points = np.vstack(
        [np.zeros((1, 3)), np.asarray(points, dtype=float).reshape(-1, 3)]
    )
    center = 0.5 * (points.min(axis=0) + points.max(axis=0))
    meshcat.SetCameraPose(center + np.asarray(offset, dtype=float), center)
