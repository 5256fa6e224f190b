"""What a new user meets first (issue 35's findings): every obstacle kind
through `hjb-drake run`, the law a scenario gets when it names none, the
summary naming the controller, `--set` of one orientation replacing the
other, a `--set` of a field the scenario does not read, and a word while
the kernels compile."""

import numba
import pytest

from hjb_drake.apps.episode.scenario import load_scenario_text
from hjb_drake.cli import main
from hjb_drake.compiled import _FirstCompileListener
from hjb_drake.control.configs import HjbConfig, HjbReachConfig

OBSTACLE_SETS = {
    "box": "[!BoxObstacle {center: [-0.3, 0.6, 0.5], size: [0.1, 0.1, 0.1]}]",
    "cylinder": (
        "[!CylinderObstacle {center: [-0.3, 0.6, 0.5], radius: 0.05, "
        "length: 0.3, rpy_deg: [90, 0, 0]}]"
    ),
    "moving sphere": (
        "[{center: [-0.5, 0.3, 0.4], radius: 0.05, velocity: [0, -0.1, 0]}]"
    ),
    "mix": (
        "[!BoxObstacle {name: crate, center: [-0.3, 0.6, 0.5], size: [0.1, "
        "0.2, 0.1], rpy_deg: [0, 30, 10]}, !CylinderObstacle {name: mast, "
        "center: [-0.2, -0.7, 0.4], radius: 0.04, length: 0.5}, "
        "{center: [-0.5, 0.3, 0.4], radius: 0.05, velocity: [0, -0.1, 0]}]"
    ),
}


@pytest.mark.parametrize("kind", OBSTACLE_SETS)
def test_every_obstacle_kind_runs_with_its_plot_and_replay(kind, tmp_path, capsys):
    code = main(
        [
            "run",
            "regulation",
            "--plant",
            "kinematic",
            "--duration",
            "0.3",
            "--set",
            f"obstacles={OBSTACLE_SETS[kind]}",
            "--output-dir",
            str(tmp_path),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0, out
    assert "minimum clearance after the start (whole arm)" in out
    for suffix in (".html", ".png", ".scenario.yaml"):
        path = tmp_path / f"regulation{suffix}"
        assert path.is_file() and path.stat().st_size > 1000, path


def test_pick_refuses_obstacles_in_one_line(tmp_path, capsys):
    code = main(
        [
            "pick",
            "table_pick",
            "--set",
            f"obstacles={OBSTACLE_SETS['box']}",
            "--output-dir",
            str(tmp_path),
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("error:") and "obstacles" in err[0]
    assert not list(tmp_path.iterdir())


TARGET = """\
target: !FixedTarget
  pose: {position: [-0.5, 0.4, 0.5], rpy_deg: [180, 0, 0]}
start: {joint_positions: [0, -1.57, 1.57, -1.57, -1.57, 0]}
"""


@pytest.mark.parametrize(
    "controller, expected",
    [
        ("", HjbReachConfig),
        ("controller: {gains: default, gain: 0.8}\n", HjbReachConfig),
        ("controller: !HjbConfig {gain: 0.8}\n", HjbConfig),
    ],
)
def test_the_default_law_is_the_one_that_reaches(controller, expected):
    scenario = load_scenario_text(TARGET + controller)
    assert type(scenario.controller) is expected


def test_the_summary_names_the_controller(tmp_path, capsys):
    args = ["run", "regulation", "--plant", "kinematic", "--duration", "0.1"]
    out = tmp_path / "o"
    assert main([*args, "--output-dir", str(out)]) == 0
    assert "controller: hjb_reach (!HjbReachConfig)" in capsys.readouterr().out
    paper = [*args, "--set", "controller=!HjbConfig {}", "--output-dir", str(out)]
    assert main(paper) == 0
    assert "controller: hjb, the paper's law (!HjbConfig)" in capsys.readouterr().out


def test_set_rpy_deg_replaces_the_inherited_quaternion(tmp_path, capsys):
    code = main(
        [
            "run",
            "regulation",
            "--plant",
            "kinematic",
            "--duration",
            "0.1",
            "--set",
            "target.pose.rpy_deg=[180, 0, 0]",
            "--output-dir",
            str(tmp_path),
        ]
    )
    assert code == 0, capsys.readouterr().err
    written = (tmp_path / "regulation.scenario.yaml").read_text()
    assert "rpy_deg: [180.0, 0.0, 0.0]" in written
    assert "quaternion_xyzw" not in written.split("obstacles:")[0].split("target:")[1]


@pytest.mark.parametrize(
    "command, spec, override, why",
    [
        ("pick", "table_pick", "conveyor.speed=0.4", "scene is 'table'"),
        ("pick", "conveyor_pick", "table.items=[]", "scene is 'conveyor'"),
        ("pick", "table_pick", "camera.rate_hz=10", "camera_kind is 'rendered'"),
        ("pick", "table_pick", "rendered_camera.picture_period=1", None),
        ("run", "regulation", "start.ik_seed=[0, 0, 0, 0, 0, 0]", None),
    ],
)
def test_a_set_of_a_field_the_scenario_does_not_read_is_refused(
    command, spec, override, why, tmp_path, capsys
):
    extra = []
    if override.startswith("rendered_camera."):
        # The camera is read only with use_camera.
        extra = ["--set", "use_camera=false"]
        why = "use_camera is false"
    if override.startswith("start."):
        extra = ["--set", "start.joint_positions=[0, -1.57, 1.57, -1.57, -1.57, 0]"]
        why = "start.joint_positions is given"
    code = main(
        [command, spec, "--set", override, *extra, "--output-dir", str(tmp_path)]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and why in err[0] and override.split("=")[0] in err[0]
    assert not list(tmp_path.iterdir())


def test_the_first_compilation_is_announced_once():
    said = []
    listener = _FirstCompileListener(said.append)

    def kernel(x):
        return x + 1

    kernel.__module__ = "hjb_drake.probe"
    with numba.core.event.install_listener("numba:compile", listener):
        numba.njit(kernel)(1)
        numba.njit(kernel)(2.0)
    assert len(said) == 1 and "compiling hjb_drake's kernels" in said[0]


def test_other_packages_compilations_are_not_announced():
    said = []
    listener = _FirstCompileListener(said.append)

    def kernel(x):
        return x + 1

    kernel.__module__ = "someone_else"
    with numba.core.event.install_listener("numba:compile", listener):
        numba.njit(kernel)(1)
    assert said == []
