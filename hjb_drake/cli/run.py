"""``hjb-drake run``: simulate one scenario and keep its results."""

from __future__ import annotations

import argparse
from pathlib import Path

from hjb_drake.cli.common import add_set_argument, run_episode_example
from hjb_drake.sim.configs import PLANT_MODES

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
    add_set_argument(parser)
    parser.add_argument("--plant", choices=PLANT_MODES, help="override plant.mode")
    parser.add_argument("--duration", type=float, help="override the simulated time, s")
    view = parser.add_mutually_exclusive_group()
    view.add_argument(
        "--meshcat",
        action="store_true",
        help="show the run in Meshcat (target, obstacles with their influence "
        "radius, end-effector trail, value and clearance), then wait for Enter",
    )
    view.add_argument(
        "--meldis",
        nargs="?",
        const=True,
        default=False,
        metavar="LCM_URL",
        help="publish to Meldis over LCM (run `python -m pydrake.visualization.meldis "
        "-w` first); LCM_URL, when given, replaces Drake's default LCM",
    )
    parser.add_argument(
        "--wait",
        action="store_true",
        help="with --meshcat: keep serving Meshcat after the run until Ctrl-C",
    )
    parser.add_argument("--html", type=Path, metavar="OUT", help="replay path")
    parser.add_argument("--plot", type=Path, metavar="OUT", help="plot (PNG) path")
    parser.add_argument(
        "--output-dir", type=Path, default=Path("outputs"), help="default: ./outputs"
    )
    parser.set_defaults(func=execute)
    return parser


def execute(args: argparse.Namespace) -> int:
    """Runs the scenario; returns the exit code."""
    return run_episode_example(args)
