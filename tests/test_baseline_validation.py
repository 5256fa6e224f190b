"""A baseline's controller entry out of its range is refused naming the
field, before anything is built: in Python (ScenarioError), on the command
line (one line, exit 2), and in a scenario file; every field of every
baseline config has a rule."""

import dataclasses
import math
import re
import typing

import pytest

from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import load_scenario, validate_scenario
from hjb_drake.benchmark.methods import make_method
from hjb_drake.cli import main
from hjb_drake.control.baselines import BASELINE_CONFIGS
from hjb_drake.control.baselines.validation import validate_baseline
from hjb_drake.loading import ScenarioError

# A value out of range for any field of each type: NaN passes every '<'
# check, -1 is below every count's minimum, a string names no frame and no
# option, a number is no flag.
_BAD_BY_TYPE = {
    float: math.nan,
    int: -1,
    str: "no_such_name",
    bool: 1,
    list[float]: [math.nan],
}


def _fields(config_type):
    hints = typing.get_type_hints(config_type)
    return [(f.name, hints[f.name]) for f in dataclasses.fields(config_type)]


_CASES = [
    (name, field, kind)
    for name, config_type in BASELINE_CONFIGS.items()
    for field, kind in _fields(config_type)
    if field != "gain"  # every controller's: validate_any_controller's
]


def test_the_defaults_pass():
    for config_type in BASELINE_CONFIGS.values():
        validate_baseline(config_type())


@pytest.mark.parametrize("method, field, kind", _CASES)
def test_every_field_has_a_rule(method, field, kind):
    config = BASELINE_CONFIGS[method]()
    setattr(config, field, _BAD_BY_TYPE[kind])
    with pytest.raises(ScenarioError, match=re.escape(f"controller.{field}")):
        validate_baseline(config)


@pytest.mark.parametrize(
    "config, message",
    [
        # What crashed inside the controller before (OMPL, STOMP):
        (
            BASELINE_CONFIGS["rrt_kdl"](edge_resolution=0.0),
            "controller.edge_resolution: must be a number in [0.0001, 1], got 0.0",
        ),
        (
            BASELINE_CONFIGS["rrt_kdl"](seed=-1),
            "controller.seed: must be a whole number in [0, 2147483646], got -1",
        ),
        (
            BASELINE_CONFIGS["stomp"](num_waypoints=2),
            "controller.num_waypoints: must be a whole number in [3, 1000], got 2",
        ),
        (
            BASELINE_CONFIGS["drake_diffik"](end_effector_frame="hand"),
            "controller.end_effector_frame: no frame 'hand' in the arm model",
        ),
        # What ran silently before:
        (
            BASELINE_CONFIGS["rrt_kdl"](planning_time=-1.0),
            "controller.planning_time: must be a number in (0, 3600], got -1.0",
        ),
        (
            BASELINE_CONFIGS["rrt_kdl"](planning_checks=-5),
            "controller.planning_checks: must be a whole number in [0, 100000000], got -5",
        ),
        (
            BASELINE_CONFIGS["stomp"](noise_std=[0.3, 0.3]),
            "controller.noise_std: expected 1 or 6 numbers",
        ),
        (
            BASELINE_CONFIGS["rnn"](safety_distance=0.2),
            (
                "controller.safety_distance: must be a number in [0, 0.15) (less "
                "than controller.influence_distance), got 0.2"
            ),
        ),
        (
            BASELINE_CONFIGS["drake_diffik"](
                acceleration_limits=[10.0, -1.0] + [1.0] * 4
            ),
            "controller.acceleration_limits[1]: must be a number in [0.001, 1000], got -1.0",
        ),
        (
            BASELINE_CONFIGS["drake_diffik"](stuck_scaling=1.0),
            "controller.stuck_scaling: must be a number in [0, 1), got 1.0",
        ),
        (
            BASELINE_CONFIGS["adp"](r_diag=[1.0] * 5),
            "controller.r_diag: expected 6 numbers, got 5",
        ),
    ],
)
def test_run_scenario_refuses_the_field(config, message):
    scenario = load_scenario("scenarios.yaml", "regulation_obstacle")
    scenario.controller = config
    with pytest.raises(ScenarioError, match=re.escape(message)):
        run_scenario(scenario)


def test_values_in_range_pass():
    scenario = load_scenario("scenarios.yaml", "regulation")
    for config in (
        BASELINE_CONFIGS["stomp"](noise_std=[0.2], num_waypoints=3, max_iterations=0),
        BASELINE_CONFIGS["drake_diffik"](acceleration_limits=[], stuck_scaling=0.0),
        BASELINE_CONFIGS["drake_diffik"](end_effector_frame="wrist_3_link"),
        BASELINE_CONFIGS["drake_diffik_collision"](collision_horizon=0.0),
        BASELINE_CONFIGS["rrt_kdl"](edge_resolution=1.0, ik_attempts=0),
    ):
        scenario.controller = config
        validate_scenario(scenario)


def test_every_benchmark_method_passes():
    for name in BASELINE_CONFIGS:
        validate_baseline(make_method(name, gain=3.0).config)


@pytest.mark.parametrize(
    "override, message",
    [
        (
            "controller=!RrtKdlConfig {edge_resolution: 0.0}",
            "controller.edge_resolution: must be a number in [0.0001, 1], got 0.0",
        ),
        (
            "controller=!StompConfig {num_waypoints: 1}",
            "controller.num_waypoints: must be a whole number in [3, 1000], got 1",
        ),
        (
            "controller=!DrakeDiffIkCollisionConfig {safety_distance: 0.2}",
            "(less than controller.influence_distance)",
        ),
    ],
)
def test_the_command_line_says_it_in_one_line(tmp_path, capsys, override, message):
    out = tmp_path / "out"
    code = main(["run", "regulation", "--set", override, "--output-dir", str(out)])
    captured = capsys.readouterr()
    assert code == 2
    (line,) = captured.err.strip().splitlines()
    assert message in line and line.startswith("error:")
    assert "Traceback" not in captured.out + captured.err
    assert not out.exists()


def test_a_scenario_file_names_the_field(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(
        "bad:\n"
        "  duration: 1.0\n"
        "  controller: !SvfClikConfig {priority_distance: 0.3}\n"
        "  target: !FixedTarget\n"
        "    pose: {position: [-0.5, 0.5, 0.2], quaternion_xyzw: [0, 0, 0, 1]}\n"
    )
    with pytest.raises(
        ScenarioError,
        match=r"controller\.priority_distance: must be a number in \[0, 0\.15\) \(less",
    ):
        load_scenario(str(path), "bad")
