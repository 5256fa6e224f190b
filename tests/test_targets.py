"""The moving targets beyond the circle: the ellipse and timed waypoints
(paths against finite differences, validation naming the field, tracking,
and through ``hjb-drake run``)."""

import numpy as np
import pytest

from hjb_drake.apps.episode.scenario import (
    EllipticalTarget,
    load_scenario,
    load_scenario_text,
)
from hjb_drake.apps.episode.targets import make_target_source, target_path
from hjb_drake.cli import main
from hjb_drake.geometry.paths import EllipsePath, PosePath
from hjb_drake.loading import ScenarioError
from hjb_drake.simulate import run_scenario
from hjb_drake.task_space import pose_error

H = 1e-6


def _finite_difference_twist(path, t):
    """[ṗ ; ω] by central differences of the pose (ω from the rotation
    vector of R(t+h) R(t-h)ᵀ: the convention of ``pose_error``)."""
    forward, backward = path.pose(t + H), path.pose(t - H)
    return pose_error(forward, backward) / (2 * H)


ELLIPSES = [
    {
        "center": [-0.8, 0, 0.5],
        "semi_axes": [0.2, 0.12],
        "angular_speed": 1.5,
        "normal": [0, 0, 1],
        "quaternion_wxyz": [0, 1, 0, 0],
    },
    {
        "center": [-0.6, 0.1, 0.4],
        "semi_axes": [0.1, 0.25],
        "angular_speed": -0.7,
        "normal": [0.3, -0.5, 0.8],
        "quaternion_wxyz": [0.5, 0.5, 0.5, 0.5],
        "phase": 0.4,
        "major_axis": [0, 1, 0],
        "center_velocity": [0.01, -0.02, 0.03],
        "semi_axes_rate": [-0.01, 0.02],
    },
]


@pytest.mark.parametrize("arguments", ELLIPSES)
def test_ellipse_pose_and_twist_against_finite_differences(arguments):
    path = EllipsePath(**arguments)
    n = np.asarray(arguments["normal"], float)
    n /= np.linalg.norm(n)
    for t in np.linspace(0.0, 5.0, 11):
        twist = path.twist(t)
        assert np.allclose(twist, _finite_difference_twist(path, t), atol=1e-7)
        # On the (drifting) ellipse: in its plane, at its semi-axes.
        offset = path.position(t) - (
            np.asarray(arguments["center"])
            + t * np.asarray(arguments.get("center_velocity", [0, 0, 0]))
        )
        assert offset @ n == pytest.approx(0.0, abs=1e-12)
        A, B = path.semi_axes(t)
        phi = arguments.get("phase", 0.0) + arguments["angular_speed"] * t
        assert np.linalg.norm(offset) == pytest.approx(
            np.hypot(A * np.cos(phi), B * np.sin(phi))
        )
    if "major_axis" in arguments:
        # φ = 0 lies on the given major axis (projected on the plane).
        still = EllipsePath(
            **{
                **arguments,
                "phase": 0.0,
                "center_velocity": [0, 0, 0],
                "semi_axes_rate": [0, 0],
            }
        )
        direction = still.position(0.0) - arguments["center"]
        axis = np.asarray(arguments["major_axis"], float)
        axis -= (axis @ n) * n
        assert np.allclose(direction / 0.1, axis / np.linalg.norm(axis))


def test_fixed_ellipse_with_equal_axes_is_the_circle():
    from hjb_drake.geometry.paths import CirclePath

    circle = CirclePath([-0.8, 0, 0.5], 0.2, 1.5, [0.3, 0.2, 1.0], [0, 1, 0, 0], 0.3)
    ellipse = EllipsePath(
        [-0.8, 0, 0.5], [0.2, 0.2], 1.5, [0.3, 0.2, 1.0], [0, 1, 0, 0], 0.3
    )
    for t in (0.0, 0.7, 2.9):
        assert np.allclose(circle.pose(t), ellipse.pose(t))
        assert np.allclose(circle.twist(t), ellipse.twist(t))


def _waypoint_path():
    rotations = [[1, 0, 0, 0], [0.9, 0.1, 0.3, -0.2], [0.6, -0.5, 0.2, 0.4]]
    poses = [
        np.concatenate([p, np.asarray(q) / np.linalg.norm(q)])
        for p, q in zip([[-0.8, 0, 0.5], [-0.7, 0.15, 0.45], [-0.6, 0, 0.3]], rotations)
    ]
    return PosePath([0.5, 2.0, 3.0], poses), poses


def test_trajectory_passes_its_waypoints_with_a_continuous_twist():
    path, poses = _waypoint_path()
    for t, X in zip(path.times, poses):
        assert np.allclose(pose_error(path.pose(t), X), 0.0, atol=1e-12)
    # The twist is the pose's derivative, inside segments and at knots.
    for t in [0.6, 1.1, 1.9999, 2.0, 2.5, 2.9]:
        # (At a knot the eased angular speed is 6hω/Δt one step h away.)
        assert np.allclose(path.twist(t), _finite_difference_twist(path, t), atol=1e-5)
    # C¹: no jump of the twist across a waypoint, nor at either end, where
    # the target comes to rest and holds.
    for knot in path.times:
        assert np.allclose(path.twist(knot - 1e-7), path.twist(knot + 1e-7), atol=1e-5)
    assert np.all(path.twist(0.2) == 0.0) and np.all(path.twist(3.5) == 0.0)
    assert np.allclose(path.pose(0.0), path.pose(0.5))
    assert np.allclose(path.pose(9.0), path.pose(3.0))
    # It really moves and turns between them.
    assert np.linalg.norm(path.twist(1.2)[:3]) > 0.05
    assert np.linalg.norm(path.twist(1.2)[3:]) > 0.1


def test_sources_give_the_paths_pose_and_twist():
    scenario = load_scenario("targets.yaml", "tracking_waypoints")
    source = make_target_source(scenario.target)
    path = target_path(scenario.target)
    context = source.CreateDefaultContext()
    context.SetTime(1.3)
    assert np.allclose(
        source.GetOutputPort("desired_pose").Eval(context), path.pose(1.3)
    )
    assert np.allclose(
        source.GetOutputPort("desired_twist").Eval(context), path.twist(1.3)
    )


ELLIPSE = """
name: e
start: {{joint_positions: [0, -1.57, 1.57, -1.57, -1.57, 0]}}
target: !EllipticalTarget
  {fields}
"""

WAYPOINTS = """
name: w
start: {{joint_positions: [0, -1.57, 1.57, -1.57, -1.57, 0]}}
target: !TrajectoryTarget
  waypoints:
    - {{time: 0.0, position: [-0.8, 0, 0.5], rpy_deg: [180, 0, 0]}}
    - {second}
"""


@pytest.mark.parametrize(
    "fields, named",
    [
        ("{semi_axes: [0.2, 0.0], rpy_deg: [180, 0, 0]}", "target.semi_axes"),
        ("{semi_axes: [0.2], rpy_deg: [180, 0, 0]}", "target.semi_axes"),
        ("{semi_axes_rate: [0, -0.1], rpy_deg: [180, 0, 0]}", "target.semi_axes_rate"),
        ("{major_axis: [0, 0, 2], rpy_deg: [180, 0, 0]}", "target.major_axis"),
        ("{normal: [0, 0, 0], rpy_deg: [180, 0, 0]}", "target.normal"),
        (
            "{center_velocity: [0, .nan, 0], rpy_deg: [180, 0, 0]}",
            "target.center_velocity",
        ),
        ("{angular_speed: .inf, rpy_deg: [180, 0, 0]}", "target.angular_speed"),
        ("{semi_axes: [0.2, 0.1]}", "target: give exactly one"),
    ],
)
def test_bad_ellipse_names_the_field(fields, named):
    with pytest.raises(ScenarioError, match=named.replace(".", r"\.")):
        load_scenario_text(ELLIPSE.format(fields=fields))


@pytest.mark.parametrize(
    "second, named",
    [
        (
            "{time: 0.0, position: [-0.7, 0, 0.5], rpy_deg: [180, 0, 0]}",
            r"target\.waypoints\[1\]\.time: must be later",
        ),
        (
            "{time: 1.0, position: [-0.7, 0], rpy_deg: [180, 0, 0]}",
            r"target\.waypoints\[1\]\.position",
        ),
        (
            "{time: 1.0, position: [-0.7, 0, 0.5]}",
            r"target\.waypoints\[1\]: give exactly one",
        ),
    ],
)
def test_bad_waypoints_name_the_field(second, named):
    with pytest.raises(ScenarioError, match=named):
        load_scenario_text(WAYPOINTS.format(second=second))
    with pytest.raises(ScenarioError, match=r"target\.waypoints: give at least two"):
        load_scenario_text(WAYPOINTS.format(second="").replace("    - \n", ""))


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_hjb_reach_tracks_the_ellipse_within_a_millimetre(mode):
    scenario = load_scenario("targets.yaml", "tracking_ellipse")
    assert type(scenario.controller).__name__ == "HjbReachConfig"
    assert isinstance(scenario.target, EllipticalTarget)
    scenario.plant.mode = mode
    scenario.duration = 3.5
    result = run_scenario(scenario)
    after = result.times >= 3.0
    errors = np.linalg.norm(result.e[after, :3], axis=1)
    assert after.sum() > 50
    assert np.max(errors) < 1e-3, f"{mode}: {1000 * np.max(errors):.2f} mm"
    # The target did move on the ellipse (not a fixed point the arm sits on).
    moved = np.ptp(result.desired_pose[:, :3], axis=0)
    assert moved[0] == pytest.approx(0.4, abs=0.01)
    assert moved[1] == pytest.approx(0.24, abs=0.01)


@pytest.mark.parametrize("name", ["tracking_ellipse_drifting", "tracking_waypoints"])
def test_run_command_plots_and_replays_moving_targets(name, tmp_path, capsys):
    code = main(
        [
            "run",
            f"targets.yaml:{name}",
            "--plant",
            "kinematic",
            "--duration",
            "2.5",
            "--output-dir",
            str(tmp_path),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0, out
    assert f"scenario: {name}" in out
    assert (tmp_path / f"{name}.png").stat().st_size > 20_000
    assert (tmp_path / f"{name}.html").stat().st_size > 100_000
    resolved = load_scenario(tmp_path / f"{name}.scenario.yaml")
    assert type(resolved.target) is type(load_scenario("targets.yaml", name).target)


def test_meshcat_draws_a_moving_targets_path_before_the_run():
    from pydrake.geometry import Meshcat

    from hjb_drake.apps.episode.drawing import draw_scenario

    meshcat = Meshcat()
    for name in ("tracking_ellipse", "tracking_waypoints"):
        meshcat.Delete()
        draw_scenario(meshcat, load_scenario("targets.yaml", name))
        assert meshcat.HasPath("hjb/target_path"), name
        assert meshcat.HasPath("hjb/target_frame/x"), name
