"""Bad input, and what the user sees: a ScenarioError naming the file and
field, a preflight refusal before anything is simulated, exit code 2 with a
one-line message from ``hjb-drake run``, or, at run time, a zero command and
the fault flag while the simulation goes on."""

import re
import signal
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest
from helpers import read_until_progress, start_interruptible
from pydrake.systems.analysis import Simulator

from hjb_drake.apps.episode.outputs import episode_output_files
from hjb_drake.apps.episode.plots import make_episode_figure
from hjb_drake.apps.episode.preflight import (
    PreflightError,
    StartConfigurationError,
    TargetInCollisionError,
    run_preflight,
)
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import load_scenario, validate_scenario
from hjb_drake.apps.warehouse.config import Blackout
from hjb_drake.apps.warehouse.run import run_warehouse
from hjb_drake.apps.warehouse.scenario import (
    load_warehouse_scenario,
    validate_warehouse_scenario,
)
from hjb_drake.cli import main
from hjb_drake.cli.common import EPISODE_SET_EXAMPLE, WAREHOUSE_SET_EXAMPLE
from hjb_drake.cli.overrides import apply_overrides
from hjb_drake.loading import ScenarioError
from hjb_drake.model.ik import UnreachableTargetError
from hjb_drake.output_files import file_stem, write_atomically
from hjb_drake.progress import Progress
from hjb_drake.scenario_files import scenario_names
from hjb_drake.sim.configs import SphereObstacle
from hjb_drake.systems import HjbController

START = [0, -1.57, 1.57, -1.57, -1.57, 0]
BASE = f"""
case:
  plant: {{driver: !IdealVelocityDriver {{}}}}
  duration: 0.2
  start: {{joint_positions: {START}}}
  target: !FixedTarget
    pose: {{position: [-0.5, 0.5, 0.2], quaternion_xyzw: [0, 1, 0, 0]}}
"""


def _with(extra: str, base: str = BASE) -> str:
    """`base` with the scenario fields of `extra` in place of its own (a key
    given twice is refused, so an override replaces the entry)."""
    keys = {
        line.split(":")[0].strip()
        for line in extra.splitlines()
        if line.startswith("  ") and not line.startswith("   ")
    }
    kept, dropping = [], False
    for line in base.splitlines():
        if line.startswith("  ") and not line.startswith("   "):
            dropping = line.split(":")[0].strip() in keys
        elif not line.startswith("   "):
            dropping = False
        if not dropping:
            kept.append(line)
    return "\n".join(kept) + "\n" + extra


def _write(tmp_path, text, name="scenario.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


@pytest.mark.parametrize(
    "line, field, expected",
    [
        ("  duration: abc\n", "scenario.duration", "expected a number"),
        ("  random_seed: 0.5\n", "scenario.random_seed", "expected an integer"),
        ("  plant: kinematic\n", "scenario.plant", "expected a mapping"),
        ("  controller: [1, 2]\n", "scenario.controller", "expected a mapping"),
        ("  tool_offset: [a, 0, 0]\n", "scenario.tool_offset[0]", "a number"),
        ("  tool_offset: 0.1\n", "scenario.tool_offset", "expected a list"),
        ("  allow_unreachable_target: [yes]\n", "allow_unreachable_target", "true"),
        ("  obstacles: {}\n", "scenario.obstacles", "expected a list, got a mapping"),
        ("  obstacles: [3]\n", r"scenario.obstacles[0]", "expected a mapping"),
        ("  obstacles: [ball]\n", r"scenario.obstacles[0]", "expected a mapping"),
        ("  obstacles:\n", "scenario.obstacles", "no value"),
        ("  obstacles: [{center: [0, 0, 0]}, 7]\n", "obstacles[1]", "mapping"),
    ],
)
def test_wrong_types_name_file_and_field(tmp_path, line, field, expected):
    path = _write(tmp_path, _with(line))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, "case")
    message = str(info.value)
    assert str(path) in message and field in message and expected in message


def test_an_empty_obstacle_list_is_no_obstacles(tmp_path):
    assert load_scenario(_write(tmp_path, _with("  obstacles: []\n")), "case")
    assert not load_scenario(_write(tmp_path, BASE), "case").obstacles


@pytest.mark.parametrize(
    "line, field",
    [
        ("  controller: {r_diag: [1, 1, 1, 1, 1, 0]}\n", "controller.r_diag"),
        ("  controller: {r_diag: [1, 1, 1, -1, 1, 1]}\n", "controller.r_diag"),
        ("  controller: {q_diag: [0, 1, 1, 1, 1, 1]}\n", "controller.q_diag"),
        ("  controller: {q_diag: [1, 1, 1, 1, 1, .nan]}\n", "controller.q_diag"),
        ("  controller: {q_diag: [1, 1, 1, 1, 1, .inf]}\n", "controller.q_diag"),
        ("  controller: {gain: 0}\n", "controller.gain"),
        ("  singularity_threshold: -1\n", "singularity_threshold"),
    ],
)
def test_gains_must_be_positive(tmp_path, line, field):
    path = _write(tmp_path, _with(line))
    with pytest.raises(ScenarioError, match=field.replace(".", r"\.")) as info:
        load_scenario(path, "case")
    assert str(path) in str(info.value)


@pytest.mark.parametrize(
    "quaternion", ["[.nan, 1, 0, 0]", "[0, .inf, 0, 0]", "[0, 0, 0, 0]"]
)
def test_bad_quaternion_names_the_field(tmp_path, quaternion):
    path = _write(tmp_path, BASE.replace("[0, 1, 0, 0]", quaternion))
    with pytest.raises(ScenarioError, match=r"target\.pose\.quaternion_xyzw"):
        load_scenario(path, "case")


def _scenario(tmp_path, extra=""):
    return load_scenario(_write(tmp_path, _with(extra)), "case")


def test_start_outside_the_joint_limits_is_refused(tmp_path, kinematics):
    upper = kinematics.position_limits()[1]
    start = list(START)
    start[2] = float(upper[2]) + 0.1
    scenario = _scenario(tmp_path)
    scenario.start.joint_positions = start
    with pytest.raises(StartConfigurationError, match="joint 3: .* not in"):
        run_preflight(scenario, kinematics)


def _ball_at(point, radius=0.05):
    return SphereObstacle(name="ball", center=[float(x) for x in point], radius=radius)


def test_start_in_collision_is_refused_unless_allowed(tmp_path, kinematics):
    scenario = _scenario(tmp_path)
    scenario.obstacles = [_ball_at(kinematics.pose(np.array(START, float))[:3])]
    with pytest.raises(StartConfigurationError, match="start configuration is in coll"):
        run_preflight(scenario, kinematics)
    scenario.allow_start_in_collision = True
    # Allowed, it is a note, not a Python warning: the scenario said so.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        preflight = run_preflight(scenario, kinematics)
    assert any(
        re.search(r"in collision: .* mm inside obstacle 'ball'", m)
        for m in preflight.messages
    ), preflight.messages


def test_target_inside_an_obstacle_is_refused_unless_allowed(tmp_path, kinematics):
    scenario = _scenario(tmp_path)
    scenario.obstacles = [_ball_at([-0.5, 0.5, 0.2])]
    with pytest.raises(TargetInCollisionError, match=r"is \d+\.\d mm inside obstacle"):
        run_preflight(scenario, kinematics)
    scenario.allow_target_in_collision = True
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        preflight = run_preflight(scenario, kinematics)
    assert preflight.reachable
    assert any("at the target pose" in m for m in preflight.messages)
    # A ball beside the arm's path, clear of start and goal, passes.
    scenario.allow_target_in_collision = False
    scenario.obstacles = [_ball_at([0.6, -0.6, 0.9])]
    assert not run_preflight(scenario, kinematics).messages


def test_singular_start_warns(tmp_path, kinematics):
    scenario = _scenario(tmp_path)
    # Elbow straight (q3 = 0): J loses rank.
    scenario.start.joint_positions = [0.3, -1.2, 0.0, -1.6, -1.5, 0.2]
    with pytest.warns(UserWarning, match="near a singularity: smallest singular"):
        preflight = run_preflight(scenario, kinematics)
    assert preflight.start_singular_value < 1e-6
    # A regular start is quiet.
    assert (
        _scenario(tmp_path)
        and run_preflight(_scenario(tmp_path), kinematics).start_singular_value
        > scenario.singularity_threshold
    )


def test_preflight_errors_are_value_errors():
    for error in (StartConfigurationError, TargetInCollisionError):
        assert issubclass(error, PreflightError) and issubclass(error, ValueError)
    assert issubclass(UnreachableTargetError, ValueError)


def _one_line_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, f"expected a one-line message, got: {err!r}"
    assert lines[0].startswith("error: ")
    return lines[0]


@pytest.mark.parametrize(
    "extra, named",
    [
        ("  obstacles: [{center: [-0.5, 0.5, 0.2]}]\n", "allow_target_in_collision"),
        ("  start: {joint_positions: [0, -1.57, 9, -1.57, -1.57, 0]}\n", "joint 3"),
        ("  obstacles: {}\n", "scenario.obstacles"),
        ("  duration: soon\n", "scenario.duration"),
        ("  controller: {r_diag: [1, 1, 1, 1, 1, 0]}\n", "controller.r_diag"),
        (
            "  command_stage: {acceleration_limits: [1, 1, 1, 1, 1, 0]}\n",
            "command_stage.acceleration_limits",
        ),
        ("  command_stage: {jerk_limits: [1, 2]}\n", "command_stage.jerk_limits"),
        ("  command_stage: {latency_periods: 9}\n", "command_stage.latency_periods"),
        ("  command_stage: {acceleration: 2}\n", "command_stage.acceleration"),
        (
            "  command_stage: {following_error_limit: -0.1}\n",
            "command_stage.following_error_limit",
        ),
    ],
    ids=[
        "target_in_obstacle",
        "start_outside_limits",
        "obstacle_map",
        "type",
        "R",
        "stage_acceleration",
        "stage_jerk",
        "stage_latency",
        "stage_unknown_field",
        "stage_following_error",
    ],
)
def test_run_exits_2_with_one_line(tmp_path, capsys, extra, named):
    path = _write(tmp_path, _with(extra))
    out = tmp_path / "out"
    assert main(["run", f"{path}:case", "--output-dir", str(out)]) == 2
    message = _one_line_error(capsys.readouterr().err)
    assert named in message
    assert not out.exists()


def test_run_of_an_unreachable_target_exits_2(tmp_path, capsys):
    path = _write(tmp_path, BASE.replace("[-0.5, 0.5, 0.2]", "[2.0, 0.0, 0.5]"))
    assert main(["run", f"{path}:case", "--output-dir", str(tmp_path / "o")]) == 2
    assert "not reachable" in _one_line_error(capsys.readouterr().err)


# ---------------------------------------------------------------------------
# A scenario changed in Python is validated by run_scenario / run_warehouse
# as a loaded one is: a ScenarioError naming the field, before anything runs.


def _set(obj, dotted: str, value):
    *parents, name = dotted.split(".")
    for parent in parents:
        obj = getattr(obj, parent)
    setattr(obj, name, value)


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("duration", -1.0, "duration: must be a number in (0, 1e+06] s, got -1.0"),
        ("duration", float("nan"), "duration: must be a number in (0, 1e+06] s"),
        ("duration", 0.008, "duration: must be longer than one control_period"),
        ("duration", 1e5, "set allow_long_duration: true"),
        (
            "duration",
            1e9,
            "duration: must be a number in (0, 1e+06] s, got 1000000000.0",
        ),
        ("control_period", 0.0, "control_period: must be a number in [0.001, 0.1] s"),
        ("control_period", 1e-6, "control_period: must be a number in [0.001, 0.1] s"),
        ("controller.gain", -1.0, "controller.gain: must be a number in (0, 1000]"),
        ("controller.gain", float("nan"), "controller.gain: must be a number in"),
        ("controller.law", "hjb_avoidd", "controller.law: no longer a field"),
        ("controller.period", 0.0, "controller.period: no longer a field"),
        ("durration", 3.0, "durration: unknown field (known: name,"),
        (
            "command_stage.velocity_limits",
            [1.0] * 5,
            "command_stage.velocity_limits: expected 6 numbers",
        ),
        (
            "command_stage.position_margin",
            -0.1,
            "command_stage.position_margin: must be a number in [0, 0.5] rad",
        ),
        (
            "command_stage.following_error_limit",
            float("inf"),
            "command_stage.following_error_limit: must be a number in [0.0001, 6.3] rad",
        ),
        (
            "command_stage.following_error_limit",
            True,
            "command_stage.following_error_limit: must be a number in [0.0001, 6.3] rad",
        ),
        # A traceback from numpy's seeding before:
        (
            "random_seed",
            -1,
            "random_seed: must be a whole number in [0, 2147483646], got -1",
        ),
        ("random_seed", 1.5, "random_seed: must be a whole number in"),
        # Passed a '< 0' check (NaN) or went unchecked without a freeze time:
        (
            "faults.target_freeze_duration",
            float("nan"),
            "faults.target_freeze_duration: must be a number in [0, 1e+06] s",
        ),
        (
            "faults.command_latency_steps",
            2.5,
            "faults.command_latency_steps: must be a whole number in [0, 1000]",
        ),
        # Values of the wrong kind set in Python (a file's are typed on
        # loading): an AttributeError deep in the checks, or kept silently.
        ("obstacles", [float("nan")], "obstacles[0]: expected one of SphereObstacle"),
        (
            "controller",
            SphereObstacle(),
            "controller: expected one of HjbReachConfig, HjbConfig",
        ),
        ("allow_unreachable_target", 1, "allow_unreachable_target: expected true"),
        ("plant.driver.gravity_compensation", "no", "gravity_compensation: expected"),
        # A Drake assertion from SceneGraph's distance query before:
        (
            "obstacles",
            [SphereObstacle(center=[1e300, 0.0, 0.0], radius=1e300)],
            "obstacles[0].center[0]: must be a number in [-100, 100] m",
        ),
        (
            "obstacles",
            [SphereObstacle(center=[0.5, 0.0, 0.5], velocity=[0.0, 1e4, 0.0])],
            "obstacles[0].velocity[1]: must be a number in [-10, 10] m/s",
        ),
    ],
)
def test_run_scenario_validates_a_scenario_changed_in_python(field, value, message):
    scenario = load_scenario("scenarios.yaml", "regulation")
    _set(scenario, field, value)
    with pytest.raises(ScenarioError, match=re.escape(message)):
        run_scenario(scenario)


@pytest.mark.parametrize(
    "arguments, message",
    [
        # Ran as if not given before (Drake ignores a rate <= 0; a settle
        # time <= 0 stops nothing; a bad LCM URL prints and publishes nothing).
        ({"realtime_rate": -1.0}, "realtime_rate: must be a positive number"),
        ({"realtime_rate": float("nan")}, "realtime_rate: must be a positive number"),
        ({"stop_when_settled": 0.0}, "stop_when_settled: must be a positive number"),
        ({"meldis": "bogus://x"}, "meldis: 'bogus://x' is no LCM URL"),
    ],
)
def test_run_scenario_refuses_a_bad_argument(arguments, message):
    scenario = load_scenario("scenarios.yaml", "regulation")
    scenario.duration = 0.1
    with pytest.raises(ValueError, match=re.escape(message)):
        run_scenario(scenario, **arguments)


def test_a_bad_meldis_url_exits_2(tmp_path, capsys):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as stop:
        main(["run", "regulation", "--meldis", "bogus://x", "--output-dir", str(out)])
    assert stop.value.code == 2
    assert "--meldis: 'bogus://x' is no LCM URL" in capsys.readouterr().err
    assert not out.exists()


def test_a_circle_phase_that_is_not_finite_is_refused():
    # (A Drake assertion from the preflight IK's constraint bounds before.)
    scenario = load_scenario("scenarios.yaml", "tracking_circle")
    scenario.target.phase = float("nan")
    with pytest.raises(
        ScenarioError,
        match=re.escape("target.phase: must be a number in [-100, 100] rad, got nan"),
    ):
        run_scenario(scenario)


def test_a_long_duration_runs_when_allowed():
    # (Validated only: an hour and more is not simulated in a test.)
    scenario = load_scenario("scenarios.yaml", "regulation")
    scenario.duration = 7200.0
    with pytest.raises(ScenarioError, match="allow_long_duration"):
        validate_scenario(scenario)
    scenario.allow_long_duration = True
    validate_scenario(scenario)


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("duration", -1.0, "duration: must be a number in (0, 1e+06] s, got -1.0"),
        ("control_period", 0.5, "control_period: must be a number in [0.001, 0.1]"),
        ("controller.gain", 0.0, "controller.gain: must be a number in (0, 1000]"),
        ("table.item_heigth", 0.1, "table.item_heigth: unknown field"),
        (
            "command_stage.acceleration_limits",
            [float("inf")] * 6,
            "command_stage.acceleration_limits: not finite",
        ),
        # NaN compares false with everything: these passed a `< 0` check.
        (
            "camera.latency",
            float("nan"),
            "camera.latency: must be a number in [0, 10] s",
        ),
        (
            "camera.position_noise_std",
            float("nan"),
            "camera.position_noise_std: must be a number in [0, 1] m",
        ),
        (
            "supervisor.approach_height",
            float("nan"),
            "supervisor.approach_height: must be a number in [0, 1] m",
        ),
        (
            "table.item_height",
            True,
            "table.item_height: must be a number in [0.001, 1] m",
        ),
        ("supervisor.home", [0.5, 0.0], "supervisor.home: expected 3 numbers, got 2"),
        # Unchecked before (ran with them, or a traceback from numpy):
        ("estimator.stale_timeout", float("nan"), "estimator.stale_timeout: must be"),
        (
            "estimator.acceleration_noise_std",
            -1.0,
            "estimator.acceleration_noise_std: must be a number in [0, 100]",
        ),
        ("supervisor.carry_height", float("inf"), "supervisor.carry_height: must be"),
        ("supervisor.max_grasp_attempts", 1.5, "max_grasp_attempts: must be a whole"),
        ("camera.random_seed", -1, "camera.random_seed: must be a whole number in"),
        ("random_seed", -1, "random_seed: must be a whole number in [0,"),
        (
            "table.grasp_quaternion_wxyz",
            [0.0, 0.0, 0.0, 0.0],
            "table.grasp_quaternion_wxyz",
        ),
        # The conveyor section is checked in a table scene too.
        ("conveyor.reach_window", [0.5], "conveyor.reach_window: expected 2 numbers"),
        ("conveyor.lateral_offsets", 0.1, "conveyor.lateral_offsets: expected a list"),
        ("conveyor.first_spawn_time", float("nan"), "conveyor.first_spawn_time: must"),
        (
            "camera.blackouts",
            [Blackout(start=2.0, end=1.0)],
            "camera.blackouts[0]: ends (1.0) before it starts (2.0)",
        ),
    ],
)
def test_run_warehouse_validates_a_scenario_changed_in_python(field, value, message):
    scenario = load_warehouse_scenario("warehouse.yaml", "table_pick")
    _set(scenario, field, value)
    with pytest.raises(ScenarioError, match=re.escape(message)):
        run_warehouse(scenario)


@pytest.mark.parametrize("command", ["run", "pick"])
def test_a_duration_of_one_control_period_exits_2(tmp_path, capsys, command):
    name = "regulation" if command == "run" else "table_pick"
    out = tmp_path / "out"
    arguments = [command, name, "--plant", "kinematic", "--duration", "0.001"]
    assert main([*arguments, "--output-dir", str(out)]) == 2
    message = _one_line_error(capsys.readouterr().err)
    assert "duration: must be longer than one control_period" in message
    assert not out.exists()


@pytest.mark.parametrize(
    "command, override, message",
    [
        ("pick", "estimator.stale_timeout=-1", "estimator.stale_timeout: must be"),
        ("pick", "conveyor.reach_window=[0.5]", "conveyor.reach_window: expected 2"),
        ("run", "random_seed=-1", "random_seed: must be a whole number in [0,"),
        ("run", "faults.target_freeze_duration=.nan", "target_freeze_duration: must"),
    ],
)
def test_a_field_out_of_range_exits_2(tmp_path, capsys, command, override, message):
    name = "regulation" if command == "run" else "table_pick"
    if override.startswith("conveyor."):
        # (table_pick does not read conveyor.*: test_newcomer.py.)
        name = "conveyor_pick"
    out = tmp_path / "out"
    arguments = [command, name, "--set", override, "--output-dir", str(out)]
    assert main(arguments) == 2
    assert message in _one_line_error(capsys.readouterr().err)
    assert not out.exists()


# ---------------------------------------------------------------------------
# Files that are no scenario file: one line naming the file (and the line,
# where YAML gives one), exit 2, through run and list; ScenarioError through
# load_scenario.


def _bad_file(tmp_path, kind):
    path = tmp_path / f"{kind}.yaml"
    if kind == "binary":
        path.write_bytes(bytes(range(256)) * 4)
    elif kind == "directory":
        path.mkdir()
    elif kind == "empty":
        path.write_text("")
    elif kind == "list":
        path.write_text("- a\n- b\n")
    elif kind == "syntax":
        path.write_text("case:\n  duration: [1, 2\n  x: 1\n")
    elif kind == "duplicate":
        path.write_text("case:\n  duration: 1\n  duration: 2\n")
    return path


BAD_FILES = {
    "binary": "not a text (UTF-8) file: byte 128 is 0x80",
    "directory": "a directory, not a scenario file",
    "empty": "empty: no scenario in it",
    "list": "the file must be a mapping",
    "syntax": ".yaml:3:4: not valid YAML: expected ',' or ']'",
    "duplicate": ".yaml:3:3: not valid YAML: duplicate key 'duration'",
}


@pytest.mark.parametrize("kind", BAD_FILES)
@pytest.mark.parametrize("command", ["run", "list"])
def test_a_file_that_is_no_scenario_file_exits_2(tmp_path, capsys, kind, command):
    path = _bad_file(tmp_path, kind)
    out = tmp_path / "out"
    arguments = [command, str(path)]
    if command == "run":
        arguments += ["--output-dir", str(out)]
    assert main(arguments) == 2
    message = _one_line_error(capsys.readouterr().err)
    assert str(path) in message and BAD_FILES[kind] in message
    assert not out.exists()


@pytest.mark.parametrize("kind", BAD_FILES)
def test_load_scenario_refuses_a_file_that_is_no_scenario_file(tmp_path, kind):
    path = _bad_file(tmp_path, kind)
    with pytest.raises(ScenarioError, match=re.escape(BAD_FILES[kind])):
        load_scenario(path, "case")


def test_a_merged_key_may_be_overridden(tmp_path):
    # (Not a duplicate: `<<` merges a mapping whose keys the entry overrides.)
    path = _write(
        tmp_path,
        BASE.replace("case:", "case: &case") + "other:\n  <<: *case\n  duration: 0.3\n",
    )
    assert load_scenario(path, "other").duration == 0.3
    assert load_scenario(path, "case").duration == 0.2


def test_a_file_of_one_named_scenario_runs_without_its_name(tmp_path):
    path = _write(tmp_path, BASE)
    assert load_scenario(path).name == "case"


def test_a_name_on_a_file_of_one_unnamed_scenario_says_so(tmp_path):
    path = _write(tmp_path, textwrap.dedent(BASE).replace("case:\n", "", 1))
    path.write_text(textwrap.dedent(path.read_text()))
    assert load_scenario(path).duration == 0.2
    with pytest.raises(ScenarioError, match="one scenario, not named ones"):
        load_scenario(path, "case")


def test_several_scenarios_without_a_name_are_listed(tmp_path, capsys):
    path = _write(tmp_path, BASE + BASE.replace("case:", "other:"))
    assert main(["run", str(path)]) == 2
    message = _one_line_error(capsys.readouterr().err)
    assert "holds 2 scenarios" in message and "case, other" in message


@pytest.mark.parametrize(
    "command, spec, message",
    [
        ("run", "warehouse.yaml", "holds warehouse scenarios, not episode ones"),
        ("pick", "scenarios.yaml:regulation", "run them with `hjb-drake run`"),
        ("pick", "warehouse.yaml", "holds 2 scenarios: name one"),
    ],
)
def test_the_wrong_kind_or_no_name_says_what_to_do(capsys, command, spec, message):
    assert main([command, spec]) == 2
    assert message in _one_line_error(capsys.readouterr().err)


def test_warnings_print_once_as_one_line_and_poses_as_a_file_writes_them(
    tmp_path, capsys
):
    out = tmp_path / "out"
    arguments = ["run", "regulation_obstacle", "--plant", "kinematic"]
    arguments += ["--set", "controller=!HjbAvoidConfig {}", "--set", "duration=2"]
    assert main([*arguments, "--output-dir", str(out)]) == 0
    captured = capsys.readouterr()
    assert "UserWarning" not in captured.out + captured.err
    warnings_ = [line for line in captured.out.splitlines() if "warning:" in line]
    assert len(warnings_) == len(set(warnings_)) == 2
    assert all(line.startswith("warning: regulation_obstacle: ") for line in warnings_)
    # The pose as the scenario file writes it.
    assert "{position: [-0.050, -0.200, 0.400], quaternion_xyzw: [" in captured.out
    # The start's clearance apart from the run's, and hjb_avoid's status.
    lines = captured.out.splitlines()
    start = next(line for line in lines if line.startswith("clearance at the start"))
    assert start.endswith("IN COLLISION at the start")
    after = next(line for line in lines if line.startswith("minimum clearance after"))
    assert "COLLISION" not in after
    assert any(line.startswith("hjb_avoid: ended ") for line in lines)


# ---------------------------------------------------------------------------
# --set: a value of the wrong shape is refused as in a file, an empty value
# by name.


@pytest.mark.parametrize(
    "override, message",
    [
        ("obstacles=ball", "--set obstacles=ball: expected a list, got str 'ball'"),
        (
            "obstacles=[{center: [0.5, 0.2, 0.3]}, 7]",
            "obstacles[1]: expected a mapping",
        ),
        ("target.pose.position=abc", "target.pose.position=abc: expected a list"),
        ("duration=soon", "--set duration=soon: expected a number"),
        ("controller.gain=", "--set controller.gain=: no value"),
        ("controller.gian=1", "--set controller.gian=1: unknown field (known: gains,"),
    ],
)
def test_a_set_value_of_the_wrong_shape_exits_2(tmp_path, capsys, override, message):
    out = tmp_path / "out"
    arguments = ["run", "regulation", "--set", override, "--output-dir", str(out)]
    assert main(arguments) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert message in line
    # Only the schema's fields are named as known (no ClassVar).
    assert "handles_any_obstacle" not in line
    assert not out.exists()


def test_wait_without_meshcat_exits_2(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "regulation", "--wait", "--output-dir", str(out)]) == 2
    assert "--wait needs --meshcat" in _one_line_error(capsys.readouterr().err)
    assert not out.exists()


@pytest.mark.parametrize(
    "example, kind",
    [(EPISODE_SET_EXAMPLE, "episode"), (WAREHOUSE_SET_EXAMPLE, "warehouse")],
)
def test_the_set_examples_of_the_help_apply_to_every_packaged_scenario(example, kind):
    overrides = example.replace("--set ", "").split()
    filename = "scenarios.yaml" if kind == "episode" else "warehouse.yaml"
    load = load_scenario if kind == "episode" else load_warehouse_scenario
    validate = validate_scenario if kind == "episode" else validate_warehouse_scenario
    for name in scenario_names(filename):
        apply_overrides(load(filename, name), overrides, validate)


# ---------------------------------------------------------------------------
# Output paths: checked before the run, names kept inside --output-dir,
# files written whole.


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--output-dir", "{file}"], "--output-dir {file}: is a file, not a directory"),
        (["--html", "{dir}"], "--html {dir}: is a directory, not a file"),
        (["--plot", "{dir}"], "--plot {dir}: is a directory, not a file"),
        (["--html", "{file}/x.html"], "{file} is a file, not a directory"),
    ],
    ids=["output_dir_is_a_file", "html_is_a_dir", "plot_is_a_dir", "under_a_file"],
)
def test_an_output_path_that_cannot_be_written_exits_2_before_the_run(
    tmp_path, capsys, monkeypatch, flags, message
):
    (tmp_path / "a_file").write_text("")
    (tmp_path / "a_dir").mkdir()
    names = {"file": str(tmp_path / "a_file"), "dir": str(tmp_path / "a_dir")}
    flags = [flag.format(**names) for flag in flags]
    simulated = []
    monkeypatch.setattr(
        "hjb_drake.cli.common.run_scenario", lambda *a, **k: simulated.append(1)
    )
    out = ["--output-dir", str(tmp_path / "out")] if "--output-dir" not in flags else []
    assert main(["run", "regulation", "--plant", "kinematic", *out, *flags]) == 2
    assert message.format(**names) in _one_line_error(capsys.readouterr().err)
    assert not simulated


def test_a_pick_output_dir_that_is_a_file_exits_2(tmp_path, capsys):
    (tmp_path / "a_file").write_text("")
    arguments = ["pick", "table_pick", "--output-dir", str(tmp_path / "a_file")]
    assert main(arguments) == 2
    assert "is a file, not a directory" in _one_line_error(capsys.readouterr().err)


# A folder no file can be made in, even by root (os.access says yes to root
# everywhere; these machines run the tests as root).
_UNWRITABLE = Path("/proc")


@pytest.mark.skipif(not _UNWRITABLE.is_dir(), reason="needs Linux's /proc")
@pytest.mark.parametrize(
    "arguments, flag",
    [
        (["run", "regulation", "--html", str(_UNWRITABLE / "r.html")], "--html"),
        (["run", "regulation", "--plot", str(_UNWRITABLE / "r.png")], "--plot"),
        (
            ["pick", "table_pick", "--output-dir", str(_UNWRITABLE / "o")],
            "--output-dir",
        ),
        (["schema", "--output", str(_UNWRITABLE / "schema.md")], "--output"),
        (["diagram", "--output-dir", str(_UNWRITABLE / "d")], "--output-dir"),
    ],
)
def test_an_output_that_cannot_be_written_exits_2_before_anything_runs(
    tmp_path, capsys, monkeypatch, arguments, flag
):
    monkeypatch.chdir(tmp_path)
    assert main(arguments) == 2
    captured = capsys.readouterr()
    assert _one_line_error(captured.err).startswith(f"error: {flag} ")
    assert "wrote" not in captured.out and not list(tmp_path.iterdir())


@pytest.mark.parametrize("name", ["../escaped", "../../x/y", "/abs/path", ".hidden"])
def test_a_scenario_name_stays_a_file_name_inside_the_output_dir(tmp_path, name):
    out = tmp_path / "deep" / "out"
    paths = episode_output_files(out, name)
    for path in paths.values():
        assert path.parent == out and not path.name.startswith(".")
    assert file_stem(name) and "/" not in file_stem(name)


def test_a_failed_write_leaves_no_half_file(tmp_path):
    target = tmp_path / "replay.html"
    target.write_text("the previous replay")

    def fails(temporary):
        temporary.write_text("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        write_atomically(target, fails)
    assert target.read_text() == "the previous replay"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["replay.html"]
    write_atomically(target, lambda temporary: temporary.write_text("new"))
    assert target.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["replay.html"]


# ---------------------------------------------------------------------------
# Non-finite input at run time: every input port of the HJB controller.

Q0 = np.array([0.1, -1.2, 1.4, -1.7, -1.5, 0.3])


def _good_inputs(kinematics):
    return {
        "estimated_state": np.concatenate([Q0, np.zeros(6)]),
        "desired_pose": kinematics.pose(Q0 + 0.1),
        "desired_twist": np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0]),
        "collision_cost": np.array([0.1]),
    }


CORRUPTIONS = [
    ("estimated_state", 2, np.nan),
    ("estimated_state", 9, np.inf),
    ("desired_pose", 0, np.nan),
    ("desired_pose", 4, -np.inf),
    ("desired_twist", 3, np.nan),
    ("desired_twist", 0, np.inf),
    ("collision_cost", 0, np.nan),
    ("collision_cost", 0, np.inf),
]


@pytest.mark.parametrize(
    "port, index, bad", CORRUPTIONS, ids=[f"{p}[{i}]={b}" for p, i, b in CORRUPTIONS]
)
def test_each_input_port_non_finite_gives_zero_and_fault_and_goes_on(
    kinematics, port, index, bad
):
    controller = HjbController(kinematics, np.full(6, 10.0), np.ones(6), period=0.008)
    context = controller.CreateDefaultContext()
    inputs = _good_inputs(kinematics)
    for name, value in inputs.items():
        controller.GetInputPort(name).FixValue(context, value)
    simulator = Simulator(controller, context)
    command = controller.GetOutputPort("velocity_command")
    fault = controller.GetOutputPort("fault")
    simulator.AdvanceTo(0.02)
    assert fault.Eval(context)[0] == 0.0 and np.any(command.Eval(context) != 0.0)
    corrupted = inputs[port].copy()
    corrupted[index] = bad
    controller.GetInputPort(port).FixValue(context, corrupted)
    simulator.AdvanceTo(0.05)
    assert fault.Eval(context)[0] == 1.0
    assert np.array_equal(command.Eval(context), np.zeros(6))
    for name in ["pose_error", "value", "hjb_residual", "saturated"]:
        assert np.all(np.isfinite(controller.GetOutputPort(name).Eval(context)))
    # The simulation went on; with good input again the controller recovers.
    controller.GetInputPort(port).FixValue(context, inputs[port])
    simulator.AdvanceTo(0.08)
    assert fault.Eval(context)[0] == 0.0
    assert np.all(np.isfinite(command.Eval(context)))
    assert np.any(command.Eval(context) != 0.0)


# ---------------------------------------------------------------------------
# Progress: a bar on a terminal, plain periodic lines in a log.


def test_progress_off_a_terminal_prints_plain_lines(capsys):
    import io

    stream = io.StringIO()
    with Progress(10, stream=stream, interval=0.0) as progress:
        for _ in range(10):
            progress.update()
    lines = stream.getvalue().splitlines()
    assert lines and all("\r" not in line for line in lines)
    assert lines[-1].startswith("episodes: 10/10 (100 %)")
    quiet = io.StringIO()
    with Progress(10, stream=quiet, interval=3600.0) as progress:
        for _ in range(10):
            progress.update()
    # One line at the end, none in between.
    assert quiet.getvalue().count("\n") == 1


def test_a_target_too_fast_to_follow_warns_by_how_much():
    scenario = load_scenario("scenarios.yaml", "tracking_circle")
    assert not any("faster than the arm" in m for m in run_preflight(scenario).messages)
    scenario.target.angular_speed = 1000.0
    with pytest.warns(UserWarning, match=r"following it takes [\d.]+x the joint"):
        preflight = run_preflight(scenario)
    assert any("faster than the arm can follow" in m for m in preflight.messages)


def test_many_obstacles_give_one_legend_entry(tmp_path):
    scenario = load_scenario("scenarios.yaml", "regulation")
    scenario.plant.mode = "kinematic"
    scenario.duration = 0.1
    rng = np.random.default_rng(1)
    scenario.obstacles = [
        SphereObstacle(name=f"o{i}", center=list(c), radius=0.01)
        for i, c in enumerate(rng.uniform([1.0, 1.0, 1.0], [1.5, 1.5, 1.5], (200, 3)))
    ]
    figure = make_episode_figure(run_scenario(scenario))
    entries = max(
        len(axes.get_legend().get_texts()) for axes in figure.axes if axes.get_legend()
    )
    assert entries <= 8


def test_a_long_run_says_so_and_ctrl_c_keeps_what_was_done(tmp_path):
    out = tmp_path / "out"
    command = [
        str(Path(sys.executable).with_name("hjb-drake")),
        *("run", "regulation", "--plant", "kinematic", "--duration", "3000"),
        *("--output-dir", str(out)),
    ]
    process = start_interruptible(command)
    # The progress line comes once the run has taken a few seconds.
    read_until_progress(process)
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr
    assert "interrupted (Ctrl-C) at t = " in stdout
    assert "Traceback" not in stderr
    written = sorted(p.name for p in out.iterdir())
    assert written == ["regulation.html", "regulation.png", "regulation.scenario.yaml"]
