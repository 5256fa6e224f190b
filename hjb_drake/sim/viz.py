"""Visualization: Meshcat (live, or an offline HTML replay) and Meldis.

Everything drawn by this module lives under the Meshcat path ``hjb/``: the
target (``hjb/target``, its frame ``hjb/target_frame``, a circle's path
``hjb/target_path``), the end-effector path (``hjb/end_effector_path``) and
the obstacles' influence zones (``hjb/obstacle_influence/<i>_<name>``, each
an `InfluenceHalo`, moving with its obstacle; their shapes come from
`hjb_drake.apps.episode.drawing`). The arm and the obstacles themselves
come from SceneGraph through the MeshcatVisualizer.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.geometry import (
    Cylinder,
    DrakeVisualizer,
    DrakeVisualizerParams,
    Meshcat,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    SceneGraph,
    Shape,
    Sphere,
)
from pydrake.lcm import DrakeLcm, DrakeLcmInterface
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import DiagramBuilder, LeafSystem, OutputPort

from hjb_drake.output_files import write_atomically
from hjb_drake.systems.callbacks import weak_method

TARGET_RGBA = Rgba(0.1, 0.7, 0.2, 0.8)
INFLUENCE_RGBA = Rgba(0.9, 0.3, 0.1, 0.15)
PATH_RGBA = Rgba(0.1, 0.3, 0.9, 1.0)
# Length and radius of the target frame's axes, m.
TRIAD_LENGTH = 0.1
TRIAD_RADIUS = 0.004
# The live sliders: their names and ranges.
VALUE_SLIDER = "value ½eᵀQe + C_o (log10)"
CLEARANCE_SLIDER = "arm clearance (cm)"
VALUE_RANGE = (-8.0, 8.0)
CLEARANCE_RANGE_CM = (-10.0, 100.0)


# The URL schemes LCM has providers for (a URL of any other scheme makes a
# DrakeLcm that prints an error and publishes nothing).
LCM_PROVIDERS = ("udpm", "mpudpm", "memq", "file", "tcpq")


def check_lcm_url(url: str) -> str:
    """Returns `url` when it names an LCM provider; raises ValueError naming
    it otherwise."""
    scheme, separator, _ = str(url).partition("://")
    if not separator or scheme not in LCM_PROVIDERS:
        raise ValueError(
            f"meldis: {url!r} is no LCM URL (one of "
            f"{', '.join(p + '://' for p in LCM_PROVIDERS)}, e.g. "
            "udpm://239.255.76.67:7667 or memq://)"
        )
    return url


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
        return DrakeLcm(check_lcm_url(meldis))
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
    html = meshcat.StaticHtml()
    return write_atomically(path, lambda temporary: temporary.write_text(html))


def frame_camera(meshcat: Meshcat, points, *, offset=(0.9, -1.3, 0.8)) -> None:
    """Points Meshcat's camera at the middle of the arm's base and `points`
    (e.g. the end-effector path), from `offset` away."""
    points = np.vstack(
        [np.zeros((1, 3)), np.asarray(points, dtype=float).reshape(-1, 3)]
    )
    center = 0.5 * (points.min(axis=0) + points.max(axis=0))
    meshcat.SetCameraPose(center + np.asarray(offset, dtype=float), center)


def _triad(meshcat: Meshcat, path: str, opacity: float = 1.0) -> None:
    """Sets three cylinders at `path`: the x (red), y (green) and z (blue)
    axes of a frame, TRIAD_LENGTH long."""
    half = 0.5 * TRIAD_LENGTH
    axes = {
        "x": (RollPitchYaw(0.0, np.pi / 2, 0.0), [half, 0, 0], Rgba(1, 0, 0, opacity)),
        "y": (RollPitchYaw(-np.pi / 2, 0.0, 0.0), [0, half, 0], Rgba(0, 1, 0, opacity)),
        "z": (RollPitchYaw(0.0, 0.0, 0.0), [0, 0, half], Rgba(0, 0, 1, opacity)),
    }
    for name, (rpy, offset, rgba) in axes.items():
        meshcat.SetObject(f"{path}/{name}", Cylinder(TRIAD_RADIUS, TRIAD_LENGTH), rgba)
        meshcat.SetTransform(f"{path}/{name}", RigidTransform(rpy, offset))


def pose_transform(pose) -> RigidTransform:
    """The RigidTransform of a 7-vector pose [p ; q_wxyz]."""
    pose = np.asarray(pose, dtype=float)
    quaternion = pose[3:] / np.linalg.norm(pose[3:])
    return RigidTransform(Quaternion(quaternion), pose[:3])


def draw_target_frame(meshcat: Meshcat, pose, time_in_recording=None) -> None:
    """Draws (the first time) and places the target frame, a triad, at the
    7-vector `pose`; with `time_in_recording`, also into the recording."""
    if not meshcat.HasPath("hjb/target_frame/x"):
        _triad(meshcat, "hjb/target_frame")
    meshcat.SetTransform("hjb/target_frame", pose_transform(pose), time_in_recording)


class InfluenceHalo(NamedTuple):
    """A translucent shape drawn around an obstacle: where its cost is felt.

    Its pose at time t is ``R_WO`` at the obstacle's centre then
    (obstacles move by translation: ``hjb_drake.geometry.obstacles``)."""

    # Meshcat path, under ``hjb/obstacle_influence/``.
    path: str
    # The zone, in the obstacle's frame O.
    shape: Shape
    # R_WO, the obstacle frame's fixed orientation.
    rotation: RotationMatrix
    # Where the obstacle's centre is over time (a CenterMotion).
    motion: object

    def pose(self, t: float) -> RigidTransform:
        return RigidTransform(self.rotation, self.motion.center(t))

    @property
    def moves(self) -> bool:
        return bool(self.motion.moving)


class MeshcatOverlay(LeafSystem):
    """Draws, while a diagram runs, what SceneGraph does not show: the target
    frame (moving with the target, also into a Meshcat recording), the
    obstacles' influence zones (`InfluenceHalo`, moving with their
    obstacles), the end-effector trail so far, and the controller's value
    and the arm's clearance on two Meshcat sliders (shown, not read back).

    Input ports:
        desired_pose (7): the target pose [p ; q_wxyz].
        pose_error (6): the controller's e = X ⊖ X_r; the end effector's
            position is p_r + e[:3].
        value (1): the controller's value function.
        arm_clearance (1): the arm's minimum distance to the obstacles, m.

    Publishes every `publish_period` seconds; no outputs, no state of the
    diagram (the trail is the visualizer's own memory, reset on each
    initialization, like a MeshcatVisualizer's).
    """

    __slots__ = ()

    def __init__(
        self,
        meshcat: Meshcat,
        *,
        publish_period: float = 1.0 / 32.0,
        halos: Sequence[InfluenceHalo] = (),
    ):
        super().__init__()
        self._meshcat = meshcat
        self._halos = tuple(halos)
        self._desired_pose_port = self.DeclareVectorInputPort("desired_pose", 7)
        self._pose_error_port = self.DeclareVectorInputPort("pose_error", 6)
        self._value_port = self.DeclareVectorInputPort("value", 1)
        self._clearance_port = self.DeclareVectorInputPort("arm_clearance", 1)
        self._trail: list[np.ndarray] = []
        self.DeclareInitializationPublishEvent(weak_method(self._initialize))
        self.DeclarePeriodicPublishEvent(
            publish_period, 0.0, weak_method(self._publish)
        )

    def _initialize(self, context) -> None:
        self._trail = []
        meshcat = self._meshcat
        meshcat.Delete("hjb/obstacle_influence")
        for halo in self._halos:
            meshcat.SetObject(halo.path, halo.shape, INFLUENCE_RGBA)
            meshcat.SetTransform(halo.path, halo.pose(context.get_time()))
        for name, (low, high), step in [
            (VALUE_SLIDER, VALUE_RANGE, 0.01),
            (CLEARANCE_SLIDER, CLEARANCE_RANGE_CM, 0.01),
        ]:
            if name not in meshcat.GetSliderNames():
                meshcat.AddSlider(name, low, high, step, low)

    def _publish(self, context) -> None:
        meshcat = self._meshcat
        time = context.get_time()
        X_r = self._desired_pose_port.Eval(context)
        draw_target_frame(meshcat, X_r, time_in_recording=time)
        for halo in self._halos:
            if halo.moves or time == 0.0:
                meshcat.SetTransform(halo.path, halo.pose(time), time)
        if time > 0.0:
            # (The controller's outputs hold nothing before its first update.)
            self._trail.append(X_r[:3] + self._pose_error_port.Eval(context)[:3])
        if len(self._trail) >= 2:
            meshcat.SetLine(
                "hjb/end_effector_path", np.array(self._trail).T, 2.0, PATH_RGBA
            )
        value = float(self._value_port.Eval(context)[0])
        if np.isfinite(value) and value > 0.0:
            meshcat.SetSliderValue(
                VALUE_SLIDER, float(np.clip(np.log10(value), *VALUE_RANGE))
            )
        clearance = 100.0 * float(self._clearance_port.Eval(context)[0])
        meshcat.SetSliderValue(
            CLEARANCE_SLIDER, float(np.clip(clearance, *CLEARANCE_RANGE_CM))
        )


def add_meshcat_overlay(
    builder: DiagramBuilder,
    meshcat: Meshcat,
    ports: dict[str, OutputPort],
    *,
    publish_period: float = 1.0 / 32.0,
    halos: Sequence[InfluenceHalo] = (),
) -> MeshcatOverlay:
    """Adds a `MeshcatOverlay` named ``meshcat_overlay`` fed from `ports`
    (by its input port names), drawing `halos` too."""
    overlay = builder.AddNamedSystem(
        "meshcat_overlay",
        MeshcatOverlay(meshcat, publish_period=publish_period, halos=halos),
    )
    for name, port in ports.items():
        builder.Connect(port, overlay.GetInputPort(name))
    return overlay
