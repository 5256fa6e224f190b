"""An episode's diagram is freed once the run is over: nothing of ours keeps
it alive (a held CacheEntry, a bound method as an abstract port's or a
cache entry's calc, a GeometryId returned by the plant each did, on pydrake
1.58: 2.1 MB an episode). Where pydrake itself keeps every Python system
alive (drake 1.51), there is nothing to test."""

import gc

import pytest
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import load_scenario
from hjb_drake.apps.warehouse.run import run_warehouse
from hjb_drake.apps.warehouse.scenario import load_warehouse_scenario
from hjb_drake.control.configs import HjbAvoidConfig


class _Probe(LeafSystem):
    pass


def _build_a_probe() -> None:
    builder = DiagramBuilder()
    builder.AddSystem(_Probe())
    builder.Build()


def _pydrake_frees_python_systems() -> bool:
    _build_a_probe()
    gc.collect()
    return not any(type(o) is _Probe for o in gc.get_objects())


pytestmark = pytest.mark.skipif(
    not _pydrake_frees_python_systems(),
    reason="this pydrake keeps every Python-defined system alive (drake < 1.58)",
)


def _diagrams_alive() -> int:
    gc.collect()
    return sum(type(o).__name__ == "Diagram" for o in gc.get_objects())


def _runs_leave_nothing(run) -> None:
    run()  # (the first run fills the module-level caches)
    before = _diagrams_alive()
    run()
    run()
    assert _diagrams_alive() == before


@pytest.mark.parametrize(
    "name, controller",
    [
        ("regulation", None),
        ("regulation_obstacle", None),
        ("regulation_obstacle", HjbAvoidConfig()),
        ("tracking_circle", None),
    ],
)
def test_an_episode_frees_its_diagram(name, controller):
    scenario = load_scenario("scenarios.yaml", name)
    scenario.duration = 0.1
    if controller is not None:
        scenario.controller = controller
    _runs_leave_nothing(lambda: run_scenario(scenario))


@pytest.mark.parametrize("name", ["table_pick", "conveyor_pick"])
def test_a_pick_and_place_run_frees_its_diagram(name):
    scenario = load_warehouse_scenario("warehouse.yaml", name)
    scenario.duration = 0.2
    _runs_leave_nothing(lambda: run_warehouse(scenario))
