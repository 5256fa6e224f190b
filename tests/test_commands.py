"""The ``hjb-drake`` command (``python -m hjb_drake``), in process and as a
subprocess, on short kinematic runs."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from hjb_drake.apps.episode.scenario import load_scenario
from hjb_drake.cli import main
from hjb_drake.cli.overrides import apply_overrides

ROOT = Path(__file__).resolve().parents[1]
SUBCOMMANDS = ["run", "pick", "list", "benchmark", "diagram", "schema"]


def _python_m(*args, cwd):
    """Runs ``python -m hjb_drake ARGS`` with this checkout first on the path."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    return subprocess.run(
        [sys.executable, "-m", "hjb_drake", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def _one_line_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, f"expected a one-line message, got: {err!r}"
    assert lines[0].startswith("error: ")
    return lines[0]


def test_list_as_a_subprocess(tmp_path):
    # From another directory: the default file is found from the repository.
    completed = _python_m("list", cwd=tmp_path)
    assert completed.returncode == 0, completed.stderr
    lines = completed.stdout.strip().splitlines()
    names = [line.split()[0] for line in lines]
    assert names[:2] == ["regulation", "regulation_obstacle"]
    assert "tracking_circle" in names
    assert all(len(line.split(None, 1)) == 2 for line in lines), "a description each"


def test_bad_set_as_a_subprocess_exits_2(tmp_path):
    completed = _python_m(
        "run",
        "regulation",
        "--set",
        "duration=abc",
        cwd=tmp_path,
    )
    assert completed.returncode == 2
    assert "duration" in _one_line_error(completed.stderr)
    assert not list(tmp_path.iterdir())


def test_run_writes_outputs(tmp_path, capsys):
    html = tmp_path / "replay" / "run.html"
    code = main(
        [
            "run",
            "regulation_obstacle",
            "--plant",
            "kinematic",
            "--set",
            "duration=0.5",
            "--set",
            "controller.gain=0.5",
            "--html",
            str(html),
            "--output-dir",
            str(tmp_path / "out"),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0
    assert "scenario: regulation_obstacle (kinematic plant)" in out
    assert html.stat().st_size > 100_000
    assert (tmp_path / "out" / "regulation_obstacle.png").stat().st_size > 20_000
    resolved = load_scenario(tmp_path / "out" / "regulation_obstacle.scenario.yaml")
    assert resolved.duration == 0.5
    assert resolved.controller.gain == 0.5
    assert resolved.plant.mode == "kinematic"
    # The resolved file is one scenario at its root: listed as such.
    assert (
        main(["list", str(tmp_path / "out" / "regulation_obstacle.scenario.yaml")]) == 0
    )
    assert capsys.readouterr().out.split()[0] == "regulation_obstacle"


@pytest.mark.parametrize(
    "arguments, named",
    [
        (["no_such_file.yaml:regulation"], "no_such_file.yaml"),
        (["scenarios.yaml:no_such_scenario"], "no_such_scenario"),
        (["no_such_scenario"], "no_such_scenario"),
        (["scenarios.yaml"], "scenarios: name one"),
        (
            ["regulation", "--set", "controller.q_diagonal=1"],
            "controller.q_diagonal",
        ),
        (
            ["regulation", "--set", "duration=[1, 2]"],
            "duration",
        ),
        (
            ["regulation", "--set", "random_seed=0.5"],
            "random_seed",
        ),
        (["regulation", "--set", "duration=-1"], "duration"),
        (["regulation", "--set", "duration"], "duration"),
    ],
)
def test_bad_run_exits_2_with_one_line(arguments, named, tmp_path, capsys):
    code = main(["run", *arguments, "--output-dir", str(tmp_path)])
    assert code == 2
    assert named in _one_line_error(capsys.readouterr().err)
    assert not list(tmp_path.iterdir())


def test_bad_field_in_file_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("case:\n  controller: {q_diagonal: [1, 1, 1, 1, 1, 1]}\n")
    assert main(["run", f"{bad}:case", "--output-dir", str(tmp_path / "o")]) == 2
    assert "controller.q_diagonal" in _one_line_error(capsys.readouterr().err)
    assert main(["list", str(bad)]) == 2


@pytest.mark.parametrize("subcommand", [None, *SUBCOMMANDS])
def test_help(subcommand, capsys):
    with pytest.raises(SystemExit) as exit:
        main([subcommand, "--help"] if subcommand else ["--help"])
    assert exit.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: hjb-drake")
    if subcommand is None:
        assert all(name in out for name in SUBCOMMANDS)


@pytest.mark.parametrize(
    "name",
    [
        "table1",
        "scenarios",
        "avoidance",
        "faults",
        "performance",
        "conveyor",
        "reproduce",
        "scaling",
        "memory",
    ],
)
def test_benchmark_help_reaches_the_script(name, capsys):
    try:
        code = main(["benchmark", name, "--help"])
    except SystemExit as exit:
        code = exit.code
    assert code == 0
    assert capsys.readouterr().out.strip()


def test_set_goes_through_drake_yaml(scenarios_file):
    scenario = load_scenario(scenarios_file, "tracking_circle")
    changed = apply_overrides(
        scenario,
        [
            "target.radius=0.1",
            "target.center=[-0.7, 0.1, 0.5]",
            "obstacles=[{name: ball, center: [-0.5, 0, 0.5]}]",
        ],
    )
    # The circle stays a circle (the snippet carries its tag); lists are replaced.
    assert type(changed.target).__name__ == "CircularTarget"
    assert changed.target.radius == 0.1 and changed.target.angular_speed == 1.5
    assert changed.target.center == [-0.7, 0.1, 0.5]
    assert [o.name for o in changed.obstacles] == ["ball"]
    assert changed.obstacles[0].radius == 0.05
    # The scenario given is left as it was.
    assert scenario.target.radius == 0.2 and not scenario.obstacles


def test_list_shows_the_warehouse_scenarios(capsys):
    assert main(["list", "warehouse.yaml"]) == 0
    out = capsys.readouterr().out
    assert "table_pick" in out and "conveyor_pick" in out


def test_pick_with_a_bad_set_exits_2_naming_the_field(tmp_path, capsys):
    code = main(
        [
            "pick",
            "conveyor_pick",
            "--set",
            "supervisor.capture_radius=-0.01",
            "--output-dir",
            str(tmp_path),
        ]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert "supervisor.capture_radius" in err and len(err.strip().splitlines()) == 1
