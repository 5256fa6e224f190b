"""What the two warehouse examples share: their flags, loading and
overriding the scenario, running it and writing the replay and the plot."""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Callable
from pathlib import Path

from hjb_drake.apps.warehouse.scenario import (
    WarehouseScenario,
    load_warehouse_scenario,
    validate_warehouse_scenario,
)
from hjb_drake.cli.common import (
    WAREHOUSE_SET_EXAMPLE,
    add_set_argument,
    make_meshcat,
    print_warnings_once,
)
from hjb_drake.cli.overrides import apply_overrides
from hjb_drake.loading import ScenarioError
from hjb_drake.output_files import plan_output_files
from hjb_drake.scenario_files import resolve_spec
from hjb_drake.sim.configs import PLANT_MODES
from hjb_drake.sim.viz import write_html_replay


def add_warehouse_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags every warehouse run takes (besides the scenario)."""
    parser.add_argument("--plant", choices=PLANT_MODES)
    parser.add_argument("--duration", type=float, help="simulated time, s")
    parser.add_argument(
        "--no-camera",
        action="store_true",
        help="feed the supervisor the true item poses instead of the camera's",
    )
    parser.add_argument(
        "--meshcat",
        action="store_true",
        help="keep Meshcat serving the recording at the end (until Enter)",
    )
    parser.add_argument("--no-replay", action="store_true", help="no HTML replay")
    parser.add_argument(
        "--output-dir", type=Path, default=Path("outputs"), help="default: ./outputs"
    )
    add_set_argument(parser, WAREHOUSE_SET_EXAMPLE)


def warehouse_argument_parser(description: str, default_name: str):
    """The parser of a warehouse example: ``--scenario FILE[:NAME]`` and the
    common flags."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument(
        "--scenario",
        default=default_name,
        metavar="FILE[:NAME]",
        help="scenario file and name, or a packaged scenario's name "
        f"(default {default_name})",
    )
    add_warehouse_arguments(parser)
    return parser


def scenario_from_args(
    args, adjust: Callable[[WarehouseScenario], None] | None = None
) -> WarehouseScenario:
    path, name = resolve_spec(args.scenario)
    scenario = load_warehouse_scenario(path, name)
    scenario = apply_overrides(scenario, args.set, validate=validate_warehouse_scenario)
    if args.plant:
        scenario.plant.mode = args.plant
    if args.duration is not None:
        scenario.duration = args.duration
    if args.no_camera:
        scenario.use_camera = False
    if adjust is not None:
        adjust(scenario)
    try:
        validate_warehouse_scenario(scenario)
    except ScenarioError as exc:
        raise ScenarioError(
            f"{args.scenario} with the command-line flags: {exc}"
        ) from None
    return scenario


def run_warehouse_example(args, adjust=None) -> int:
    """Runs the scenario the flags name, prints its summary and writes
    ``<output-dir>/<name>.html`` and ``.png`` (and ``_camera.png``, the
    rendered camera's frames with its detections drawn); returns the exit code (2 on a
    bad scenario, with the message on stderr). Warnings are printed once,
    as ``warning: ...`` lines after the summary."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code = _run_warehouse_example(args, adjust)
    print_warnings_once(caught)
    return code


def _run_warehouse_example(args, adjust) -> int:
    from hjb_drake.apps.warehouse.pictures import (
        takes_pictures,
        write_camera_pictures,
    )
    from hjb_drake.apps.warehouse.plots import plot_warehouse
    from hjb_drake.apps.warehouse.run import run_warehouse

    try:
        scenario = scenario_from_args(args, adjust)
        # (Every output path is checked before anything is simulated.)
        suffixes = {"png": ".png", "html": ".html"}
        if takes_pictures(scenario):
            suffixes["camera"] = "_camera.png"
        paths = plan_output_files(args.output_dir, scenario.name, suffixes)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    meshcat = (
        None if args.no_replay and not args.meshcat else make_meshcat(args.meshcat)
    )
    if args.meshcat:
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    result = run_warehouse(scenario, meshcat=meshcat, progress=True)
    print(result.summary())
    png = plot_warehouse(result, paths["png"])
    print(f"wrote plot: {png}")
    if "camera" in paths and result.pictures:
        sheet = write_camera_pictures(result.pictures, paths["camera"])
        print(f"wrote what the camera saw: {sheet}")
    if meshcat is not None and not args.no_replay:
        html = write_html_replay(meshcat, paths["html"])
        print(f"wrote replay: {html}")
    if result.interrupted_at is not None:
        return 130
    if args.meshcat and sys.stdin is not None and sys.stdin.isatty():
        input(f"Meshcat at {meshcat.web_url()}: press Enter to exit. ")
    return 0
