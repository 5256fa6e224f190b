"""``hjb-drake diagram``: renders every scenario's diagram with Graphviz.

For each scenario of ``diagrams/scenarios.yaml`` and of
``diagrams/warehouse.yaml`` (a file whose scenarios name a ``scene`` holds
warehouse scenarios) it builds the diagram (no simulation) and writes ``diagrams/rendered/<name>.dot``, Drake's Graphviz
source with its per-process system ids renumbered (so the file changes only
when the diagram does), and ``<name>.svg`` rendered by Graphviz's ``dot``.
Without ``dot`` on the PATH only the ``.dot`` files are written.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
from pathlib import Path

from hjb_drake.cli import load_any_scenario, resolve_scenario_file, scenario_names
from hjb_drake.scenario import ScenarioError

DEFAULT_FILES = ("diagrams/scenarios.yaml", "diagrams/warehouse.yaml")
RENDERED_FOLDER = "rendered"
# Nesting depth of the rendered diagrams.
MAX_DEPTH = 1

# A Drake system id as GetGraphvizString prints it: the node ``s12``, the
# diagram ``_12`` (and its exported ports ``_12_u0``) and the clusters
# ``cluster12diagram`` / ``cluster12subsystems``.
_SYSTEM_ID = re.compile(r"(?<![\w])(s|_|cluster)(\d+)(?=diagram\b|subsystems\b|\W|_)")
_EDGE = re.compile(r"^\S+ -> \S+")


def normalize_graphviz(dot: str) -> str:
    """Returns Drake's Graphviz source with the system ids renumbered 0, 1,
    ... in order of first appearance and the edges of each block sorted
    (Drake orders them by memory address), so that the same diagram gives
    the same text in every process."""
    numbers: dict[str, int] = {}

    def renumber(match: re.Match) -> str:
        number = numbers.setdefault(match[2], len(numbers))
        return f"{match[1]}{number}"

    lines = _SYSTEM_ID.sub(renumber, dot).splitlines()
    result, edges = [], []
    for line in lines + [""]:
        if _EDGE.match(line):
            edges.append(line)
            continue
        result.extend(sorted(edges))
        edges = []
        result.append(line)
    return "\n".join(result[:-1]).rstrip("\n") + "\n"


def diagram_graphviz(scenario, max_depth: int = MAX_DEPTH) -> str:
    """The normalized Graphviz source of a scenario's (or a warehouse
    scenario's) built diagram."""
    from hjb_drake.diagram import build_diagram
    from hjb_drake.warehouse.diagram import build_warehouse_diagram
    from hjb_drake.warehouse.scenario import WarehouseScenario

    if isinstance(scenario, WarehouseScenario):
        diagram = build_warehouse_diagram(scenario).diagram
    else:
        diagram = build_diagram(scenario).diagram
    return normalize_graphviz(diagram.GetGraphvizString(max_depth=max_depth))


def rendered_folder(scenario_file) -> Path:
    """Where the renderings of a scenario file's diagrams live."""
    return resolve_scenario_file(str(scenario_file)).parent / RENDERED_FOLDER


def scenario_graphviz(scenario_file) -> dict[str, str]:
    """The normalized Graphviz source of every scenario of a file, by name."""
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
        default=list(DEFAULT_FILES),
        metavar="FILE",
        help=f"scenario files (default: {' '.join(DEFAULT_FILES)})",
    )
    parser.add_argument(
        "--output-dir", type=Path, help="default: rendered/ beside FILE"
    )
    parser.set_defaults(func=execute)
    return parser


def execute(args: argparse.Namespace) -> int:
    """Writes the .dot (and .svg) files; returns the exit code."""
    dot = shutil.which("dot")
    for file in args.files:
        try:
            sources = scenario_graphviz(file)
        except ScenarioError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        folder = args.output_dir or rendered_folder(file)
        folder.mkdir(parents=True, exist_ok=True)
        _write(sources, folder, dot)
    if dot is None:
        print(
            "warning: Graphviz's `dot` is not installed, so only the .dot files were "
            "written, no .svg (on Debian: apt-get install graphviz)",
            file=sys.stderr,
        )
    return 0


def _write(sources: dict[str, str], folder: Path, dot: str | None) -> None:
    for name, source in sources.items():
        dot_path = folder / f"{name}.dot"
        dot_path.write_text(source)
        print(f"wrote {dot_path}")
        if dot is not None:
            svg_path = dot_path.with_suffix(".svg")
            subprocess.run(
                [dot, "-Tsvg", str(dot_path), "-o", str(svg_path)], check=True
            )
            print(f"wrote {svg_path}")
