"""The generated files in the repository are up to date: the rendered
diagrams (``hjb-drake diagram``) and the scenario reference
(``hjb-drake schema``)."""

from hjb_drake.commands.diagram import (
    diagram_graphviz,
    normalize_graphviz,
    rendered_folder,
    scenario_graphviz,
)
from hjb_drake.commands.schema import DEFAULT_OUTPUT, schema_markdown
from hjb_drake.diagram import build_diagram
from hjb_drake.scenario import load_scenario


def test_rendered_diagrams_are_up_to_date(scenarios_file):
    folder = rendered_folder(scenarios_file)
    sources = {}
    for file in (scenarios_file, scenarios_file.parent / "warehouse.yaml"):
        assert rendered_folder(file) == folder
        sources.update(scenario_graphviz(file))
    assert "conveyor_pick" in sources and "regulation" in sources
    stale = [
        name
        for name, source in sources.items()
        if not (folder / f"{name}.dot").is_file()
        or (folder / f"{name}.dot").read_text() != source
    ]
    assert not stale, (
        f"{folder}: the diagrams of {stale} changed: run `hjb-drake diagram` "
        "and commit diagrams/rendered/"
    )
    extra = sorted({p.stem for p in folder.glob("*.dot")} - set(sources))
    assert not extra, f"{folder}: renderings of no scenario: {extra}"
    missing_svg = [n for n in sources if not (folder / f"{n}.svg").is_file()]
    assert not missing_svg, f"no SVG for {missing_svg}: run `hjb-drake diagram`"


def test_graphviz_normalization_is_deterministic(scenarios_file):
    scenario = load_scenario(scenarios_file, "regulation_obstacle")
    first = build_diagram(scenario).diagram.GetGraphvizString(max_depth=1)
    second = build_diagram(scenario).diagram.GetGraphvizString(max_depth=1)
    assert first != second, "Drake's ids no longer change between builds"
    assert normalize_graphviz(first) == normalize_graphviz(second)
    text = diagram_graphviz(scenario)
    assert text.startswith("digraph _0 {")
    assert "ur10.controller" in text and "collision_observer" in text


def test_scenario_schema_is_up_to_date():
    assert DEFAULT_OUTPUT.read_text() == schema_markdown(), (
        f"{DEFAULT_OUTPUT} is out of date: run `hjb-drake schema` and commit it"
    )
