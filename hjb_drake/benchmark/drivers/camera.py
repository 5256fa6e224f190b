"""The rendered warehouse camera against the truth: Drake's RgbdSensor
(RenderEngineVtk, headless) and the OpenCV colour + depth detector
(``hjb_drake.apps.warehouse.item_detector``), measured frame by frame and
in whole pick-and-place runs, beside the pose-noise camera.

    hjb-drake benchmark camera --output-dir docs/results

(``python benchmarks/camera.py`` runs the same.) Writes ``camera.md``,
``camera.png`` and ``camera_frames.png`` (what the camera saw in a
``table_pick`` run) under ``outputs/camera`` unless told where; the
committed page is ``docs/results``. Sections:

- distance: items at random places on the table (a placement sampler of
  its own, not the scenarios'), the camera moved along its line of sight;
  detection rate, position and orientation error;
- occlusion: the arm's cup hovering over each item at a height;
- belt: an item riding the conveyor through the view (a render has no
  motion blur: the belt's speed enters through the frame's latency, which
  the filter takes out: the picking runs' estimate error says how well);
- faults: the camera mounted off the pose the scenario states, and the
  scene lit otherwise (dim, warm, from the side);
- cost: wall time of a render (colour + depth) and of a detection;
- picking: ``table_pick`` and ``conveyor_pick`` at 0.2 to 0.6 m/s, with the
  rendered camera and with the pose-noise camera;
- the pose-noise camera's defaults, from the measured errors.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hjb_drake.benchmark.options import invocation
from hjb_drake.output_files import OUTPUTS, write_atomically, write_text_atomically
from hjb_drake.resources import WAREHOUSE_SCENARIOS
from hjb_drake.versions import provenance_line

# The camera's distance to the point it looks at, m, besides the table's
# packaged camera's (``packaged_distance``: 1.38 m).
OTHER_DISTANCES = (0.8, 1.1, 1.8, 2.4)
# The cup's height over the item's top face while hovering, m.
HOVER_HEIGHTS = (0.0, 0.02, 0.05, 0.10, 0.20, 0.30)
# Mount errors: about the camera body's x axis (its image tilts up or
# down), deg; and along W z and W x, m.
TILTS_DEG = (0.25, 0.5, 1.0, 2.0, 4.0)
SHIFTS = (("z", 0.005), ("z", 0.01), ("z", 0.02), ("x", 0.01), ("x", 0.02))
# Belt speeds of the picking runs, m/s.
SPEEDS = (0.2, 0.4, 0.6)
CAMERAS = ("rendered", "pose_noise")
# Where the sampler puts items: on the table top, clear of the clutter box
# and the cylinder (centres below), 12 cm apart at least.
SAMPLE_REGION = ((-1.02, -0.52), (-0.12, 0.42))
CLUTTER_CENTERS = ((-0.62, 0.12), (-0.90, 0.30))
ITEM_TOP = 0.05
# A measurement this far from the target (m) is of another object.
WRONG_ITEM = 0.10


def _table_scenario(items=None):
    from hjb_drake.apps.warehouse.config import TableItem
    from hjb_drake.apps.warehouse.scenario import load_warehouse_scenario

    scenario = load_warehouse_scenario(WAREHOUSE_SCENARIOS, "table_pick")
    if items is not None:
        scenario.table.items = [
            TableItem(f"item_{i}", [float(x), float(y), ITEM_TOP])
            for i, (x, y) in enumerate(items)
        ]
    return scenario


def _sensor(scene: str, distance: float | None = None, lights=None):
    """The scene's camera, moved to `distance` along its line of sight,
    lit by `lights` (a list of LightParameter; None: the renderer's)."""
    from pydrake.common.schema import Transform
    from pydrake.geometry import RenderEngineVtkParams

    from hjb_drake.apps.warehouse.rendered_camera import look_at, scene_sensor_config
    from hjb_drake.apps.warehouse.scene import CAMERA_VIEWS

    sensor = scene_sensor_config(scene)
    eye, target = (np.asarray(p, float) for p in CAMERA_VIEWS[scene])
    if distance is not None:
        ray = (eye - target) / np.linalg.norm(eye - target)
        sensor.X_PB = Transform(look_at(target + distance * ray, target))
    if lights is not None:
        sensor.renderer_class = RenderEngineVtkParams(lights=lights)
    return sensor


def sample_layouts(count: int, per_layout: int, seed: int) -> list[np.ndarray]:
    """`count` placements of `per_layout` items (x, y), uniform in
    ``SAMPLE_REGION`` by rejection: 12 cm from each other, 15 cm from the
    clutter's centres."""
    rng = np.random.default_rng(seed)
    (x0, x1), (y0, y1) = SAMPLE_REGION
    layouts = []
    while len(layouts) < count:
        points: list[np.ndarray] = []
        for _ in range(2000):
            p = rng.uniform([x0, y0], [x1, y1])
            if all(np.linalg.norm(p - c) >= 0.15 for c in CLUTTER_CENTERS) and all(
                np.linalg.norm(p - q) >= 0.12 for q in points
            ):
                points.append(p)
                if len(points) == per_layout:
                    layouts.append(np.array(points))
                    break
    return layouts


@dataclass
class Measured:
    """One target's outcome in one frame."""

    status: int
    position_error: float  # m (nan when not measured)
    angle_error: float  # deg (nan when not measured)


def _measure(view, index: int, truth) -> Measured:
    from hjb_drake.apps.warehouse.camera_views import measurement_errors

    frame = view.frame(index)
    if frame.pose is None:
        return Measured(frame.status, math.nan, math.nan)
    position, angle = measurement_errors(frame.pose, truth, view.grasp_quaternion_wxyz)
    return Measured(frame.status, position, angle)


def _view(scenario, sensor=None, mount_rpy=None, mount_shift=None):
    from hjb_drake.apps.warehouse.camera_views import CameraView

    if sensor is not None:
        scenario.rendered_camera.sensor = sensor
    if mount_rpy is not None:
        scenario.rendered_camera.mount_error_rpy_deg = list(mount_rpy)
    if mount_shift is not None:
        scenario.rendered_camera.mount_error_translation = list(mount_shift)
    return CameraView(scenario)


def _table_frames(layouts, **view_options) -> list[Measured]:
    """Every item of every layout, each the target of one frame."""
    out = []
    for layout in layouts:
        view = _view(_table_scenario(layout), **view_options)
        for i, item in enumerate(view.scenario.table.items):
            out.append(_measure(view, i, item.position))
    return out


def packaged_distance() -> float:
    """The table camera's distance to the point it looks at, m."""
    from hjb_drake.apps.warehouse.scene import CAMERA_VIEWS

    eye, target = CAMERA_VIEWS["table"]
    return float(np.linalg.norm(np.subtract(eye, target)))


def distances() -> list[float]:
    return sorted([*OTHER_DISTANCES, packaged_distance()])


def run_distance(layouts) -> dict:
    """Per distance: every item of every layout measured."""
    out = {}
    for d in distances():
        sensor = None if d == packaged_distance() else _sensor("table", d)
        out[d] = _table_frames(layouts, sensor=sensor)
    return out


def run_occlusion() -> dict:
    """Per hover height: (visible fraction, Measured) for each packaged
    table item."""
    from hjb_drake.apps.warehouse.diagram import start_positions
    from hjb_drake.apps.warehouse.item_geometry import FIRST_ITEM_LABEL

    view = _view(_table_scenario())
    items = view.scenario.table.items
    full = [
        int(np.count_nonzero(view.frame(i).label == FIRST_ITEM_LABEL + i))
        for i in range(len(items))
    ]
    out = {h: [] for h in HOVER_HEIGHTS}
    for i, item in enumerate(items):
        for h in HOVER_HEIGHTS:
            view.hover(item.position, h)
            frame = view.frame(i)
            fraction = frame.visible_fraction(i, full[i])
            out[h].append((fraction, _measure(view, i, item.position)))
    view.pose_arm(start_positions(view.scenario))
    return out


def run_belt() -> list[tuple[float, float, Measured]]:
    """Item 0 riding the belt at the packaged speed: (time, distance along
    the belt, Measured) every 0.25 s from its arrival until past the end."""
    from hjb_drake.apps.warehouse.scenario import load_warehouse_scenario

    scenario = load_warehouse_scenario(WAREHOUSE_SCENARIOS, "conveyor_pick")
    view = _view(scenario)
    belt = view.warehouse.source.belt
    out = []
    for t in np.arange(0.0, 12.01, 0.25):
        view.set_time(t)
        s = belt.arc_length(0, t)
        out.append((float(t), float(s), _measure(view, 0, belt.grasp_point(0, s))))
    return out


def _lights():
    from pydrake.geometry import LightParameter, Rgba

    def light(color=(1.0, 1.0, 1.0), intensity=1.0, frame="camera", direction=None):
        parameter = LightParameter()
        parameter.color = Rgba(*color, 1.0)
        parameter.intensity = intensity
        parameter.frame = frame
        if direction is not None:
            parameter.direction = np.asarray(direction, float)
        return parameter

    return {
        "dim (one headlight at 0.3)": [light(intensity=0.3)],
        "very dim (0.12)": [light(intensity=0.12)],
        "warm (1.0, 0.75, 0.45)": [light(color=(1.0, 0.75, 0.45))],
        "from the side (world +y, low)": [
            light(frame="world", direction=[0.2, -1.0, -0.35])
        ],
        "bright (1.8)": [light(intensity=1.8)],
    }


def run_faults(layouts) -> dict:
    faults = {}
    for tilt in TILTS_DEG:
        faults[f"tilted {tilt:g} deg"] = _table_frames(
            layouts, mount_rpy=(tilt, 0.0, 0.0)
        )
    for axis, shift in SHIFTS:
        vector = [0.0, 0.0, 0.0]
        vector["xyz".index(axis)] = shift
        faults[f"moved {1000 * shift:g} mm along W {axis}"] = _table_frames(
            layouts, mount_shift=vector
        )
    for name, lights in _lights().items():
        faults[f"lit {name}"] = _table_frames(
            layouts, sensor=_sensor("table", lights=lights)
        )
    return faults


def run_cost(layouts, frames_each: int = 8) -> dict:
    """Wall time of a render (colour and depth) and of a detection, s,
    after each diagram's first render (VTK's set-up, also timed)."""
    render, detect, first = [], [], []
    for layout in layouts:
        view = _view(_table_scenario(layout))
        frame = view.frame(0)
        first.append(frame.render_seconds)
        for k in range(1, frames_each + 1):
            # (A new time invalidates the cached images: a fresh render.)
            view.set_time(1e-3 * k)
            frame = view.frame(k % len(layout))
            render.append(frame.render_seconds)
            detect.append(frame.detect_seconds)
    return {"render": np.array(render), "detect": np.array(detect), "first": first}


def pick_case(case: tuple[str, str, float | None]) -> dict:
    """One pick-and-place run (in a worker process): (scene, camera kind,
    belt speed or None)."""
    from hjb_drake.apps.warehouse.run import run_warehouse
    from hjb_drake.apps.warehouse.scenario import load_warehouse_scenario

    scene, camera, speed = case
    name = "table_pick" if scene == "table" else "conveyor_pick"
    scenario = load_warehouse_scenario(WAREHOUSE_SCENARIOS, name)
    scenario.camera_kind = camera
    if speed is not None:
        scenario.conveyor.speed = speed
    start = time.perf_counter()
    result = run_warehouse(scenario)
    wall = time.perf_counter() - start
    _, error = result.estimate_errors()
    return {
        "case": case,
        "items": result.num_items,
        "placed": len(result.placed),
        "skips": dict(result.skip_reasons),
        "cycle": float(np.mean(result.cycle_times)) if result.placed else math.nan,
        "estimate_mm": (1000 * np.percentile(error, [50, 95]) if error.size else None),
        "frames": result.frame_counts,
        "simulated": float(result.times[-1]),
        "wall": wall,
        "pictures": result.pictures if scene == "table" else [],
        "clearance": result.min_clearance,
    }


def picking_cases() -> list[tuple[str, str, float | None]]:
    cases = [("table", camera, None) for camera in CAMERAS]
    return cases + [("conveyor", camera, s) for s in SPEEDS for camera in CAMERAS]


# ----------------------------------------------------------------- the page


def _stats(measured: list[Measured]) -> dict:
    from hjb_drake.apps.warehouse.item_detector import SEEN

    seen = [m for m in measured if m.status == SEEN]
    p = np.array([m.position_error for m in seen])
    a = np.array([m.angle_error for m in seen])
    return {
        "n": len(measured),
        "seen": len(seen),
        # Measured more than WRONG_ITEM off: another object taken for it.
        "wrong": int(np.sum(p > WRONG_ITEM)),
        "p50": 1000 * float(np.median(p)) if p.size else math.nan,
        "p95": 1000 * float(np.percentile(p, 95)) if p.size else math.nan,
        "pmax": 1000 * float(p.max()) if p.size else math.nan,
        "a50": float(np.median(a)) if a.size else math.nan,
        "amax": float(a.max()) if a.size else math.nan,
    }


def _why(measured: list[Measured]) -> str:
    from collections import Counter

    from hjb_drake.apps.warehouse.item_detector import SEEN, STATUS_NAMES

    counts = Counter(STATUS_NAMES[m.status] for m in measured if m.status != SEEN)
    return ", ".join(f"{n} {name}" for name, n in counts.most_common()) or "–"


def _row(label: str, measured: list[Measured]) -> str:
    s = _stats(measured)
    return (
        f"| {label} | {s['seen']}/{s['n']} ({100 * s['seen'] / s['n']:.0f} %) | "
        f"{s['wrong']} | "
        + " | ".join(_number(s[k]) for k in ("p50", "p95", "pmax", "a50", "amax"))
        + f" | {_why(measured)} |"
    )


_HEADER = (
    "| {} | measured | of them > 10 cm off | position error median (mm) | "
    "p95 | max | orientation error median (deg) | max | no measurement, why |\n"
    "|---|---|---|---|---|---|---|---|---|"
)


def _first_reported(faults: dict) -> str:
    """Which mount errors the height check reported first (a frame with
    status `off the known surface height`), by kind."""
    from hjb_drake.apps.warehouse.item_detector import OFF_SURFACE

    out = []
    for kind in ("tilted", "moved"):
        for name, measured in faults.items():
            if name.startswith(kind) and any(m.status == OFF_SURFACE for m in measured):
                out.append(f"from `{name}` on")
                break
        else:
            out.append(f"no `{kind}` fault here")
    return " and ".join(out)


def _number(value: float) -> str:
    return "–" if math.isnan(value) else f"{value:.2f}"


def noise_model(distance: dict) -> dict:
    """The pose-noise camera's position noise from the rendered camera's
    errors at the packaged camera's distance: the per-axis RMS of the
    measured position errors (a 3-D error of RMS r is sigma = r / sqrt(3)
    per axis)."""
    from hjb_drake.apps.warehouse.item_detector import SEEN

    seen = [m for m in distance[packaged_distance()] if m.status == SEEN]
    errors = np.array([m.position_error for m in seen])
    rms = float(np.sqrt(np.mean(errors**2)))
    return {"rms_3d": rms, "sigma": rms / math.sqrt(3.0), "n": len(seen)}


def make_figure(distance, occlusion, belt, path: Path) -> Path:
    from matplotlib.figure import Figure

    from hjb_drake.apps.warehouse.item_detector import SEEN

    figure = Figure(figsize=(11, 7.5), layout="constrained")
    axes = figure.subplots(2, 2)
    ax = axes[0, 0]
    ds = list(distance)
    stats = [_stats(distance[d]) for d in ds]
    ax.plot(ds, [s["p50"] for s in stats], "o-", label="median")
    ax.plot(ds, [s["p95"] for s in stats], "s--", label="p95")
    ax.set_xlabel("camera distance to the table's centre (m)")
    ax.set_ylabel("position error (mm)")
    twin = ax.twinx()
    twin.plot(ds, [100 * s["seen"] / s["n"] for s in stats], "k:", label="detected")
    twin.set_ylabel("detected (%)")
    twin.set_ylim(0, 105)
    ax.legend(loc="upper left")
    ax.set_title("(a) error and detection against distance")

    ax = axes[0, 1]
    heights = list(HOVER_HEIGHTS)
    fractions = [np.mean([f for f, _ in occlusion[h]]) for h in heights]
    rate = [100 * np.mean([m.status == SEEN for _, m in occlusion[h]]) for h in heights]
    ax.plot(heights, [100 * f for f in fractions], "o-", label="item's pixels seen")
    ax.plot(heights, rate, "s--", label="frames measured")
    ax.set_xlabel("cup's height over the item (m)")
    ax.set_ylabel("%")
    ax.set_ylim(0, 105)
    ax.legend()
    ax.set_title("(b) the arm hiding the item")

    ax = axes[1, 0]
    s = np.array([b[1] for b in belt])
    err = np.array([1000 * b[2].position_error for b in belt])
    seen = np.array([b[2].status == SEEN for b in belt])
    ax.plot(s[seen], err[seen], "o", markersize=3, label="measured")
    ax.plot(s[~seen], np.zeros((~seen).sum()), "x", color="r", label="none")
    ax.set_xlabel("item's distance along the belt (m)")
    ax.set_ylabel("position error (mm)")
    ax.legend()
    ax.set_title("(c) an item riding the belt through the view")

    ax = axes[1, 1]
    ax.axis("off")
    ax.set_title("(d) see camera_frames.png: what the camera saw in table_pick")
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomically(path, lambda temporary: figure.savefig(temporary, dpi=100))
    return path


def write_page(path: Path, data: dict, command: str, wall: float) -> Path:
    from hjb_drake.apps.warehouse.config import CameraConfig
    from hjb_drake.apps.warehouse.item_detector import SEEN, STATUS_NAMES
    from hjb_drake.apps.warehouse.rendered_camera import (
        DEFAULT_FPS,
        DEFAULT_LATENCY,
        DEFAULT_SIZE,
    )

    default = CameraConfig()
    noise = data["noise"]
    packaged = packaged_distance()
    lines = [
        "# The rendered warehouse camera",
        "",
        (
            "Drake's `RgbdSensor` renders the scene with `RenderEngineVtk` "
            f"({DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]}, {DEFAULT_FPS:g} Hz, "
            f"{1000 * DEFAULT_LATENCY:g} ms from capture to measurement); the "
            "OpenCV detector finds the target item by its colour and places its "
            "top face with the depth image (`hjb_drake.apps.warehouse."
            "item_detector`; why colours and not a fiducial: that module's "
            "docstring). Every number below is measured by"
        ),
        "",
        f"    {command}",
        "",
        f"in {wall / 60:.1f} min.",
        "",
        provenance_line(),
        "",
        (
            "Item placements come "
            f"from the page's own sampler (uniform in x {SAMPLE_REGION[0]} and "
            f"y {SAMPLE_REGION[1]} m, 12 cm apart, clear of the clutter; "
            f"{len(data['layouts'])} layouts of {len(data['layouts'][0])} items, "
            f"seed {data['seed']}), not the packaged scenarios'. An item counts "
            "as detected when its frame gives a measurement; the errors are "
            "those measurements' against the item's true grasp pose."
        ),
        "",
        "![The rendered camera](camera.png)",
        "",
        "## Distance",
        "",
        (
            "The table's camera moved along its line of sight (the packaged one "
            "is 1.38 m from the point it looks at)."
        ),
        "",
        _HEADER.format("distance (m)"),
    ]
    lines += [
        _row(f"{d:.2f}" + (" (packaged)" if d == packaged else ""), m)
        for d, m in data["distance"].items()
    ]
    lines += [
        "",
        "## Occlusion",
        "",
        (
            "The arm's cup hovering over each of `table_pick`'s four items "
            "(default camera). The detector measures an item only when its "
            "whole top face is seen: a partly hidden face would pull the centre "
            "towards what is still visible, so it gives no measurement and the "
            "filter coasts."
        ),
        "",
        (
            "| cup over the item (m) | item's pixels seen (mean) | measured | "
            "position error median (mm) | no measurement, why |"
        ),
        "|---|---|---|---|---|",
    ]
    for h in HOVER_HEIGHTS:
        pairs = data["occlusion"][h]
        measured = [m for _, m in pairs]
        s = _stats(measured)
        lines.append(
            f"| {h:g} | {100 * np.mean([f for f, _ in pairs]):.0f} % | "
            f"{s['seen']}/{s['n']} | {_number(s['p50'])} | {_why(measured)} |"
        )
    belt = data["belt"]
    measured = [b[2] for b in belt if b[2].status == SEEN]
    first = next((b for b in belt if b[2].status == SEEN), None)
    last = next((b for b in reversed(belt) if b[2].status == SEEN), None)
    lines += [
        "",
        "## On the belt",
        "",
        "Item 0 of `conveyor_pick` every 0.25 s from its arrival: "
        f"measured in {len(measured)} of {len(belt)} frames"
        + (
            f", from {first[1]:.2f} m to {last[1]:.2f} m along the belt"
            if first and last
            else ""
        )
        + f" (before and after: {_why([b[2] for b in belt])}); "
        + "position error median "
        f"{_stats(measured)['p50']:.2f} mm, max {_stats(measured)['pmax']:.2f} "
        "mm. A render has no motion blur, so a frame's error does not grow "
        "with the belt's speed; what speed does is move the item during the "
        "frame's latency, which the filter takes out (the estimate's error "
        "while picking, below).",
        "",
        "## Faults",
        "",
        (
            "The same layouts with the camera mounted off the pose the scenario "
            "states (the images rendered from the true pose, the detector "
            "believing the stated one), and lit otherwise. A mount error that "
            "moves the item's top face off its known height by more than "
            "`rendered_camera.surface_tolerance` (15 mm) is *reported*: no "
            "measurement, and the run's summary says `CAMERA POSE WRONG?` and "
            "warns; a smaller one is absorbed as a position error."
        ),
        "",
        _HEADER.format("fault"),
        _row("none", data["distance"][packaged]),
    ]
    lines += [_row(name, m) for name, m in data["faults"].items()]
    lights = {
        name[len("lit ") :]: _stats(m)
        for name, m in data["faults"].items()
        if name.startswith("lit ")
    }
    wrong = {name: s["wrong"] for name, s in lights.items() if s["wrong"]}
    lines += [
        "",
        "Mount errors are absorbed, as they must be by any camera that "
        "believes its calibration, at about the camera distance times the "
        "angle (1.38 m × 1 deg ≈ 24 mm) or the shift; the height check "
        f"reports {_first_reported(data['faults'])}. "
        "Light: the detector thresholds hue, saturation and brightness, so "
        "a dimmer or brighter white light changes little until the colours "
        "fall below its brightness floor (then nothing is found: `not in "
        "view`, no false measurement); a coloured light shifts the hues"
        + (
            ": under "
            + ", ".join(
                f"the {name} light {n} of the measurements" for name, n in wrong.items()
            )
            + " were of another item, whose colour the light had shifted "
            "onto the target's. A grasp on such "
            "a measurement misses (the true item is not under the cup) and "
            "is retried, then skipped; a white-balanced camera, or markers, "
            "would be needed under coloured light."
            if wrong
            else "."
        ),
    ]
    cost = data["cost"]
    lines += [
        "",
        "## Cost per frame",
        "",
        (
            f"Wall time over {cost['render'].size} frames (after each diagram's "
            "first render, which sets VTK up: median "
            f"{1000 * np.median(cost['first']):.0f} ms): render (colour and "
            f"depth) median {1000 * np.median(cost['render']):.1f} ms, p90 "
            f"{1000 * np.percentile(cost['render'], 90):.1f} ms; detection median "
            f"{1000 * np.median(cost['detect']):.1f} ms, p90 "
            f"{1000 * np.percentile(cost['detect'], 90):.1f} ms. At "
            f"{DEFAULT_FPS:g} Hz that is about "
            f"{100 * DEFAULT_FPS * (np.median(cost['render']) + np.median(cost['detect'])):.0f}"
            " % of a core per simulated second."
        ),
        "",
        "## Picking",
        "",
        (
            "The packaged scenarios (`hjb-drake pick table_pick`, "
            "`hjb-drake pick conveyor_pick --set conveyor.speed=...`; plant as "
            "packaged), with the rendered camera and with the pose-noise camera "
            "(`--set camera_kind=pose_noise`). The estimate's error is the "
            "Kalman filter's on the item it estimates, from that item's first "
            "measurement until its grasp, coasting through the frames the arm "
            "hides it included (`WarehouseResult.estimate_errors`); wall / "
            "simulated is the run's wall time per simulated second."
        ),
        "",
        (
            "| scene | belt (m/s) | camera | placed | mean cycle (s) | estimate "
            "error median / p95 (mm) | frames | skipped | wall / simulated |"
        ),
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for run in data["picking"]:
        scene, camera, speed = run["case"]
        frames = run["frames"]
        shown = ", ".join(f"{n} {k}" for k, n in frames.items() if n) if frames else "–"
        estimate = run["estimate_mm"]
        skips = "; ".join(f"{n}× {r}" for r, n in run["skips"].items()) or "–"
        lines.append(
            f"| {scene} | {'–' if speed is None else f'{speed:g}'} | {camera} | "
            f"{run['placed']}/{run['items']} | {run['cycle']:.2f} | "
            + (
                f"{estimate[0]:.1f} / {estimate[1]:.1f}"
                if estimate is not None
                else "–"
            )
            + f" | {shown} | {skips} | {run['wall'] / run['simulated']:.2f} |"
        )
    lines += [
        "",
        "## The pose-noise camera's defaults",
        "",
        (
            "`camera_kind: pose_noise` (the fast option: nothing rendered) adds "
            "Gaussian noise of `camera.position_noise_std` per axis to the true "
            "position. Set from the rendered camera at the packaged distance: "
            f"the RMS of its {noise['n']} position errors is "
            f"{1000 * noise['rms_3d']:.2f} mm in 3-D, "
            f"{1000 * noise['sigma']:.2f} mm per axis; the default is "
            f"{1000 * default.position_noise_std:g} mm, its rate "
            f"{default.rate_hz:g} Hz and latency {1000 * default.latency:g} ms "
            "(the rendered sensor's). What it does not model: the rendered "
            "camera's frames lost while the arm hides the item (the pose-noise "
            "camera sees through the arm), its orientation error (median "
            f"{_stats(data['distance'][packaged])['a50']:.1f} deg; the pose-noise "
            "orientation is exact) and its errors' bias (a fixed camera sees a "
            "still item with the same error every frame; the noise model draws "
            "anew)."
        ),
        "",
        "Frame statuses: " + ", ".join(f"`{n}`" for n in STATUS_NAMES) + ".",
        "",
    ]
    return write_text_atomically(path, "\n".join(lines))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--output-dir",
        type=Path,
        default=OUTPUTS / "camera",
        help="where camera.md, camera.png and camera_frames.png go; default: "
        "outputs/camera (the committed page: docs/results)",
    )
    parser.add_argument("--layouts", type=int, default=6, help="item placements")
    parser.add_argument("--seed", type=int, default=39, help="the placements' seed")
    parser.add_argument(
        "--workers", type=int, default=2, help="processes for the picking runs"
    )
    parser.add_argument(
        "--no-picking",
        action="store_true",
        help="frames only: no pick-and-place runs (a quick check)",
    )
    args = parser.parse_args(argv)
    if args.layouts < 1:
        parser.error(f"--layouts: must be >= 1, got {args.layouts}")
    if args.workers < 1:
        parser.error(f"--workers: must be >= 1, got {args.workers}")
    from hjb_drake.apps.warehouse.pictures import write_camera_pictures

    start = time.perf_counter()
    layouts = sample_layouts(args.layouts, 5, args.seed)
    with ProcessPoolExecutor(max(1, args.workers - 1)) as pool:
        # The picking runs in other processes while the frames render here.
        cases = [] if args.no_picking else picking_cases()
        picking = [pool.submit(pick_case, case) for case in cases]
        data = {"layouts": layouts, "seed": args.seed}
        data["distance"] = run_distance(layouts)
        print("distance done", flush=True)
        data["occlusion"] = run_occlusion()
        data["belt"] = run_belt()
        data["faults"] = run_faults(layouts[:3])
        print("faults done", flush=True)
        data["cost"] = run_cost(layouts[:3])
        data["picking"] = [future.result() for future in picking]
    data["noise"] = noise_model(data["distance"])
    figure = make_figure(
        data["distance"],
        data["occlusion"],
        data["belt"],
        args.output_dir / "camera.png",
    )
    table = next(
        (r for r in data["picking"] if r["case"] == ("table", "rendered", None)),
        None,
    )
    if table is not None and table["pictures"]:
        write_camera_pictures(table["pictures"], args.output_dir / "camera_frames.png")
    wall = time.perf_counter() - start
    command = invocation(list(sys.argv[1:] if argv is None else argv))
    page = write_page(args.output_dir / "camera.md", data, command, wall)
    print(f"wrote {page} and {figure} ({wall / 60:.1f} min)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
