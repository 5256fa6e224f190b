"""The rendered camera on real rendered images (Drake's RgbdSensor,
RenderEngineVtk, headless): items found where they are, the arm hiding
one, an item leaving the view, a missed frame, a wrong camera pose."""

import re

import numpy as np
import pytest

from hjb_drake.apps.warehouse import item_detector
from hjb_drake.apps.warehouse.camera_views import CameraView, measurement_errors
from hjb_drake.apps.warehouse.config import Blackout, TableItem
from hjb_drake.apps.warehouse.diagram import start_positions
from hjb_drake.apps.warehouse.pick_place import phase_code
from hjb_drake.apps.warehouse.run import run_warehouse
from hjb_drake.apps.warehouse.scenario import load_warehouse_scenario
from hjb_drake.resources import WAREHOUSE_SCENARIOS

# What a fully seen item's measurement is held to, in the packaged views.
POSITION_TOLERANCE = 0.002  # m
ANGLE_TOLERANCE_DEG = 3.0


def _scenario(name, **changes):
    scenario = load_warehouse_scenario(WAREHOUSE_SCENARIOS, name)
    for key, value in changes.items():
        section, field = key.split("__")
        setattr(getattr(scenario, section), field, value)
    return scenario


@pytest.fixture(scope="module")
def table_view():
    return CameraView(_scenario("table_pick"))


@pytest.fixture(scope="module")
def conveyor_view():
    return CameraView(_scenario("conveyor_pick"))


def test_every_table_item_in_view_is_found_within_2_mm_and_3_deg(table_view):
    scenario = table_view.scenario
    for index, item in enumerate(scenario.table.items):
        frame = table_view.frame(index)
        assert frame.status == item_detector.SEEN, (index, frame.detections)
        error, angle = measurement_errors(
            frame.pose, item.position, scenario.table.grasp_quaternion_wxyz
        )
        assert error < POSITION_TOLERANCE, (index, error)
        assert angle < ANGLE_TOLERANCE_DEG, (index, angle)


def test_an_item_riding_the_belt_is_found_where_it_is_then_leaves_the_view(
    conveyor_view,
):
    belt = conveyor_view.warehouse.source.belt
    for t in (3.0, 5.0, 7.0):
        conveyor_view.set_time(t)
        frame = conveyor_view.frame(0)
        truth = belt.grasp_point(0, belt.arc_length(0, t))
        assert frame.status == item_detector.SEEN, (t, frame.detections)
        assert np.linalg.norm(frame.pose[:3] - truth) < POSITION_TOLERANCE, t
    # Past the belt's end the item is gone: no measurement, and why.
    conveyor_view.set_time(11.0)
    assert conveyor_view.frame(0).status == item_detector.NOT_IN_VIEW
    conveyor_view.set_time(0.0)


def test_the_arm_on_the_item_hides_it_and_gives_no_measurement(table_view):
    item = np.array(table_view.scenario.table.items[0].position)
    try:
        # The cup on the item's top face, then 3 cm above it.
        for height in (0.0, 0.03):
            table_view.hover(item, height)
            frame = table_view.frame(0)
            assert frame.status in (
                item_detector.OCCLUDED,
                item_detector.NOT_IN_VIEW,
            ), (height, frame.detections)
            assert frame.pose is None
        # 25 cm above, the item is seen again.
        table_view.hover(item, 0.25)
        assert table_view.frame(0).status == item_detector.SEEN
    finally:
        table_view.pose_arm(start_positions(table_view.scenario))


def test_two_items_of_one_colour_in_the_pick_region_are_ambiguous():
    items = [TableItem(f"item_{i}", [-0.95 + 0.07 * i, 0.0, 0.05]) for i in range(6)]
    view = CameraView(_scenario("table_pick", table__items=items))
    # Item 5 has item 0's colour (five colours): neither is measured.
    assert view.frame(0).status == item_detector.AMBIGUOUS
    assert view.frame(1).status == item_detector.SEEN


def test_a_wrong_camera_pose_in_the_scenario_is_reported():
    # The camera is really 4 deg further down than the scenario says.
    scenario = _scenario(
        "table_pick", rendered_camera__mount_error_rpy_deg=[4.0, 0.0, 0.0]
    )
    frame = CameraView(scenario).frame(0)
    assert frame.status == item_detector.OFF_SURFACE, frame.detections
    assert frame.pose is None
    # A run says so in its summary and warns, and measures nothing.
    scenario.duration = 1.0
    with pytest.warns(UserWarning, match="camera is not where"):
        result = run_warehouse(scenario)
    assert "CAMERA POSE WRONG?" in result.summary()
    assert result.frame_counts["seen"] == 0
    assert result.frame_counts["off the known surface height"] > 0
    assert not result.picked


def test_missed_frames_make_the_filter_coast_and_the_supervisor_wait():
    # No frame for the first 1.5 s: the item is never seen, the estimate is
    # stale and the supervisor waits at home; then it is seen and picked.
    scenario = _scenario("table_pick", rendered_camera__blackouts=[Blackout(0.0, 1.5)])
    scenario.table.items = scenario.table.items[:1]
    scenario.duration = 9.0
    result = run_warehouse(scenario)
    early = result.times < 1.5
    assert np.all(result.stale[early] == 1.0)
    assert np.all(result.phase[early] == phase_code("wait"))
    assert result.frame_counts["frame lost"] == 23
    assert len(result.placed) == 1, result.summary()
    assert re.search(
        r"camera: rendered \(RgbdSensor 320x240 at 15 Hz", result.summary()
    )
    assert result.pictures and result.pictures[0][1].shape == (240, 320, 3)


@pytest.mark.parametrize(
    "override, message",
    [
        ("camera_kind=lidar", "camera_kind: unknown camera 'lidar'"),
        (
            "rendered_camera.sensor={width: 640, height: 480}",
            "rendered_camera.sensor.X_PB: not given",
        ),
        (
            "rendered_camera.sensor={width: 8}",
            "rendered_camera.sensor.width: must be a whole number in [16, 4096]",
        ),
        (
            "rendered_camera.sensor={fps: 0}",
            "rendered_camera.sensor.fps: must be a number in [0.1, 1000] Hz",
        ),
        (
            "rendered_camera.sensor={focal: !FovDegrees {y: 200}}",
            "rendered_camera.sensor.focal.y: must be a number in (0, 180) deg",
        ),
        (
            "rendered_camera.sensor={X_PB: {base_frame: tool0}}",
            "rendered_camera.sensor.X_PB.base_frame: the warehouse camera is posed",
        ),
        (
            "rendered_camera.sensor={renderer_class: RenderEngineGl}",
            (
                "rendered_camera.sensor.renderer_class: the warehouse camera renders "
                "with RenderEngineVtk"
            ),
        ),
        (
            "rendered_camera.mount_error_rpy_deg=[0, 90, 0]",
            "rendered_camera.mount_error_rpy_deg",
        ),
        ("rendered_camera.hue_tolerance_deg=200", "rendered_camera.hue_tolerance_deg"),
        ("rendered_camera.picture_period=-1", "rendered_camera.picture_period"),
        ("camera.rate_hz=10", "camera_kind is 'rendered'"),
    ],
)
def test_a_bad_rendered_camera_field_is_one_line_and_writes_nothing(
    override, message, tmp_path, capsys
):
    from hjb_drake.cli import main

    code = main(
        ["pick", "table_pick", "--set", override, "--output-dir", str(tmp_path)]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and message in err[0], err
    assert not any(tmp_path.iterdir())


def test_the_api_names_the_bad_field():
    from hjb_drake.apps.warehouse.scenario import validate_warehouse_scenario
    from hjb_drake.loading import ScenarioError

    scenario = _scenario("table_pick", rendered_camera__dropout_probability=1.5)
    with pytest.raises(ScenarioError, match=r"rendered_camera\.dropout_probability"):
        validate_warehouse_scenario(scenario)
    scenario = _scenario("table_pick")
    scenario.camera_kind = "stereo"
    with pytest.raises(ScenarioError, match="camera_kind: unknown camera 'stereo'"):
        run_warehouse(scenario)


def test_the_pose_noise_cameras_defaults_are_the_rendered_cameras():
    from hjb_drake.apps.warehouse.config import CameraConfig
    from hjb_drake.apps.warehouse.rendered_camera import (
        DEFAULT_FPS,
        DEFAULT_LATENCY,
    )
    from hjb_drake.benchmark.drivers import camera as benchmark

    default = CameraConfig()
    assert (default.rate_hz, default.latency) == (DEFAULT_FPS, DEFAULT_LATENCY)
    # The camera page's own measurement (its sampler, two of its layouts).
    layouts = benchmark.sample_layouts(2, 5, seed=39)
    measured = benchmark._table_frames(layouts)
    noise = benchmark.noise_model({benchmark.packaged_distance(): measured})
    assert noise["n"] >= 8
    # The noise model is within a factor of 2 of what the rendered camera
    # measures (docs/results/camera.md).
    sigma = noise["sigma"]
    assert sigma / 2 <= default.position_noise_std <= 2 * sigma, sigma


def test_an_item_the_camera_never_measures_is_skipped_with_the_reason():
    scenario = _scenario(
        "table_pick",
        rendered_camera__blackouts=[Blackout(0.0, 1e6)],
        supervisor__max_item_time=1.5,
    )
    scenario.table.items = scenario.table.items[:1]
    scenario.duration = 4.0
    result = run_warehouse(scenario)
    (record,) = result.records
    assert record.outcome == "skipped", result.summary()
    assert record.reason == "not seen by the camera for 1.5 s in reach"
    assert np.all(result.stale == 1.0)
    assert "skipped ×1: not seen by the camera" in result.summary()


def test_pick_writes_what_the_camera_saw_and_pose_noise_writes_none(tmp_path, capsys):
    import cv2

    from hjb_drake.cli import main

    code = main(
        ["pick", "table_pick", "--set", "duration=3", "--output-dir", str(tmp_path)]
    )
    out = capsys.readouterr().out
    assert code == 0
    assert "camera: rendered (RgbdSensor 320x240 at 15 Hz" in out
    assert "wrote what the camera saw:" in out
    # Pictures at t = 0 and 2 s: two frames side by side, 2 px apart.
    sheet = cv2.imread(str(tmp_path / "table_pick_camera.png"))
    assert sheet.shape == (240, 642, 3)
    other = tmp_path / "pose_noise"
    code = main(
        [
            "pick",
            "table_pick",
            "--set",
            "duration=3",
            "--set",
            "camera_kind=pose_noise",
            "--output-dir",
            str(other),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0
    assert "camera: pose_noise (true pose + 1 mm noise, 15 Hz, 50 ms late" in out
    assert sorted(p.name for p in other.iterdir()) == [
        "table_pick.html",
        "table_pick.png",
    ]


def test_the_conveyor_examples_camera_latency_is_the_rendered_sensors(tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[1] / "examples" / "run_conveyor_pick.py"
    spec = importlib.util.spec_from_file_location("run_conveyor_pick", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    argv = [
        "--items",
        "1",
        "--duration",
        "2",
        "--no-replay",
        "--output-dir",
        str(tmp_path),
    ]
    assert module.main([*argv, "--camera-latency", "0.1"]) == 0
    assert "RgbdSensor 320x240 at 15 Hz, 100 ms late" in capsys.readouterr().out
    assert module.main([*argv, "--camera-noise", "0.003"]) == 0
    assert "camera: pose_noise (true pose + 3 mm noise" in capsys.readouterr().out
