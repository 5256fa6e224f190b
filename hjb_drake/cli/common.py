"""What the example scripts and the ``hjb-drake`` command share: their flags,
loading the scenario they name, a quiet Meshcat, and running an episode and
writing its outputs."""

from __future__ import annotations

import argparse
import logging
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path

from pydrake.geometry import Meshcat

from hjb_drake.apps.episode.drawing import draw_scenario
from hjb_drake.apps.episode.outputs import episode_output_files, write_episode_outputs
from hjb_drake.apps.episode.preflight import PreflightError, run_preflight
from hjb_drake.apps.episode.run import EpisodeResult, run_scenario
from hjb_drake.apps.episode.scenario import Scenario, load_scenario, validate_scenario
from hjb_drake.cli.overrides import apply_overrides
from hjb_drake.loading import ScenarioError, resolve_scenario_file
from hjb_drake.model.ik import UnreachableTargetError
from hjb_drake.scenario_files import file_kind, resolve_spec
from hjb_drake.sim.configs import PLANT_MODES
from hjb_drake.sim.viz import check_lcm_url


def episode_argument_parser(
    description: str, default_scenario: str
) -> argparse.ArgumentParser:
    """The flags of an example that runs one scenario."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument(
        "--scenario",
        default=default_scenario,
        metavar="FILE[:NAME]",
        help=f"scenario file and name, or a packaged scenario's name "
        f"(default {default_scenario})",
    )
    add_episode_run_arguments(parser)
    return parser


# What `--set` shows as examples, by kind of scenario.
EPISODE_SET_EXAMPLE = (
    "--set duration=2 --set controller.gain=0.5 --set tool_offset=[0,0,0.1]"
)
WAREHOUSE_SET_EXAMPLE = "--set duration=30 --set controller.gain=0.5"


def add_set_argument(
    parser: argparse.ArgumentParser, example: str = EPISODE_SET_EXAMPLE
) -> None:
    """Adds the repeatable ``--set KEY=VALUE`` scenario override."""
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario field, checked as a file's is "
        f"(repeatable; e.g. {example})",
    )


def _lcm_url(text: str) -> str:
    try:
        return check_lcm_url(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("meldis: ")) from None


def add_episode_run_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of every command that runs one episode scenario
    (``hjb-drake run`` and the examples): ``--set``, ``--plant``,
    ``--duration``, ``--meshcat`` / ``--meldis``, ``--wait``, ``--html``,
    ``--plot``, ``--output-dir``."""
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
        type=_lcm_url,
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


def scenario_from_args(
    args: argparse.Namespace, *, name: str | None = None
) -> Scenario:
    """Loads the scenario ``--scenario FILE[:NAME]`` (or a packaged NAME)
    names (`name`, when given, replaces NAME) and applies ``--set`` (when the
    parser has it, see `hjb_drake.cli.overrides`), ``--plant`` and
    ``--duration``."""
    spec = args.scenario
    path, spec_name = resolve_spec(spec)
    name = name or spec_name or None
    scenario = load_scenario(path, name)
    scenario = apply_overrides(scenario, getattr(args, "set", None) or [])
    if getattr(args, "plant", None) is not None:
        scenario.plant.mode = args.plant
    if getattr(args, "duration", None) is not None:
        scenario.duration = args.duration
    try:
        validate_scenario(scenario)
    except ScenarioError as exc:
        raise ScenarioError(f"{spec} with the command-line overrides: {exc}") from None
    return scenario


def make_meshcat(live: bool = False) -> Meshcat:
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


def run_episode_example(
    args: argparse.Namespace,
    *,
    name: str | None = None,
    report: Callable[[EpisodeResult], list[str]] | None = None,
) -> int:
    """Runs the scenario the flags name, writes its replay, plot and scenario,
    prints the summary (and `report`'s lines); returns the exit code (2 on a
    bad scenario, an unreachable target or another preflight refusal, with
    the message on stderr).

    Optional flags read when the parser has them: ``--html`` and ``--plot``
    (paths replacing ``<output-dir>/<name>.html`` / ``.png``) and ``--wait``
    (with ``--meshcat``, keep serving until Ctrl-C instead of waiting for
    Enter)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code, printed = _run_episode_example(args, name, report)
    print_warnings_once(caught, printed)
    return code


def print_warnings_once(caught, printed=()) -> None:
    """Prints each caught warning as one ``warning: ...`` line, unless the
    summary printed it already (`printed`: a run's notes)."""
    shown = set(printed)
    for warning in caught:
        message = " ".join(str(warning.message).split())
        if issubclass(warning.category, DeprecationWarning) or message in shown:
            continue
        shown.add(message)
        print(f"warning: {message}")


def _run_episode_example(args, name, report) -> tuple[int, list[str]]:
    if getattr(args, "wait", False) and not args.meshcat:
        print(
            "error: --wait needs --meshcat (it keeps Meshcat serving)", file=sys.stderr
        )
        return 2, []
    try:
        scenario = scenario_from_args(args, name=name)
        preflight = run_preflight(scenario)
        # (Every output path is checked, and its folder made, once the
        # scenario is known to run and before anything is simulated.)
        paths = episode_output_files(
            args.output_dir,
            scenario.name,
            getattr(args, "html", None),
            getattr(args, "plot", None),
        )
        meshcat = make_meshcat(args.meshcat)
        if args.meshcat:
            print(f"Meshcat: {meshcat.web_url()}", flush=True)
        draw_scenario(meshcat, scenario)
        result = run_scenario(
            scenario,
            preflight=preflight,
            meshcat=meshcat,
            meldis=args.meldis,
            realtime_rate=1.0 if args.meshcat else None,
            progress=True,
        )
    except (ScenarioError, UnreachableTargetError, PreflightError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2, []
    paths = write_episode_outputs(
        result,
        meshcat,
        args.output_dir,
        html_path=paths["html"],
        png_path=paths["png"],
    )
    print(result.summary())
    for line in report(result) if report else []:
        print(line)
    for kind, path in paths.items():
        print(f"wrote {kind}: {path}")
    if result.interrupted_at is not None:
        # (Ctrl-C: what was simulated is kept, and the exit code says so.)
        return 130, result.notes
    if args.meshcat and getattr(args, "wait", False):
        serve_until_interrupted(meshcat)
    elif args.meshcat and sys.stdin is not None and sys.stdin.isatty():
        input(f"Meshcat at {meshcat.web_url()}: press Enter to exit. ")
    return 0, result.notes


def serve_until_interrupted(meshcat: Meshcat) -> None:
    """Keeps the process (and so `meshcat`'s server) alive until Ctrl-C."""
    print(f"Meshcat at {meshcat.web_url()}: press Ctrl-C to exit.", flush=True)
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        print()


def load_any_scenario(path, name: str):
    """Loads scenario `name` of `path` as the kind the file says."""
    from hjb_drake.apps.warehouse.scenario import load_warehouse_scenario

    path = resolve_scenario_file(str(path))
    if file_kind(path) == "warehouse":
        return load_warehouse_scenario(path, name)
    return load_scenario(path, name)
