"""Every command of the README's fenced bash blocks and of the ``examples:``
of every ``--help``, executed as written in a fresh working directory, must
exit 0; and the README's own scenario file does
what its text says. (Marker ``readme``: deselected from the plain ``pytest``,
run once by CI as ``pytest -m readme tests/readme``.)

Not executed, each for the reason its table gives: the install and test
commands CI itself runs, ``--meshcat`` (serves until a person presses
Enter), an address of a cluster that is not there, and the benchmarks
whose full runs take from a quarter of an hour to hours (those are run with
``--help``, so the program and its flags are checked to exist).
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from hjb_drake.apps.episode.scenario import load_scenario
from hjb_drake.control.configs import HjbAvoidConfig
from hjb_drake.scenario_files import scenario_names

REPO = Path(__file__).resolve().parents[2]
README = REPO / "README.md"

pytestmark = pytest.mark.readme

# What is not run as written, and why.
NOT_RUN = {
    "pip install": "CI's own install command",
    "pytest": "CI's own test command",
    "--meshcat": "serves Meshcat until a person presses Enter",
    "tcp://scheduler:8786": "the address of a cluster that is not there",
}
# Full benchmark runs (a quarter of an hour to hours): their --help is run.
LONG = (
    "hjb-drake benchmark avoidance",
    "hjb-drake benchmark scenarios",
    "python examples/run_table_benchmark.py",
    "python benchmarks/conveyor.py",
)


def fenced_blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", README.read_text(), re.DOTALL)


def readme_commands() -> list[str]:
    """The commands of the bash blocks: continuations joined, comments off."""
    commands = []
    for block in fenced_blocks("bash"):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split("  #")[0].strip()
            if line and not line.startswith("#"):
                commands.append(" ".join(line.split()))
    return commands


def _argv(command: str) -> list[str]:
    """The command's argv with this interpreter and its venv's hjb-drake; a
    long benchmark's becomes its program's ``--help``."""
    words = shlex.split(command)
    if command.startswith(LONG):
        words = [*words[: 3 if words[0] == "hjb-drake" else 2], "--help"]
    if words[0] == "hjb-drake":
        return [str(Path(sys.executable).with_name("hjb-drake")), *words[1:]]
    if words[0] == "python":
        return [sys.executable, str(REPO / words[1]), *words[2:]]
    raise AssertionError(f"README command of an unknown program: {command}")


def _reason_not_run(command: str) -> str | None:
    return next((why for key, why in NOT_RUN.items() if key in command), None)


def help_commands() -> list[str]:
    """The commands of the ``examples:`` of every subcommand's --help,
    continuations joined."""
    import argparse

    from hjb_drake.cli import build_parser

    commands = []
    parser = build_parser()
    subparsers = next(
        a for a in parser._actions if isinstance(a, argparse._SubParsersAction)
    )
    for subparser in subparsers.choices.values():
        epilog = (subparser.epilog or "").replace("\\\n", " ")
        if "examples:" not in epilog:
            continue
        for line in epilog.split("examples:", 1)[1].splitlines():
            line = " ".join(line.split())
            if line.startswith("hjb-drake "):
                commands.append(line)
    return commands


def test_the_readme_has_commands():
    commands = readme_commands()
    assert any(c.startswith("hjb-drake run") for c in commands)
    assert any(c.startswith("hjb-drake pick") for c in commands)


def test_the_helps_have_examples():
    commands = help_commands()
    assert any(c.startswith("hjb-drake run ") for c in commands)
    assert any(c.startswith("hjb-drake pick ") for c in commands)


@pytest.mark.parametrize(
    "command", sorted(set(readme_commands()) | set(help_commands()))
)
def test_a_readme_or_help_command_runs(command, tmp_path):
    reason = _reason_not_run(command)
    if reason:
        pytest.skip(reason)
    # The README's own scenario file, for the commands that name it.
    (tmp_path / "my_scenarios.yaml").write_text(fenced_blocks("yaml")[0])
    argv = _argv(command)
    environment = {**os.environ, "MPLBACKEND": "Agg"}
    completed = subprocess.run(
        argv,
        cwd=tmp_path,
        env=environment,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    assert completed.returncode == 0, (
        f"{command}: exit {completed.returncode}\n{completed.stderr[-2000:]}"
    )


def test_the_readme_scenario_does_what_its_text_says(tmp_path):
    path = tmp_path / "my_scenarios.yaml"
    path.write_text(fenced_blocks("yaml")[0])
    assert scenario_names(path) == ["mine", "mine_avoid"]
    mine = load_scenario(path, "mine")
    avoid = load_scenario(path, "mine_avoid")
    # mine_avoid is mine with the obstacle-aware law, the gain kept.
    assert isinstance(avoid.controller, HjbAvoidConfig)
    assert avoid.controller.gain == mine.controller.gain == 0.8
    assert avoid.obstacles == mine.obstacles and avoid.duration == mine.duration
