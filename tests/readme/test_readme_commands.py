"""Every fenced block of the README and the documentation pages does what
the page says (marker ``readme``: deselected from the plain ``pytest``, run
once by CI as ``pytest -m readme tests/readme``):

- every command of every ``bash`` block, and of the ``examples:`` of every
  ``--help``, executed as written in a fresh working directory, exits 0;
- every ``text`` block marked ``<!-- output of: COMMAND -->`` is what
  COMMAND prints now, numbers within 0.5 %; every figure of
  ``docs_blocks.FIGURES`` is what its command draws now;
- every ``yaml`` block loads: a scenario file as every scenario in it, a
  fragment as fields set on a packaged scenario;
- every ``python`` block executes.

How blocks are marked, and the command that regenerates the output blocks
and figures: ``docs_blocks.py``. Not executed, each for the reason its
table gives (``docs_blocks.NOT_RUN``): the install and test commands CI
itself runs, commands that serve until a person stops them, addresses of
machines that are not there; the benchmarks whose full runs take from a
quarter of an hour to hours, and the smoke protocol the plain ``pytest``
runs, run with ``--help`` (``docs_blocks.LONG``, each with its reason).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import types
from pathlib import Path

import docs_blocks
import numpy as np
import pytest
import yaml
from docs_blocks import FIGURES, REPO, Block, all_blocks

pytestmark = pytest.mark.readme


def help_commands() -> list[str]:
    """The commands of the ``examples:`` of every subcommand's --help,
    continuations joined."""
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


COMMANDS = sorted(set(docs_blocks.documented_commands()) | set(help_commands()))


@pytest.fixture(scope="session")
def runs(tmp_path_factory):
    """Each command's completed process and working directory. The first
    call runs every command that is to run, as many at once as the machine
    has cores (each is one process, mostly one core); later calls look the
    result up."""
    from concurrent.futures import ThreadPoolExecutor

    done = {}

    seconds = {}

    def start(command: str):
        directory = tmp_path_factory.mktemp("command")
        began = time.monotonic()
        completed = docs_blocks.run(command, directory)
        seconds[command] = time.monotonic() - began
        return completed, directory

    def run(command: str):
        if not done:
            to_run = [c for c in COMMANDS if not docs_blocks.reason_not_run(c)]
            to_run += [docs_blocks.output_command(b) for b in OUTPUT_BLOCKS]
            to_run = list(dict.fromkeys(to_run))
            with ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 1)) as pool:
                done.update(zip(to_run, pool.map(start, to_run)))
        if command not in done:
            done[command] = start(command)
        return done[command]

    yield run
    docs_blocks.SECONDS.update(seconds)


def _blocks(language: str, marked: str | None = None) -> list[Block]:
    return [
        b
        for b in all_blocks()
        if b.language == language and (marked is None or b.marker.startswith(marked))
    ]


def test_the_docs_have_blocks_of_each_kind():
    assert any(c.startswith("hjb-drake run") for c in COMMANDS)
    assert any(c.startswith("hjb-drake pick") for c in COMMANDS)
    assert OUTPUT_BLOCKS, "no output block"
    assert _blocks("python") and _blocks("yaml", "file:")
    readme = [b for b in all_blocks() if b.page == docs_blocks.README]
    assert any(docs_blocks.is_output(b) for b in readme)


def test_every_block_says_its_language():
    """A block runs by its language: one without (or with a language the
    test does not know) would silently not run. (The generated pages are
    their commands' output, checked by their own tests.)"""
    known = {"bash", "yaml", "python", "text"}
    unknown = [
        f"{b.where()}: ```{b.language}"
        for b in all_blocks()
        if b.language not in known and not docs_blocks.generated(b.page)
    ]
    assert not unknown, f"fenced blocks the docs test cannot place: {unknown}"


def test_the_helps_have_examples():
    commands = help_commands()
    assert any(c.startswith("hjb-drake run ") for c in commands)
    assert any(c.startswith("hjb-drake pick ") for c in commands)


SCRIPTS = [b for b in _blocks("bash", "script") if docs_blocks.is_script(b)]


@pytest.mark.parametrize("block", SCRIPTS, ids=lambda b: b.where())
def test_a_script_block_runs(block):
    completed = docs_blocks.run_script(block)
    assert completed.returncode == 0, (
        f"{block.where()}: exit {completed.returncode}\n"
        f"{completed.stdout[-1500:]}\n{completed.stderr[-2500:]}"
    )


@pytest.mark.parametrize("command", COMMANDS)
def test_a_documented_or_help_command_runs(command, runs):
    reason = docs_blocks.reason_not_run(command)
    if reason:
        pytest.skip(reason)
    completed, _ = runs(command)
    assert completed.returncode == 0, (
        f"{command}: exit {completed.returncode}\n{completed.stderr[-2000:]}"
    )


OUTPUT_BLOCKS = [b for b in _blocks("text") if docs_blocks.is_output(b)]


@pytest.mark.parametrize("block", OUTPUT_BLOCKS, ids=lambda b: b.where())
def test_an_output_block_is_what_its_command_prints(block, runs):
    command = docs_blocks.output_command(block)
    assert not docs_blocks.reason_not_run(command), f"{command} is never run"
    completed, _ = runs(command)
    assert completed.returncode == docs_blocks.output_exit_code(block), (
        completed.stderr[-2000:]
    )
    stale = docs_blocks.stale_lines(block, completed.stdout + completed.stderr)
    assert not stale, (
        f"{block.where()} is stale ({'; '.join(stale)}): run "
        "`python tests/readme/docs_blocks.py --update` and commit"
    )


@pytest.mark.parametrize("figure", sorted(FIGURES), ids=lambda p: p.name)
def test_a_figure_is_what_its_command_draws(figure, runs):
    from matplotlib.image import imread

    command, written = FIGURES[figure]
    completed, directory = runs(command)
    assert completed.returncode == 0, completed.stderr[-2000:]
    committed = imread(figure)[..., :3]
    fresh = imread(directory / written)[..., :3]
    assert committed.shape == fresh.shape, (
        f"{figure.relative_to(REPO)}: {committed.shape} now {fresh.shape}: "
        "run `python tests/readme/docs_blocks.py --update`"
    )
    # Anti-aliasing moves with matplotlib and freetype; a curve that moved
    # changes whole strokes.
    difference = float(np.mean(np.abs(committed - fresh)))
    assert difference < 0.01, (
        f"{figure.relative_to(REPO)} differs from `{command}`'s {written} "
        f"(mean |difference| {difference:.4f}): run "
        "`python tests/readme/docs_blocks.py --update`"
    )


def _load_yaml_block(block: Block) -> None:
    from pydrake.common.yaml import yaml_load_typed

    from hjb_drake.apps.episode.scenario import (
        Scenario,
        load_scenario,
        validate_scenario,
    )
    from hjb_drake.apps.warehouse.scenario import (
        WarehouseScenario,
        load_warehouse_scenario,
        validate_warehouse_scenario,
    )
    from hjb_drake.loading import check_fields, field_types, raw_loader
    from hjb_drake.scenario_files import scenario_names

    raw = yaml.load(block.text, Loader=raw_loader())
    assert isinstance(raw, dict), f"{block.where()}: not a mapping"
    if block.marker.startswith("file:"):
        path = Path(os.environ.get("TMPDIR", "/tmp")) / f"docs_block_{block.line}.yaml"
        path.write_text(block.text)
        try:
            names = scenario_names(path)
            assert names, f"{block.where()}: a scenario file with no scenario"
            for name in names:
                load_scenario(path, name)
        finally:
            path.unlink()
        return
    # A fragment: fields of one scenario, set on a packaged one.
    for schema, packaged, validate in (
        (
            Scenario,
            lambda: load_scenario("scenarios.yaml", "regulation"),
            validate_scenario,
        ),
        (
            WarehouseScenario,
            lambda: load_warehouse_scenario("warehouse.yaml", "table_pick"),
            validate_warehouse_scenario,
        ),
    ):
        if set(raw) <= set(field_types(schema)):
            check_fields(raw, schema, block.where())
            scenario = yaml_load_typed(
                schema=schema, data=block.text, defaults=packaged()
            )
            validate(scenario)
            return
    raise AssertionError(
        f"{block.where()}: neither a scenario file (mark it <!-- file: NAME -->) "
        f"nor fields of a scenario: {sorted(raw)}"
    )


@pytest.mark.parametrize("block", _blocks("yaml"), ids=lambda b: b.where())
def test_a_yaml_block_loads(block):
    _load_yaml_block(block)


@pytest.mark.parametrize("block", _blocks("python"), ids=lambda b: b.where())
def test_a_python_block_runs(block, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    # Executing the page's code is what this test is for, as a module of
    # its own, as a reader's script is (dataclasses and pickling look the
    # defining module up in sys.modules).
    module = types.ModuleType("__docs__")
    monkeypatch.setitem(sys.modules, module.__name__, module)
    code = compile(block.text, block.where(), "exec")
    exec(code, module.__dict__)  # noqa: S102


def test_the_readme_scenario_does_what_its_text_says(tmp_path):
    from hjb_drake.apps.episode.scenario import load_scenario
    from hjb_drake.control.configs import HjbAvoidConfig
    from hjb_drake.scenario_files import scenario_names

    path = tmp_path / "my_scenarios.yaml"
    path.write_text(docs_blocks.scenario_files()["my_scenarios.yaml"])
    assert scenario_names(path) == ["mine", "mine_avoid"]
    mine = load_scenario(path, "mine")
    avoid = load_scenario(path, "mine_avoid")
    # mine_avoid is mine with the obstacle-aware law, the gain kept.
    assert isinstance(avoid.controller, HjbAvoidConfig)
    assert avoid.controller.gain == mine.controller.gain == 0.8
    assert avoid.obstacles == mine.obstacles and avoid.duration == mine.duration
