"""The ``hjb-drake`` command: one subcommand per module of this package.

    hjb-drake run regulation --set duration=2
    hjb-drake pick conveyor_pick
    hjb-drake list
    hjb-drake list-controllers
    hjb-drake benchmark table1 --smoke
    hjb-drake diagram
    hjb-drake schema

``python -m hjb_drake`` is the same program. Each module here has an
``add_parser(subparsers)`` that declares its flags and sets ``func``, the
function that runs it and returns the exit code.
"""

from __future__ import annotations

import argparse
import sys

from hjb_drake import __version__
from hjb_drake.cli import benchmark, controllers, diagram, listing, pick, run, schema
from hjb_drake.compiled import announce_first_compilation

SUBCOMMANDS = (run, pick, listing, controllers, benchmark, diagram, schema)


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``hjb-drake`` and all its subcommands."""
    parser = argparse.ArgumentParser(
        prog="hjb-drake",
        description="Run, list, benchmark and draw the hjb-drake scenarios "
        "(the closed-form HJB controller of a UR10 as Drake diagrams).",
    )
    parser.add_argument("--version", action="version", version=__version__)
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for module in SUBCOMMANDS:
        module.add_parser(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Runs ``hjb-drake`` with `argv` (default: the process's arguments);
    returns the exit code (2 for a bad command line or scenario)."""
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    announce_first_compilation(lambda line: print(line, file=sys.stderr, flush=True))
    try:
        return args.func(args)
    except BrokenPipeError:
        # The reader went away (``hjb-drake list | head``): not an error.
        # Point stdout at devnull so the interpreter's final flush is quiet.
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
