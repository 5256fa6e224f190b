"""The generated files in the repository are up to date: the rendered
diagrams (``hjb-drake diagram``) and the scenario reference
(``hjb-drake schema``).

A rendering names the Drake version that made it. Under that version the
file must match byte for byte; under another (CI runs the oldest and the
newest Drake that pip serves), Drake renders its own systems differently,
so the file must match in structure: the same systems, the same ports of our
systems, the same connections."""

import re
from pathlib import Path

import pytest

from hjb_drake.apps.episode.diagram import build_diagram
from hjb_drake.apps.episode.scenario import load_scenario
from hjb_drake.cli.diagram import (
    COMMITTED_FOLDER,
    diagram_graphviz,
    scenario_graphviz,
)
from hjb_drake.cli.schema import COMMITTED_OUTPUT, schema_markdown
from hjb_drake.graphviz import (
    graphviz_structure,
    normalize_graphviz,
    rendered_drake_version,
)
from hjb_drake.resources import PACKAGED_SCENARIO_FILES
from hjb_drake.versions import drake_version, provenance_line

# The repository checkout the tests run in.
ROOT = Path(__file__).resolve().parents[1]
RENDERED = ROOT / COMMITTED_FOLDER


@pytest.fixture(scope="module")
def fresh_renderings() -> dict[str, str]:
    sources = {}
    for file in PACKAGED_SCENARIO_FILES:
        sources.update(scenario_graphviz(file))
    return sources


def test_rendered_diagrams_are_up_to_date(fresh_renderings):
    assert "conveyor_pick" in fresh_renderings and "regulation" in fresh_renderings
    stale = []
    for name, source in fresh_renderings.items():
        path = RENDERED / f"{name}.dot"
        if not path.is_file():
            stale.append(f"{name}: no rendering")
            continue
        committed = path.read_text()
        if rendered_drake_version(committed) == drake_version():
            if committed != source:
                stale.append(f"{name}: differs from the rendering")
            continue
        differences = graphviz_structure(committed).differences(
            graphviz_structure(source)
        )
        if differences:
            stale.append(f"{name}: {'; '.join(differences[:5])}")
    assert not stale, (
        f"{RENDERED}: the diagrams changed ({stale}): run `hjb-drake diagram "
        "--output-dir diagrams/rendered` and commit diagrams/rendered/"
    )
    extra = sorted({p.stem for p in RENDERED.glob("*.dot")} - set(fresh_renderings))
    assert not extra, f"{RENDERED}: renderings of no scenario: {extra}"
    missing_svg = [n for n in fresh_renderings if not (RENDERED / f"{n}.svg").is_file()]
    assert not missing_svg, (
        f"no SVG for {missing_svg}: run `hjb-drake diagram --output-dir "
        "diagrams/rendered`"
    )


def test_graphviz_normalization_is_deterministic(scenarios_file):
    scenario = load_scenario(scenarios_file, "regulation_obstacle")
    first = build_diagram(scenario).diagram.GetGraphvizString(max_depth=1)
    second = build_diagram(scenario).diagram.GetGraphvizString(max_depth=1)
    assert first != second, "Drake's ids no longer change between builds"
    assert normalize_graphviz(first) == normalize_graphviz(second)
    text = diagram_graphviz(scenario)
    assert rendered_drake_version(text) == drake_version()
    assert text.splitlines()[1] == "digraph _0 {"
    assert "controller" in text and "collision_observer" in text


def _structure(scenario):
    return graphviz_structure(diagram_graphviz(scenario))


def test_structure_reads_systems_ports_and_connections(scenarios_file):
    structure = _structure(load_scenario(scenarios_file, "regulation"))
    names = {name for _, name in structure.systems}
    assert {"ur10.plant", "controller", "target", "collision_observer"} <= names
    assert ("hjb_drake.systems.reach_controller.HjbReachController", "controller") in (
        structure.systems
    )
    assert ("target", "desired_pose", "controller", "desired_pose") in (
        structure.connections
    )
    # Every port of our own systems, connected or not.
    assert ("controller", "output", "hjb_residual") in structure.ports
    assert ("controller", "input", "desired_twist") in structure.ports
    # Of Drake's systems only the connected ports: an unconnected plant port
    # (whose set changes between Drake releases) is not part of the structure.
    assert ("ur10.plant", "output", "ur10_state") in structure.ports
    assert ("ur10.plant", "output", "contact_results") not in structure.ports


def test_structure_changes_when_the_diagram_does(scenarios_file):
    """What the staleness check must notice on any Drake version: a system,
    a port or a connection added, removed or renamed."""
    plain = _structure(load_scenario(scenarios_file, "regulation"))
    assert plain.differences(plain) == []
    tracking = _structure(load_scenario(scenarios_file, "tracking_circle"))
    differences = plain.differences(tracking)
    # The target source changed class (a system removed and one added).
    assert (
        "+ system ('hjb_drake.systems.targets.CircularTrajectorySource', 'target')"
        in differences
    )
    assert "- system ('hjb_drake.systems.targets.FixedPoseSource', 'target')" in (
        differences
    )
    text = diagram_graphviz(load_scenario(scenarios_file, "regulation"))
    # A renamed system, a renamed port of ours, a dropped connection.
    renamed = graphviz_structure(text.replace("name=target", "name=goal"))
    assert plain.differences(renamed)
    port = graphviz_structure(text.replace(">hjb_residual<", ">residual<"))
    assert ("controller", "output", "hjb_residual") in plain.ports - port.ports
    edge = next(line for line in text.splitlines() if " -> " in line)
    dropped = graphviz_structure(text.replace(edge + "\n", ""))
    assert len(plain.connections - dropped.connections) == 1


def test_scenario_schema_is_up_to_date():
    path = ROOT / COMMITTED_OUTPUT
    assert path.read_text() == schema_markdown(), (
        f"{path} is out of date: run `hjb-drake schema --output "
        f"{COMMITTED_OUTPUT}` and commit it"
    )


RESULT_PAGES = [
    "docs/results/table1.md",
    "docs/results/avoidance.md",
    "docs/results/conveyor.md",
    "docs/results/camera.md",
    "docs/results/servo.md",
    "docs/results/faults.md",
    "docs/results/scenarios.md",
    "docs/results/scaling.md",
    "docs/performance.md",
]
_PROVENANCE = re.compile(
    r"^Written with Python \d+\.\d+\.\d+, drake [\w.]+, numpy [\w.]+, \d+ cores "
    r"\([^)]*\)\.$"
)


@pytest.mark.parametrize("page", RESULT_PAGES)
def test_every_result_page_says_what_made_it(page):
    """The header (the lines before the first table or section) of every
    generated page names the Python, Drake and numpy versions and the
    machine's core count."""
    lines = (ROOT / page).read_text().splitlines()
    header = lines[
        : next(i for i, line in enumerate(lines[1:], 1) if line.startswith(("|", "#")))
    ]
    assert any(_PROVENANCE.match(line) for line in header), (
        f"{page}: no 'Written with Python …' line in its header: regenerate it"
    )


def test_provenance_line_matches_its_pattern():
    assert _PROVENANCE.match(provenance_line()), provenance_line()
