"""Runs a regulation scenario (the paper's Case I) and keeps its results.

    python examples/run_regulation.py                 # the packaged regulation
    python examples/run_regulation.py --obstacle      # ...:regulation_obstacle
    python examples/run_regulation.py --plant kinematic --meshcat

Writes ``<output-dir>/<name>.html`` (a Meshcat replay that opens offline),
``<name>.png`` (the plots) and ``<name>.scenario.yaml`` (the scenario as run),
and prints a summary: converged, convergence time, ANTC, minimum clearance.
"""

from __future__ import annotations

import sys

from hjb_drake.cli.common import episode_argument_parser, run_episode_example

DEFAULT_SCENARIO = "regulation"
OBSTACLE_SCENARIO = "regulation_obstacle"


def main(argv: list[str] | None = None) -> int:
    """Runs the example; returns the exit code."""
    parser = episode_argument_parser(__doc__.split("\n\n")[0], DEFAULT_SCENARIO)
    parser.add_argument(
        "--obstacle",
        action="store_true",
        help=f"run the {OBSTACLE_SCENARIO!r} scenario of the scenario file",
    )
    args = parser.parse_args(argv)
    return run_episode_example(args, name=OBSTACLE_SCENARIO if args.obstacle else None)


if __name__ == "__main__":
    sys.exit(main())
