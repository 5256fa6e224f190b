"""The packaged files: found from any directory, by file name or by a
scenario's name, never from the repository's folders."""

import pytest

from hjb_drake.apps.episode.scenario import load_scenario
from hjb_drake.cli import main
from hjb_drake.resources import (
    EPISODE_SCENARIOS,
    MODELS_PACKAGE_XML,
    PACKAGED_SCENARIO_FILES,
    WAREHOUSE_SCENARIOS,
)
from hjb_drake.scenario_files import UnknownScenarioError, resolve_spec


@pytest.fixture
def elsewhere(tmp_path, monkeypatch):
    """A working directory that is not the repository."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_package_data_is_inside_the_package():
    import hjb_drake

    package = EPISODE_SCENARIOS.parents[1]
    assert package.samefile(hjb_drake.__path__[0])
    assert MODELS_PACKAGE_XML.is_file()
    assert all(path.is_file() for path in PACKAGED_SCENARIO_FILES)


@pytest.mark.parametrize(
    "spec, path, name",
    [
        ("regulation", EPISODE_SCENARIOS, "regulation"),
        ("tracking_circle", EPISODE_SCENARIOS, "tracking_circle"),
        ("table_pick", WAREHOUSE_SCENARIOS, "table_pick"),
        (
            "scenarios.yaml:regulation_obstacle",
            EPISODE_SCENARIOS,
            "regulation_obstacle",
        ),
        ("warehouse.yaml", WAREHOUSE_SCENARIOS, None),
    ],
)
def test_packaged_specs_resolve_from_anywhere(elsewhere, spec, path, name):
    assert resolve_spec(spec) == (path, name)


def test_a_local_file_comes_before_the_packaged_one(elsewhere):
    (elsewhere / "scenarios.yaml").write_text("mine: {}\n")
    (elsewhere / "regulation").write_text("{}\n")
    path, name = resolve_spec("scenarios.yaml:mine")
    assert path.resolve() == (elsewhere / "scenarios.yaml").resolve() and name == "mine"
    path, name = resolve_spec("regulation")
    assert path.resolve() == (elsewhere / "regulation").resolve() and name is None


def test_a_file_path_with_a_name(elsewhere):
    (elsewhere / "sub").mkdir()
    (elsewhere / "sub" / "mine.yaml").write_text("a: {}\n")
    assert resolve_spec("sub/mine.yaml:a")[1] == "a"


@pytest.mark.parametrize(
    "spec, says",
    [
        ("no_such_scenario", "packaged: regulation"),
        ("missing.yaml:regulation", "missing.yaml: no such scenario file"),
        ("sub/missing.yaml", "no such scenario file"),
    ],
)
def test_unknown_specs_say_what_was_looked_for(elsewhere, spec, says):
    with pytest.raises(UnknownScenarioError, match=says):
        resolve_spec(spec)


def test_load_scenario_takes_a_packaged_file_name(elsewhere):
    scenario = load_scenario("scenarios.yaml", "regulation")
    assert scenario.name == "regulation"
    assert load_scenario("scenarios.yaml:tracking_circle").name == "tracking_circle"


def test_list_without_a_file_lists_every_packaged_scenario(elsewhere, capsys):
    assert main(["list"]) == 0
    names = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert names[:2] == ["regulation", "regulation_obstacle"]
    assert {"tracking_circle", "table_pick", "conveyor_pick"} <= set(names)


def test_run_names_a_packaged_scenario_from_anywhere(elsewhere, capsys):
    code = main(
        [
            "run",
            "regulation",
            "--plant",
            "kinematic",
            "--duration",
            "0.5",
            "--output-dir",
            "out",
        ]
    )
    assert code == 0
    assert (elsewhere / "out" / "regulation.scenario.yaml").is_file()
    assert "scenario: regulation (kinematic plant)" in capsys.readouterr().out
