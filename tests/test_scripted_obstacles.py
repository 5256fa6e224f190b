"""Scripted obstacle motion (timed waypoints, ``hjb_drake.geometry.motion``):
the script itself, and the obstacle where the script puts it in every part
that sees it — SceneGraph (clearance and contact), the law's analytic
geometry (its cost and the planner's check), the replay's influence halo —
and through ``hjb-drake run``."""

import numpy as np
import pytest
from helpers import kinematic_scenario, observer_diagram

from hjb_drake.apps.episode.drawing import influence_halos
from hjb_drake.apps.episode.preflight import run_preflight
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import StartConfig, load_scenario_text
from hjb_drake.cli import main
from hjb_drake.control.configs import HjbConfig, HjbReachConfig
from hjb_drake.geometry import obstacles as obstacle_geometry
from hjb_drake.geometry.motion import WaypointMotion
from hjb_drake.geometry.obstacles import law_obstacle
from hjb_drake.geometry.shapes import pack_obstacles
from hjb_drake.loading import ScenarioError
from hjb_drake.sim.configs import (
    BoxObstacle,
    CylinderObstacle,
    ObstacleWaypoint,
    SphereObstacle,
)
from hjb_drake.systems.obstacle_geometry import ObstacleGeometry

TIMES = [0.5, 1.5, 2.0, 3.5]
OFFSETS = [[0.6, 0.2, 0.3], [0.4, -0.2, 0.5], [0.1, -0.3, 0.4], [0.3, 0.3, 0.2]]


def _waypoints(times=TIMES, offsets=OFFSETS):
    return [
        ObstacleWaypoint(time=t, offset=list(o))
        for t, o in zip(times, offsets, strict=True)
    ]


@pytest.mark.parametrize("interpolation", ["linear", "cubic"])
def test_a_script_passes_its_waypoints_and_holds_outside_them(interpolation):
    script = WaypointMotion(np.array(TIMES), np.array(OFFSETS), interpolation)
    for t, offset in zip(TIMES, OFFSETS, strict=True):
        np.testing.assert_allclose(script.offset(t), offset, atol=1e-12)
    np.testing.assert_allclose(script.offset(0.0), OFFSETS[0], atol=1e-12)
    np.testing.assert_allclose(script.offset(9.0), OFFSETS[-1], atol=1e-12)
    np.testing.assert_array_equal(script.rate(0.2), np.zeros(3))
    np.testing.assert_array_equal(script.rate(3.5), np.zeros(3))
    np.testing.assert_array_equal(script.rate(7.0), np.zeros(3))


@pytest.mark.parametrize("interpolation", ["linear", "cubic"])
def test_a_scripts_rate_is_its_offsets_derivative(interpolation):
    script = WaypointMotion(np.array(TIMES), np.array(OFFSETS), interpolation)
    h = 1e-6
    # Off the waypoints (a linear script's rate jumps at them).
    for t in np.linspace(0.51, 3.49, 37):
        if np.min(np.abs(np.array(TIMES) - t)) < 1e-3:
            continue
        numeric = (script.offset(t + h) - script.offset(t - h)) / (2 * h)
        np.testing.assert_allclose(script.rate(t), numeric, atol=1e-6)
    speeds = [np.linalg.norm(script.rate(t)) for t in np.linspace(0.5, 3.5, 3001)]
    assert max(speeds) <= script.max_speed() + 1e-9
    assert max(speeds) >= 0.99 * script.max_speed()


def test_a_linear_script_moves_at_constant_velocity_between_waypoints():
    script = WaypointMotion(np.array(TIMES), np.array(OFFSETS), "linear")
    step = (np.array(OFFSETS[1]) - OFFSETS[0]) / (TIMES[1] - TIMES[0])
    for t in (0.5, 0.9, 1.49):
        np.testing.assert_allclose(script.rate(t), step, atol=1e-12)


def test_a_cubic_script_starts_and_ends_at_rest():
    script = WaypointMotion(np.array(TIMES), np.array(OFFSETS), "cubic")
    np.testing.assert_allclose(script.rate(TIMES[0]), np.zeros(3), atol=1e-12)
    np.testing.assert_allclose(script.rate(TIMES[-1] - 1e-9), np.zeros(3), atol=1e-6)


def test_the_script_adds_to_the_centre_and_the_constant_velocity():
    ball = SphereObstacle(
        center=[1.0, 0.0, 0.0],
        velocity=[0.0, 0.0, 0.1],
        waypoints=_waypoints(),
    )
    motion = obstacle_geometry.motion(ball)
    for t, offset in zip(TIMES, OFFSETS, strict=True):
        expected = np.array([1.0, 0.0, 0.1 * t]) + offset
        np.testing.assert_allclose(obstacle_geometry.center(ball, t), expected)
        np.testing.assert_allclose(motion.center(t), expected)
    script = motion.script
    np.testing.assert_allclose(motion.velocity(1.0), [0, 0, 0.1] + script.rate(1.0))
    assert motion.moving
    # Waypoints all at one place: a fixed obstacle.
    still = SphereObstacle(waypoints=_waypoints(offsets=[[0.5, 0.0, 0.5]] * len(TIMES)))
    assert not obstacle_geometry.is_moving(still)


def _all_kinds():
    return [
        SphereObstacle(name="ball", radius=0.05, waypoints=_waypoints()),
        BoxObstacle(
            name="crate",
            size=[0.1, 0.2, 0.1],
            rpy_deg=[0.0, 0.0, 30.0],
            waypoints=_waypoints(offsets=np.add(OFFSETS, [0.0, 0.0, 0.3]).tolist()),
            interpolation="cubic",
        ),
        CylinderObstacle(
            name="post",
            radius=0.04,
            length=0.3,
            waypoints=_waypoints(offsets=np.add(OFFSETS, [0.0, 0.3, 0.0]).tolist()),
        ),
    ]


def test_a_scripted_obstacle_passes_its_waypoints_at_their_times_everywhere(
    scenarios_file,
):
    """SceneGraph's poses (what clearance and contact are measured
    against), the law's packed geometry (its cost and the planner's check)
    and the replay's halo put each kind of obstacle at its waypoints at the
    waypoints' times."""
    obstacles = _all_kinds()
    diagram, _plant, observer, _kinematics = observer_diagram(obstacles)
    context = diagram.CreateDefaultContext()
    scene_graph = diagram.GetSubsystemByName("scene_graph")
    geometry = next(s for s in diagram.GetSystems() if isinstance(s, ObstacleGeometry))
    packed = pack_obstacles([law_obstacle(o) for o in obstacles])
    scenario = kinematic_scenario(scenarios_file, "regulation", obstacles=obstacles)
    halos = influence_halos(scenario)
    assert len(halos) == len(obstacles)
    for k, t in enumerate(TIMES):
        context.SetTime(t)
        query = scene_graph.get_query_output_port().Eval(
            scene_graph.GetMyContextFromRoot(context)
        )
        law_centers = packed.centers_at(t)
        for i, obstacle in enumerate(obstacles):
            expected = np.asarray(obstacle.waypoints[k].offset)
            X_WO = query.GetPoseInWorld(geometry.geometry_ids[i])
            np.testing.assert_allclose(X_WO.translation(), expected, atol=1e-12)
            # Orientation fixed, as the obstacle's.
            np.testing.assert_allclose(
                X_WO.rotation().matrix(),
                obstacle_geometry.rotation(obstacle).matrix(),
                atol=1e-12,
            )
            np.testing.assert_allclose(law_centers[i], expected, atol=1e-12)
            np.testing.assert_allclose(
                halos[i].pose(t).translation(), expected, atol=1e-12
            )
        # The law's velocities are the script's rates.
        for i, obstacle in enumerate(obstacles):
            np.testing.assert_allclose(
                packed.velocities_at(t + 0.1)[i],
                obstacle_geometry.motion(obstacle).velocity(t + 0.1),
            )
    assert observer.obstacle_speed == pytest.approx(
        max(obstacle_geometry.motion(o).max_speed() for o in obstacles)
    )


@pytest.fixture(scope="module")
def passing_under_the_flange(scenarios_file):
    """The arm holds the ``regulation`` goal; a 5 cm sphere comes on a cubic
    script from 0.6 m aside, passes 3 cm below the flange at t = 1 s (at its
    fastest), on 0.6 m beyond, and back whence it came by 2.5 s."""
    base = kinematic_scenario(scenarios_file, "regulation")
    q_goal = run_preflight(base).target_ik.q
    below = np.array(base.target.pose.position) + [0.0, 0.0, -0.03]
    aside = below + [0.6, 0.0, 0.0]
    beyond = below - [0.6, 0.0, 0.0]
    sphere = SphereObstacle(
        name="passing",
        radius=0.05,
        waypoints=[
            ObstacleWaypoint(time=0.0, offset=aside.tolist()),
            ObstacleWaypoint(time=1.0, offset=below.tolist()),
            ObstacleWaypoint(time=1.6, offset=beyond.tolist()),
            ObstacleWaypoint(time=2.5, offset=aside.tolist()),
        ],
        interpolation="cubic",
    )
    return kinematic_scenario(
        scenarios_file,
        "regulation",
        4.0,
        start=StartConfig(joint_positions=q_goal.tolist()),
        obstacles=[sphere],
    )


def test_the_law_keeps_clear_of_a_scripted_obstacle_the_paper_law_meets(
    passing_under_the_flange,
):
    """The law's cost follows the script (its position and velocity): the
    paper's law, whose C_o does not steer, is hit; hjb_reach keeps ≥ 1 cm
    of whole-arm clearance and is back at the goal within 4 s."""
    scenario = passing_under_the_flange
    scenario.controller = HjbConfig()
    paper = run_scenario(scenario)
    scenario.controller = HjbReachConfig()
    reach = run_scenario(scenario)
    assert paper.min_clearance < 0.0
    assert reach.min_clearance >= 0.01
    assert reach.converged and not reach.collided


def test_the_packaged_scripted_scenario_runs_through_the_command(tmp_path, capsys):
    code = main(
        [
            "run",
            "regulation_scripted_obstacle",
            "--plant",
            "kinematic",
            "--output-dir",
            str(tmp_path),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0, out
    assert "converged: yes" in out
    clearance = float(
        out.split("minimum clearance after the start (whole arm): ")[1].split(" cm")[0]
    )
    assert clearance >= 1.0
    written = sorted(p.name for p in tmp_path.iterdir())
    assert written == [
        "regulation_scripted_obstacle.html",
        "regulation_scripted_obstacle.png",
        "regulation_scripted_obstacle.scenario.yaml",
    ]
    # The written scenario holds the script, and loads back to the same one.
    again = load_scenario_text(
        (tmp_path / "regulation_scripted_obstacle.scenario.yaml").read_text()
    )
    assert [w.time for w in again.obstacles[0].waypoints] == [0.0, 0.8, 1.6, 2.4]


@pytest.mark.parametrize(
    "entry, message",
    [
        (
            "{waypoints: [{time: 0, offset: [0, 0, 0]}]}",
            "obstacles[0].waypoints: a script needs two or more waypoints",
        ),
        (
            "{waypoints: [{time: 1, offset: [0, 0, 0]}, {time: 1, offset: [0, 0, 1]}]}",
            "obstacles[0].waypoints[1].time: the waypoints' times must increase",
        ),
        (
            "{waypoints: [{time: 0, offset: [0, 0, 0]}, {time: 0.01, offset: [1, 0, 0]}]}",
            "obstacles[0].waypoints: the script moves at up to 100 m/s",
        ),
        (
            "{waypoints: [{time: 0, offset: [0, 0]}, {time: 1, offset: [0, 0, 1]}]}",
            "obstacles[0].waypoints[0].offset: expected 3 numbers",
        ),
        (
            "!BoxObstacle {interpolation: spline}",
            "obstacles[0].interpolation: must be one of linear, cubic",
        ),
        (
            "{waypoints: [{time: 0, offset: [0, 0, 0]}, {t: 1, offset: [0, 0, 1]}]}",
            "obstacles[0].waypoints[1].t",
        ),
    ],
)
def test_a_bad_script_is_one_line_naming_its_field(tmp_path, capsys, entry, message):
    code = main(
        [
            "run",
            "regulation",
            "--plant",
            "kinematic",
            "--set",
            f"obstacles=[{entry}]",
            "--output-dir",
            str(tmp_path),
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and message in err[0], err
    assert not list(tmp_path.iterdir())
    # The Python API says the same.
    text = f"""
name: bad
start: {{joint_positions: [0.1, -1.2, 1.4, -1.7, -1.5, 0.3]}}
target: !FixedTarget {{pose: {{position: [-0.5, 0.5, 0.2], rpy_deg: [180, 0, 0]}}}}
obstacles: [{entry}]
"""
    with pytest.raises(ScenarioError, match=message.split(":")[0].replace("[", r"\[")):
        load_scenario_text(text)
