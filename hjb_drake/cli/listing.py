"""``hjb-drake list``: the scenarios of a file, one line each."""

from __future__ import annotations

import argparse
import dataclasses
import sys

from hjb_drake.apps.episode.scenario import Scenario, load_scenario
from hjb_drake.cli.common import load_any_scenario
from hjb_drake.loading import ScenarioError, resolve_scenario_file
from hjb_drake.resources import PACKAGED_SCENARIO_FILES
from hjb_drake.scenario_files import scenario_names


def add_parser(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "list",
        help="list a file's scenarios with their descriptions",
        description="Lists the scenarios of FILE (default: every packaged "
        "scenario, the episodes' and the warehouse's, each runnable by its name) "
        "with each one's description (a file holding one scenario at its root, "
        "like a resolved <name>.scenario.yaml, lists that one); a scenario that "
        "does not load is listed with its error and makes the exit code 2.",
    )
    parser.add_argument("file", nargs="?", metavar="FILE")
    parser.set_defaults(func=execute)
    return parser


def execute(args: argparse.Namespace) -> int:
    """Prints ``NAME  description`` per scenario; returns the exit code."""
    if args.file is None:
        paths = list(PACKAGED_SCENARIO_FILES)
    else:
        paths = [resolve_scenario_file(args.file)]
    rows, code = [], 0
    for path in paths:
        try:
            code = max(code, _list_file(path, rows))
        except ScenarioError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    width = max(len(name) for name, _ in rows) if rows else 0
    for name, description in rows:
        print(f"{name:<{width}}  {description}")
    return code


def _list_file(path, rows: list) -> int:
    """Appends a file's ``(name, description)`` rows; returns 2 when one
    does not load, else 0."""
    names = scenario_names(path)
    if names and set(names) <= {f.name for f in dataclasses.fields(Scenario)}:
        # The file is one scenario (e.g. a resolved <name>.scenario.yaml).
        names = [None]
    code = 0
    for name in names:
        try:
            scenario = (
                load_scenario(path, name)
                if name is None
                else load_any_scenario(path, name)
            )
            rows.append((name or scenario.name, scenario.description or "-"))
        except ScenarioError as exc:
            rows.append((name or path.name, f"(does not load: {exc})"))
            code = 2
    return code
