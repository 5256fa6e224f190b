"""The fenced blocks of the README and of the documentation pages, read the
one way the docs test (``test_readme_commands.py``) and the update command
read them.

A page marks a block with an HTML comment on the line before it:

- ``<!-- file: NAME -->`` before a ``yaml`` block: the block is a scenario
  file that the page's commands name; it is written as ``NAME`` into the
  working directory every command runs in.
- ``<!-- output of: COMMAND -->`` before a ``text`` block: the block is
  lines of what COMMAND prints, its standard output then its standard
  error (``...`` for lines left out, a line ending in ``...`` for the rest
  of that line left out; ``output of (exit 2): COMMAND`` for a
  command that is to fail with that code). The docs test
  runs COMMAND and fails when a line is missing or one of its numbers has
  moved; ``python tests/readme/docs_blocks.py --update`` rewrites every such
  block from a fresh run (and the figures of ``FIGURES``).

Every other ``bash`` block's commands run; every other ``yaml`` block is
loaded as fields of a packaged scenario; every ``python`` block is executed.

Run as a program (``python tests/readme/docs_blocks.py --update``) it
regenerates the output blocks and the figures in place.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
README = REPO / "README.md"
DOCS = REPO / "docs"

# What is not run as written, and why (a command containing the key).
NOT_RUN = {
    "pip install": "CI's own install command",
    "pytest": "CI's own test command",
    "mkdocs serve": "serves the site until a person presses Ctrl-C",
    "--meshcat": "serves Meshcat until a person presses Enter",
    "tcp://scheduler:8786": "the address of a cluster that is not there",
    "--robot-ip": "talks to a real UR10",
    "--update": "rewrites the committed files the docs test compares against",
}
# Commands whose program's --help is run instead, so the program and its
# flags are checked to exist, each for its reason.
_FULL_RUN = "a full run takes from a quarter of an hour to hours"
_SMOKE = (
    "a minute or more; the smoke protocol runs in the plain pytest "
    "(tests/test_benchmark.py, tests/test_cluster.py)"
)
LONG = {
    "hjb-drake benchmark table1 --smoke": _SMOKE,
    "python examples/run_table_benchmark.py --smoke": _SMOKE,
    "hjb-drake benchmark avoidance": _FULL_RUN,
    "hjb-drake benchmark scenarios": "about a minute idle, several beside the rest",
    "hjb-drake benchmark table1": _FULL_RUN,
    "hjb-drake benchmark faults": _FULL_RUN,
    "hjb-drake benchmark conveyor": _FULL_RUN,
    "hjb-drake benchmark reproduce": _FULL_RUN,
    "hjb-drake benchmark scaling": _FULL_RUN,
    "hjb-drake benchmark performance": "minutes, on an idle machine to mean anything",
    "python examples/run_table_benchmark.py": _FULL_RUN,
    "python benchmarks/": _FULL_RUN,
}
# The docs' figures: each is a file a documented command writes, committed
# under docs/ (command, the file it writes in its working directory).
FIGURES = {
    DOCS / "images" / "regulation.png": (
        "hjb-drake run regulation",
        "outputs/regulation.png",
    ),
}


# Pages their commands write (see docs/maintainers.md), not edited by hand.
GENERATED = (
    DOCS / "scenario_schema.md",
    DOCS / "performance.md",
    DOCS / "results",
)


def generated(page: Path) -> bool:
    return any(page == g or g in page.parents for g in GENERATED)


# How long each command the docs test ran took, s (its conftest reports the
# slowest: the documented commands to shorten first when the test grows).
SECONDS: dict[str, float] = {}


@dataclass(frozen=True)
class Block:
    page: Path
    line: int  # 1-based line of the opening fence
    language: str
    text: str
    marker: str  # the HTML comment's text before it ("" for none)

    def where(self) -> str:
        return f"{self.page.relative_to(REPO)}:{self.line}"


_FENCE = re.compile(r"^```([\w-]*)\s*$")
_MARKER = re.compile(r"^<!--\s*(.*?)\s*-->\s*$")


def pages() -> list[Path]:
    """The README and every Markdown page under docs/."""
    return [README, *sorted(DOCS.rglob("*.md"))]


def blocks(page: Path) -> list[Block]:
    lines = page.read_text().splitlines()
    found = []
    i = 0
    while i < len(lines):
        opening = _FENCE.match(lines[i])
        if not opening:
            i += 1
            continue
        end = next(
            (j for j in range(i + 1, len(lines)) if lines[j].startswith("```")),
            None,
        )
        if end is None:
            raise AssertionError(f"{page}:{i + 1}: a fence that is never closed")
        marker = ""
        if i > 0 and (m := _MARKER.match(lines[i - 1])):
            marker = m[1]
        text = "\n".join(lines[i + 1 : end]) + "\n"
        found.append(Block(page, i + 1, opening[1], text, marker))
        i = end + 1
    return found


def all_blocks() -> list[Block]:
    return [b for page in pages() for b in blocks(page)]


def commands_of(block: Block) -> list[str]:
    """A bash block's commands: continuations joined, comments off."""
    commands = []
    for line in block.text.replace("\\\n", " ").splitlines():
        line = line.split("  #")[0].strip()
        if line and not line.startswith("#"):
            commands.append(" ".join(line.split()))
    return commands


def documented_commands() -> list[str]:
    """Every command of every bash block and every output block, once."""
    commands = []
    for block in all_blocks():
        if block.language == "bash":
            commands += commands_of(block)
        elif is_output(block) and output_exit_code(block) == 0:
            commands.append(output_command(block))
    commands += [command for command, _ in FIGURES.values()]
    return list(dict.fromkeys(commands))


_OUTPUT = re.compile(r"output of(?: \(exit (\d+)\))?:\s*(.*)")


def is_output(block: Block) -> bool:
    return bool(_OUTPUT.fullmatch(block.marker))


def output_command(block: Block) -> str:
    return " ".join(_OUTPUT.fullmatch(block.marker)[2].split())


def output_exit_code(block: Block) -> int:
    return int(_OUTPUT.fullmatch(block.marker)[1] or 0)


def scenario_files() -> dict[str, str]:
    """The ``<!-- file: NAME -->`` blocks, by name."""
    files: dict[str, str] = {}
    for block in all_blocks():
        if block.marker.startswith("file:"):
            name = block.marker.removeprefix("file:").strip()
            if name in files and files[name] != block.text:
                raise AssertionError(f"{block.where()}: a second, different {name}")
            files[name] = block.text
    return files


def reason_not_run(command: str) -> str | None:
    return next((why for key, why in NOT_RUN.items() if key in command), None)


def argv(command: str) -> list[str]:
    """The command's argv with this interpreter and its venv's hjb-drake; a
    long benchmark's becomes its program's ``--help``."""
    words = shlex.split(command)
    if command.startswith(tuple(LONG)):
        words = [*words[: 3 if words[0] == "hjb-drake" else 2], "--help"]
    if words[0] == "hjb-drake":
        return [str(Path(sys.executable).with_name("hjb-drake")), *words[1:]]
    if words[0] == "python":
        if words[1] == "-m":
            return [sys.executable, *words[1:]]
        return [sys.executable, str(REPO / words[1]), *words[2:]]
    if words[0] == "mkdocs":
        return [sys.executable, "-m", "mkdocs", *words[1:]]
    raise AssertionError(f"a documented command of an unknown program: {command}")


def run(command: str, directory: Path) -> subprocess.CompletedProcess:
    """Runs a documented command in `directory`, holding the scenario files
    of the pages; the repository's own commands (mkdocs) run in it."""
    for name, text in scenario_files().items():
        (directory / name).write_text(text)
    cwd = REPO if command.startswith("mkdocs") else directory
    words = argv(command)
    if command.startswith("mkdocs build"):
        words += ["--site-dir", str(directory / "site")]
    return subprocess.run(
        words,
        cwd=cwd,
        env={**os.environ, "MPLBACKEND": "Agg"},
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )


# ---------------------------------------------------------------------------
# Output blocks: lines of a command's output, numbers compared with a
# tolerance (the last digit moves between drake 1.51 and 1.58).

_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")
RELATIVE_TOLERANCE = 0.005


def _shape(line: str) -> str:
    return _NUMBER.sub("#", " ".join(line.split()))


def _numbers(line: str) -> list[float]:
    return [float(x) for x in _NUMBER.findall(line)]


def _prefix(line: str) -> tuple[str, bool]:
    """A block's line without its trailing ``...`` (which stands for the
    rest of the output's line: a wall time, say), and whether it had one."""
    stripped = line.rstrip()
    if stripped.endswith("...") and stripped.strip() != "...":
        return stripped[:-3].rstrip(), True
    return line, False


def _fits(expected: str, actual: str) -> bool:
    """Whether `actual` is a line of `expected`'s shape (its numbers aside)."""
    text, partial = _prefix(expected)
    if partial:
        return _shape(actual).startswith(_shape(text))
    return _shape(actual) == _shape(text)


def _same(expected: str, actual: str) -> bool:
    if not _fits(expected, actual):
        return False
    return all(
        abs(a - b) <= RELATIVE_TOLERANCE * max(abs(a), abs(b)) + 1e-12
        for a, b in zip(_numbers(_prefix(expected)[0]), _numbers(actual))
    )


def _rewritten(expected: str, actual: str) -> str:
    """`expected` with the numbers of `actual` (its ``...`` kept)."""
    text, partial = _prefix(expected)
    if not partial:
        return actual
    numbers = iter(_NUMBER.findall(actual))
    return _NUMBER.sub(lambda _: next(numbers), text) + " ..."


def matched_lines(block: Block, output: str) -> list[str | None]:
    """For each line of the output block, the output line it stands for
    (the first line of the same shape after the previous match; ``...``
    stands for itself), or None where the output has no such line."""
    actual = [line.rstrip() for line in output.splitlines()]
    result: list[str | None] = []
    position = 0
    for line in block.text.splitlines():
        if line.strip() == "...":
            result.append(line)
            continue
        index = next(
            (k for k in range(position, len(actual)) if _fits(line, actual[k])),
            None,
        )
        if index is None:
            result.append(None)
        else:
            result.append(actual[index])
            position = index + 1
    return result


def stale_lines(block: Block, output: str) -> list[str]:
    """The block's lines the output does not bear out, each with what the
    output says instead."""
    stale = []
    for expected, actual in zip(block.text.splitlines(), matched_lines(block, output)):
        if actual is None:
            stale.append(f"{expected!r}: no such line")
        elif not _same(expected, actual):
            stale.append(f"{expected!r}: now {actual!r}")
    return stale


def update() -> None:
    """Rewrites every output block and figure from a fresh run."""
    for block in all_blocks():
        if not is_output(block):
            continue
        command = output_command(block)
        with tempfile.TemporaryDirectory() as directory:
            completed = run(command, Path(directory))
        if completed.returncode != output_exit_code(block):
            raise SystemExit(f"{command}: exit {completed.returncode}")
        expected = block.text.splitlines()
        lines = matched_lines(block, completed.stdout + completed.stderr)
        if None in lines:
            missing = [e for e, a in zip(expected, lines) if a is None]
            raise SystemExit(f"{block.where()}: lines no longer printed: {missing}")
        lines = [_rewritten(e, a) for e, a in zip(expected, lines)]
        text = block.page.read_text()
        fence = f"```{block.language}\n"
        old = f"<!-- {block.marker} -->\n{fence}{block.text}```"
        new = f"<!-- {block.marker} -->\n{fence}" + "\n".join(lines) + "\n```"
        block.page.write_text(text.replace(old, new, 1))
        print(f"updated {block.where()}")
    for figure, (command, written) in FIGURES.items():
        with tempfile.TemporaryDirectory() as directory:
            completed = run(command, Path(directory))
            if completed.returncode != 0:
                raise SystemExit(f"{command}: exit {completed.returncode}")
            figure.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(Path(directory) / written, figure)
        print(f"updated {figure.relative_to(REPO)}")


if __name__ == "__main__":
    if sys.argv[1:] != ["--update"]:
        raise SystemExit("usage: python tests/readme/docs_blocks.py --update")
    update()
