"""``hjb-drake diagram``: renders every scenario's diagram with Graphviz.

For each packaged scenario (``hjb_drake/scenarios/scenarios.yaml`` and
``warehouse.yaml``), or each scenario of the FILEs given, it builds the
diagram (no simulation) and writes ``diagrams/rendered/<name>.dot``: Drake's
Graphviz source with its per-process system ids renumbered (so the file
changes only when the diagram does) after a line naming the Drake version
that rendered it; and ``<name>.svg`` rendered by Graphviz's ``dot``. Without
``dot`` on the PATH only the ``.dot`` files are written.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

from hjb_drake.cli.common import load_any_scenario
from hjb_drake.graphviz import stamped_graphviz
from hjb_drake.loading import ScenarioError, resolve_scenario_file
from hjb_drake.output_files import OUTPUTS, plan_output_files, write_atomically
from hjb_drake.resources import PACKAGED_SCENARIO_FILES
from hjb_drake.scenario_files import scenario_names

# Where the renderings go when not told, under the working directory.
DEFAULT_FOLDER = OUTPUTS / "diagrams"
# The repository's committed renderings (``hjb-drake diagram --output-dir
# diagrams/rendered`` from its root regenerates them).
COMMITTED_FOLDER = Path("diagrams/rendered")
# Nesting depth of the rendered diagrams.
MAX_DEPTH = 1


def diagram_graphviz(scenario, max_depth: int = MAX_DEPTH) -> str:
    """The stamped, normalized Graphviz source of a scenario's (or a
    warehouse scenario's) built diagram."""
    from hjb_drake.apps.episode.diagram import build_diagram
    from hjb_drake.apps.warehouse.diagram import build_warehouse_diagram
    from hjb_drake.apps.warehouse.scenario import WarehouseScenario

    if isinstance(scenario, WarehouseScenario):
        diagram = build_warehouse_diagram(scenario).diagram
    else:
        diagram = build_diagram(scenario).diagram
    return stamped_graphviz(diagram.GetGraphvizString(max_depth=max_depth))


def scenario_graphviz(scenario_file) -> dict[str, str]:
    """The stamped Graphviz source of every scenario of a file, by name."""
    path = resolve_scenario_file(str(scenario_file))
    return {
        name: diagram_graphviz(load_any_scenario(path, name))
        for name in scenario_names(path)
    }


def add_parser(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "diagram",
        help="re-render every scenario's diagram (diagrams/rendered/*.dot, *.svg)",
        description=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "files",
        nargs="*",
        default=[str(path) for path in PACKAGED_SCENARIO_FILES],
        metavar="FILE",
        help="scenario files (default: the packaged ones)",
    )
    parser.add_argument(
        "--output-dir",
        type=Path,
        default=DEFAULT_FOLDER,
        help=f"default: {DEFAULT_FOLDER} (under the working directory)",
    )
    parser.set_defaults(func=execute)
    return parser


def execute(args: argparse.Namespace) -> int:
    """Writes the .dot (and .svg) files; returns the exit code."""
    dot = shutil.which("dot")
    for file in args.files:
        try:
            sources = scenario_graphviz(file)
            # (An OutputPathError is a ScenarioError: one line, exit 2.)
            paths = {
                name: plan_output_files(args.output_dir, name, {"dot": ".dot"})["dot"]
                for name in sources
            }
        except ScenarioError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        _write(sources, paths, dot)
    if dot is None:
        print(
            "warning: Graphviz's `dot` is not installed, so only the .dot files were "
            "written, no .svg (on Debian: apt-get install graphviz)",
            file=sys.stderr,
        )
    return 0


def _write(sources: dict[str, str], paths: dict[str, Path], dot: str | None) -> None:
    for name, source in sources.items():
        dot_path = paths[name]
        write_atomically(dot_path, lambda path, source=source: path.write_text(source))
        print(f"wrote {dot_path}")
        if dot is not None:
            svg_path = dot_path.with_suffix(".svg")
            subprocess.run(
                [dot, "-Tsvg", str(dot_path), "-o", str(svg_path)], check=True
            )
            print(f"wrote {svg_path}")
