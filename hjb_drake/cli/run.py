"""``hjb-drake run``: simulate one scenario and keep its results."""

from __future__ import annotations

import argparse

from hjb_drake.cli.common import add_episode_run_arguments, run_episode_example

DESCRIPTION = """\
Simulates the scenario FILE[:NAME] names (or the packaged scenario NAME,
e.g. regulation: `hjb-drake list` shows them), prints its summary and
writes <output-dir>/<name>.html (an offline Meshcat replay), <name>.png
(the plots) and <name>.scenario.yaml (the scenario as run, overrides
included). Exit code 2, with a one-line message, for a bad file, field or
--set, an unreachable target, a target or start in collision, or a start
outside the joint limits."""

EPILOG = """\
examples:
  hjb-drake run regulation
  hjb-drake run tracking_circle --plant kinematic \\
      --set duration=3 --set target.angular_speed=1.0
  hjb-drake run regulation_obstacle --meshcat --wait"""


def add_parser(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "run",
        help="simulate one scenario and write its replay, plot and scenario",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("scenario", metavar="FILE[:NAME]", help="the scenario")
    add_episode_run_arguments(parser)
    parser.set_defaults(func=execute)
    return parser


def execute(args: argparse.Namespace) -> int:
    """Runs the scenario; returns the exit code."""
    return run_episode_example(args)
