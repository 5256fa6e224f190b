"""Runs a regulation scenario (the paper's Case I) and keeps its results.

    python3 examples/run_regulation.py                 # diagrams/scenarios.yaml:regulation
    python3 examples/run_regulation.py --obstacle      # ...:regulation_obstacle
    python3 examples/run_regulation.py --plant kinematic --meshcat

Writes ``<output-dir>/<name>.html`` (a Meshcat replay that opens offline),
``<name>.png`` (the plots) and ``<name>.scenario.yaml`` (the scenario as run).
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from pydrake.geometry import Meshcat

from hjb_drake.episode_outputs import write_episode_outputs
from hjb_drake.ik import UnreachableTargetError
from hjb_drake.scenario import (
    PLANT_MODES,
    Scenario,
    ScenarioError,
    load_scenario,
    validate_scenario,
)
from hjb_drake.simulate import run_scenario

REPO_ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SCENARIO = "diagrams/scenarios.yaml:regulation"
OBSTACLE_SCENARIO = "regulation_obstacle"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--scenario",
        default=DEFAULT_SCENARIO,
        metavar="FILE[:NAME]",
        help=f"scenario file and name (default {DEFAULT_SCENARIO}); a relative FILE "
        "missing from the working directory is looked up from the repository root",
    )
    parser.add_argument(
        "--obstacle",
        action="store_true",
        help=f"run the {OBSTACLE_SCENARIO!r} scenario of the scenario file",
    )
    parser.add_argument("--plant", choices=PLANT_MODES, help="override the plant mode")
    parser.add_argument(
        "--meshcat",
        action="store_true",
        help="show the run live in Meshcat and wait for Enter at the end",
    )
    parser.add_argument(
        "--meldis",
        action="store_true",
        help="also publish to Meldis over LCM "
        "(run `python -m pydrake.visualization.meldis -w` first)",
    )
    parser.add_argument(
        "--output-dir", type=Path, default=Path("outputs"), help="default: ./outputs"
    )
    parser.add_argument("--duration", type=float, help="override the simulated time, s")
    return parser.parse_args(argv)


def resolve_scenario_file(filename: str) -> Path:
    """Returns `filename`, or the same relative path under the repository root
    when it does not exist from the working directory."""
    path = Path(filename)
    if not path.is_absolute() and not path.exists() and (REPO_ROOT / path).exists():
        return REPO_ROOT / path
    return path


def load(args: argparse.Namespace) -> Scenario:
    """Loads the scenario the flags name and applies their overrides."""
    spec = args.scenario
    filename, name = spec, None
    if ":" in spec and not Path(spec).exists():
        filename, name = spec.rsplit(":", 1)
    if args.obstacle:
        name = OBSTACLE_SCENARIO
    scenario = load_scenario(resolve_scenario_file(filename), name or None)
    if args.plant is not None:
        scenario.plant.mode = args.plant
    if args.duration is not None:
        scenario.duration = args.duration
    try:
        validate_scenario(scenario)
    except ScenarioError as exc:
        raise ScenarioError(f"{spec} with the command-line overrides: {exc}") from None
    return scenario


def make_meshcat(live: bool) -> Meshcat:
    """Creates a Meshcat; without `live`, silences its "listening" log line."""
    if live:
        return Meshcat()
    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(logging.WARNING)
    try:
        return Meshcat()
    finally:
        logger.setLevel(level)


def main(argv: list[str] | None = None) -> int:
    """Runs the example; returns the exit code."""
    args = parse_args(argv)
    try:
        scenario = load(args)
        meshcat = make_meshcat(args.meshcat)
        if args.meshcat:
            print(f"Meshcat: {meshcat.web_url()}", flush=True)
        result = run_scenario(scenario, meshcat=meshcat, meldis=args.meldis)
    except (ScenarioError, UnreachableTargetError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    paths = write_episode_outputs(result, meshcat, args.output_dir)
    print(result.summary())
    for kind, path in paths.items():
        print(f"wrote {kind}: {path}")
    if args.meshcat and sys.stdin is not None and sys.stdin.isatty():
        input(f"Meshcat at {meshcat.web_url()}: press Enter to exit. ")
    return 0


if __name__ == "__main__":
    sys.exit(main())
