"""``hjb-drake list``: the scenarios of a file, one line each."""

from __future__ import annotations

import argparse
import sys

from hjb_drake.cli import resolve_scenario_file, scenario_names
from hjb_drake.scenario import ScenarioError, load_scenario

DEFAULT_FILE = "diagrams/scenarios.yaml"


def add_parser(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "list",
        help="list a file's scenarios with their descriptions",
        description="Lists the scenarios of FILE (default diagrams/scenarios.yaml) "
        "with each one's description; a scenario that does not load is listed "
        "with its error and makes the exit code 2.",
    )
    parser.add_argument("file", nargs="?", default=DEFAULT_FILE, metavar="FILE")
    parser.set_defaults(func=execute)
    return parser


def execute(args: argparse.Namespace) -> int:
    """Prints ``NAME  description`` per scenario; returns the exit code."""
    path = resolve_scenario_file(args.file)
    try:
        names = scenario_names(path)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    width = max((len(name) for name in names), default=0)
    code = 0
    for name in names:
        try:
            description = load_scenario(path, name).description or "(no description)"
        except ScenarioError as exc:
            description, code = f"(does not load: {exc})", 2
        print(f"{name:<{width}}  {description}")
    return code
