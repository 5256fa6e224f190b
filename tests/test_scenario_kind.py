"""A scenario file says what kind of scenarios it holds (a top-level
``kind``), and each command refuses the other kind with the one to use."""

import pytest

from hjb_drake.apps.warehouse.scenario import load_warehouse_scenario
from hjb_drake.cli import main
from hjb_drake.cli.common import load_any_scenario
from hjb_drake.loading import ScenarioError
from hjb_drake.resources import EPISODE_SCENARIOS, WAREHOUSE_SCENARIOS
from hjb_drake.scenario import load_scenario


def test_kind_is_not_a_scenario(capsys):
    assert main(["list", "warehouse.yaml"]) == 0
    names = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert names == ["table_pick", "conveyor_pick"]


def test_each_loader_refuses_the_other_kind():
    with pytest.raises(
        ScenarioError, match="holds warehouse scenarios.*hjb-drake pick"
    ):
        load_scenario(WAREHOUSE_SCENARIOS, "table_pick")
    with pytest.raises(ScenarioError, match="holds episode scenarios.*hjb-drake run"):
        load_warehouse_scenario(EPISODE_SCENARIOS, "regulation")


def test_the_kind_chooses_the_loader_not_the_fields():
    assert type(load_any_scenario(WAREHOUSE_SCENARIOS, "table_pick")).__name__ == (
        "WarehouseScenario"
    )
    assert type(load_any_scenario(EPISODE_SCENARIOS, "regulation")).__name__ == (
        "Scenario"
    )


def test_an_unknown_kind_is_refused(tmp_path):
    path = tmp_path / "odd.yaml"
    path.write_text("kind: shelf\ns: {}\n")
    with pytest.raises(ScenarioError, match="kind: 'shelf' is not a scenario kind"):
        load_scenario(path, "s")


@pytest.mark.parametrize(
    "argv, says",
    [
        (["run", "table_pick"], "hjb-drake pick"),
        (["run", "warehouse.yaml:table_pick"], "hjb-drake pick"),
        (["pick", "scenarios.yaml:regulation"], "hjb-drake run"),
    ],
)
def test_a_command_given_the_other_kind_names_the_right_one(argv, says, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert says in err and "Traceback" not in err


def test_a_tagged_warehouse_file_is_still_a_warehouse_file(tmp_path):
    """The kind is read with the tag-aware loader: a file whose scenarios
    carry tags (a tagged controller) keeps its kind."""
    path = tmp_path / "mine.yaml"
    path.write_text(
        "kind: warehouse\nmine:\n  controller: !HjbAvoidConfig {gain: 0.8}\n"
    )
    scenario = load_any_scenario(path, "mine")
    assert type(scenario).__name__ == "WarehouseScenario"
    assert type(scenario.controller).__name__ == "HjbAvoidConfig"
