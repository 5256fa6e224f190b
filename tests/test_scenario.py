"""Scenario files: loading, validation, and the errors users see."""

import textwrap

import numpy as np
import pytest

from hjb_drake.apps.episode.preflight import run_preflight
from hjb_drake.apps.episode.scenario import (
    CircularTarget,
    FixedTarget,
    dump_scenario,
    load_scenario,
    load_scenario_text,
)
from hjb_drake.control.configs import HjbAvoidConfig, HjbConfig, HjbReachConfig
from hjb_drake.loading import ScenarioError
from hjb_drake.model.ik import UnreachableTargetError

NAMES = [
    "regulation",
    "regulation_obstacle",
    "regulation_obstacle_paper_target",
    "tracking_circle",
]


@pytest.mark.parametrize("name", NAMES)
def test_every_scenario_loads_and_round_trips(scenarios_file, name):
    scenario = load_scenario(scenarios_file, name)
    assert scenario.name == name
    again = load_scenario_text(dump_scenario(scenario))
    assert dump_scenario(again) == dump_scenario(scenario)


def test_file_colon_name_form(scenarios_file):
    scenario = load_scenario(f"{scenarios_file}:tracking_circle")
    assert isinstance(scenario.target, CircularTarget)
    assert scenario.target.radius == 0.2


def test_paper_values(scenarios_file):
    regulation = load_scenario(scenarios_file, "regulation")
    assert isinstance(regulation.target, FixedTarget)
    assert regulation.start.pose.position == [-0.7, 0.3, 0.65]
    assert regulation.target.pose.position == [-0.5, 0.5, 0.2]
    obstacle = load_scenario(scenarios_file, "regulation_obstacle")
    assert obstacle.obstacles[0].center == [-0.125, -0.175, 0.25]
    assert (obstacle.collision_cost.w, obstacle.collision_cost.k) == (5.0, 50.0)


def _write(tmp_path, text):
    path = tmp_path / "scenario.yaml"
    path.write_text(textwrap.dedent(text))
    return path


BASE = """
case:
  start: {joint_positions: [0, -1.57, 1.57, -1.57, -1.57, 0]}
  target: !FixedTarget
    pose: {position: [-0.5, 0.5, 0.2], quaternion_xyzw: [0, 1, 0, 0]}
"""


def test_unknown_field_names_file_and_field(tmp_path):
    path = _write(tmp_path, BASE + "  controller: {gains: default, q_diagonal: [1]}\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, "case")
    message = str(info.value)
    assert str(path) in message
    assert "controller.q_diagonal" in message
    path = _write(tmp_path, BASE + "  obstacles: [{center: [0, 0, 0], radious: 0.1}]\n")
    with pytest.raises(ScenarioError, match=r"obstacles\[0\]\.radious: unknown field"):
        load_scenario(path, "case")
    path = _write(tmp_path, BASE + "  durration: 3\n")
    with pytest.raises(ScenarioError, match=r"scenario\.durration"):
        load_scenario(path, "case")


def test_unknown_target_tag(tmp_path):
    path = _write(
        tmp_path,
        """
        case:
          start: {joint_positions: [0, -1.57, 1.57, -1.57, -1.57, 0]}
          target: !Spiral {radius: 1}
        """,
    )
    with pytest.raises(ScenarioError, match="unknown type !Spiral"):
        load_scenario(path, "case")


@pytest.mark.parametrize(
    "line, field",
    [
        ("  plant: {mode: kinematic}\n", "plant.mode: no longer a field: the plant"),
        ("  plant: {driver: !HydraulicDriver {}}\n", "unknown type !HydraulicDriver"),
        ("  plant: {driver: {kp: [1, 1, 1]}}\n", "plant.driver.kp"),
        ("  controller: {gains: fastest}\n", "controller.gains"),
        ("  controller: {r_diag: [1, 1, 1]}\n", "controller.r_diag"),
        ("  controller: {q_diag: [1, 1, 1, 1, 1, -1]}\n", "controller.q_diag"),
        ("  duration: -1\n", "duration"),
        ("  obstacles: [{center: [0, 0], radius: 0.1}]\n", "obstacles[0].center"),
        ("  plant: {time_step: 0.003}\n", "plant.time_step: no longer a field"),
        (
            "  plant: {multibody_plant: {time_step: 0.003}}\n",
            "plant.multibody_plant.time_step: must divide control_period",
        ),
    ],
)
def test_bad_values_name_the_field(tmp_path, line, field):
    path = _write(tmp_path, BASE + line)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, "case")
    assert field in str(info.value)
    assert str(path) in str(info.value)


def test_missing_file_and_name(tmp_path, scenarios_file):
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(tmp_path / "nope.yaml")
    with pytest.raises(ScenarioError, match="no scenario named 'nope'.*regulation"):
        load_scenario(scenarios_file, "nope")


def test_zero_quaternion_is_an_error(tmp_path):
    path = _write(tmp_path, BASE.replace("[0, 1, 0, 0]", "[0, 0, 0, 0]"))
    with pytest.raises(
        ScenarioError, match="target.pose.quaternion_xyzw has zero norm"
    ):
        load_scenario(path, "case")


def test_unnormalized_quaternion_warns_and_normalizes(tmp_path):
    path = _write(tmp_path, BASE.replace("[0, 1, 0, 0]", "[0, 2, 0, 0]"))
    with pytest.warns(UserWarning, match="norm 2"):
        scenario = load_scenario(path, "case")
    assert scenario.target.pose.quaternion_xyzw == [0, 2, 0, 0]


def test_both_orientations_is_an_error(tmp_path):
    path = _write(
        tmp_path,
        BASE.replace(
            "quaternion_xyzw: [0, 1, 0, 0]",
            "quaternion_xyzw: [0, 1, 0, 0], rpy_deg: [0, 0, 0]",
        ),
    )
    with pytest.raises(
        ScenarioError, match="exactly one of quaternion_xyzw and rpy_deg"
    ):
        load_scenario(path, "case")


def test_unreachable_target_is_refused_before_simulating(scenarios_file):
    scenario = load_scenario(scenarios_file, "regulation_obstacle_paper_target")
    scenario.allow_unreachable_target = False
    with pytest.raises(UnreachableTargetError, match="not reachable: best IK residual"):
        run_preflight(scenario)
    # Opting in turns it into a warning and a recorded note.
    scenario.allow_unreachable_target = True
    with pytest.warns(UserWarning, match="not reachable"):
        preflight = run_preflight(scenario)
    assert not preflight.reachable
    assert preflight.target_ik.residual > 0.05


def test_far_target_is_unreachable(tmp_path):
    path = _write(tmp_path, BASE.replace("[-0.5, 0.5, 0.2]", "[2.0, 0.0, 0.5]"))
    scenario = load_scenario(path, "case")
    with pytest.raises(UnreachableTargetError, match=r"position \d+\.\d mm"):
        run_preflight(scenario)


def test_reachable_scenarios_pass_preflight(scenarios_file, kinematics):
    for name in ["regulation", "regulation_obstacle", "tracking_circle"]:
        scenario = load_scenario(scenarios_file, name)
        preflight = run_preflight(scenario, kinematics)
        assert preflight.reachable
        # The start IK reproduces the start pose.
        assert preflight.start_ik.residual < 1e-6
        lower, upper = kinematics.position_limits()
        assert np.all(preflight.q0 >= lower) and np.all(preflight.q0 <= upper)


def test_a_baseline_is_selected_by_tag(tmp_path):
    path = _write(tmp_path, BASE + "  controller: !SvfClikConfig {gain: 1.5}\n")
    scenario = load_scenario(path, "case")
    assert type(scenario.controller).__name__ == "SvfClikConfig"
    assert scenario.controller.gain == 1.5
    path = _write(tmp_path, BASE + "  controller: !SvfClikConfig {gian: 1.5}\n")
    with pytest.raises(ScenarioError, match=r"controller\.gian: unknown field"):
        load_scenario(path, "case")
    path = _write(tmp_path, BASE + "  controller: !Pid {kp: 1}\n")
    with pytest.raises(ScenarioError, match="unknown type !Pid"):
        load_scenario(path, "case")


def test_each_law_is_its_own_tagged_config(tmp_path):
    path = _write(
        tmp_path, BASE + "  controller: !HjbAvoidConfig {influence_distance: 0.12}\n"
    )
    controller = load_scenario(path, "case").controller
    assert type(controller) is HjbAvoidConfig
    assert controller.influence_distance == 0.12
    # Its defaults are defined once: the shared ones are the paper law's.
    assert controller.step_fraction == HjbConfig().step_fraction
    # An untagged entry is the default law, hjb_reach (the registry's first).
    path = _write(tmp_path, BASE + "  controller: {gain: 0.5}\n")
    assert type(load_scenario(path, "case").controller) is HjbReachConfig
    # The paper law's config has no avoidance fields.
    path = _write(
        tmp_path, BASE + "  controller: !HjbConfig {influence_distance: 0.1}\n"
    )
    with pytest.raises(ScenarioError, match=r"controller\.influence_distance: unknown"):
        load_scenario(path, "case")


@pytest.mark.parametrize(
    "entry, says",
    [
        (
            "{law: hjb_avoid}",
            "controller.law: no longer a field: the law is the config's tag",
        ),
        ("{period: 0.01}", "controller.period: no longer a field: the control period"),
    ],
)
def test_a_field_that_moved_says_where(tmp_path, entry, says):
    path = _write(tmp_path, BASE + f"  controller: {entry}\n")
    with pytest.raises(ScenarioError, match=says):
        load_scenario(path, "case")


def test_the_control_period_is_the_scenarios(tmp_path):
    path = _write(tmp_path, BASE + "  control_period: 0.004\n")
    assert load_scenario(path, "case").control_period == 0.004
    path = _write(tmp_path, BASE + "  control_period: 0\n")
    with pytest.raises(
        ScenarioError, match="control_period: must be a number in \\[0.001, 0.1\\] s"
    ):
        load_scenario(path, "case")


def test_hjb_avoid_safety_fields_are_checked(tmp_path):
    path = _write(
        tmp_path,
        BASE + "  controller: !HjbAvoidConfig {clearance_margin: 0.02, "
        "goal_fade_radius: 0, approach_speed_limit: 0.5}\n",
    )
    controller = load_scenario(path, "case").controller
    assert controller.clearance_margin == 0.02
    assert controller.goal_fade_radius == 0.0
    assert controller.approach_speed_limit == 0.5
    path = _write(
        tmp_path, BASE + "  controller: !HjbAvoidConfig {approach_speed_limit: -1}\n"
    )
    with pytest.raises(ScenarioError, match=r"controller\.approach_speed_limit"):
        load_scenario(path, "case")
    path = _write(
        tmp_path,
        BASE
        + "  controller: !HjbAvoidConfig {clearance_margin: 0.2, influence_distance: 0.1}\n",
    )
    with pytest.raises(ScenarioError, match=r"controller\.clearance_margin"):
        load_scenario(path, "case")
