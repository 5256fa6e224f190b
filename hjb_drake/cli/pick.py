"""``hjb-drake pick``: run a warehouse pick-and-place scenario."""

from __future__ import annotations

import argparse

from hjb_drake.cli.warehouse import add_warehouse_arguments

DESCRIPTION = """\
Simulates the warehouse scenario FILE[:NAME] names, or the packaged one
of that NAME (default table_pick), prints its summary (items seen, picked,
placed, skipped and why, cycle time per item, minimum clearance) and writes
<output-dir>/<name>.html (an offline Meshcat replay) and <name>.png (the
tracking error during each approach, the phases, the clearance and the
perception error). Exit code 2, with a one-line message, for a bad file,
field or --set."""

EPILOG = """\
examples:
  hjb-drake pick table_pick --set duration=6
  hjb-drake pick conveyor_pick --set conveyor.speed=0.4 --set conveyor.max_items=2"""


def add_parser(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "pick",
        help="run a warehouse pick-and-place scenario (table or conveyor)",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "scenario",
        nargs="?",
        default="table_pick",
        metavar="FILE[:NAME]",
    )
    add_warehouse_arguments(parser)
    parser.set_defaults(func=execute)
    return parser


def execute(args: argparse.Namespace) -> int:
    from hjb_drake.cli.warehouse import run_warehouse_example

    return run_warehouse_example(args)
