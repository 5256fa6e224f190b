"""The warehouse runs on the same control loop as every episode: any
controller a scenario names (hjb_avoid, a baseline), measurement noise and
the fault systems."""

import numpy as np
import pytest

from hjb_drake.apps.warehouse.config import TableItem
from hjb_drake.apps.warehouse.diagram import build_warehouse_diagram
from hjb_drake.apps.warehouse.run import run_warehouse
from hjb_drake.apps.warehouse.scenario import load_warehouse_scenario
from hjb_drake.apps.warehouse.scene import scene_obstacles
from hjb_drake.control.baselines.configs import DrakeDiffIkConfig
from hjb_drake.control.configs import HjbAvoidConfig
from hjb_drake.sim.configs import BoxObstacle, CylinderObstacle
from hjb_drake.systems.avoid_controller import HjbAvoidController


def _table(controller=None):
    scenario = load_warehouse_scenario("warehouse.yaml", "table_pick")
    if controller is not None:
        scenario.controller = controller
    return scenario


def _short_conveyor(**faults):
    scenario = load_warehouse_scenario("warehouse.yaml", "conveyor_pick")
    scenario.conveyor.max_items = 2
    scenario.duration = 25.0
    for name, value in faults.items():
        setattr(scenario.faults, name, value)
    return scenario


def test_the_scene_obstacles_are_the_clutter_the_masts_and_the_box():
    warehouse = build_warehouse_diagram(_table())
    obstacles = scene_obstacles(warehouse.station.plant, warehouse.station.scene_graph)
    names = " ".join(o.name for o in obstacles)
    assert "clutter_box" in names and "clutter_cylinder" in names
    assert "post" in names and "storage_box" in names
    assert any(isinstance(o, BoxObstacle) for o in obstacles)
    assert any(isinstance(o, CylinderObstacle) for o in obstacles)
    # Nothing of the arm, the table top or the items.
    assert "ur10" not in names and "suction" not in names


def test_hjb_avoid_places_every_table_item_farther_from_the_scene():
    scenario = _table(HjbAvoidConfig())
    warehouse = build_warehouse_diagram(scenario)
    assert isinstance(warehouse.controller, HjbAvoidController)
    result = run_warehouse(scenario)
    assert result.finished and len(result.placed) == 4
    # Measured 5.2 cm (the paper's law passes the box wall at 1.1 cm).
    assert result.min_clearance > 0.03, result.min_clearance


def test_hjb_avoid_keeps_its_clearance_on_another_table_layout():
    """The same on a layout it was not tuned on: the default items moved by
    up to 3 cm and picked in another order (seed 1; on its first three such
    layouts hjb_avoid kept 4.5-5.1 cm and the paper's law touched the scene
    on two)."""
    rng = np.random.default_rng(1)
    scenario = _table(HjbAvoidConfig())
    items = scenario.table.items
    offsets = rng.uniform(-0.03, 0.03, size=(len(items), 2))
    order = rng.permutation(len(items))
    scenario.table.items = [
        TableItem(
            f"item_{k}",
            [
                items[i].position[0] + offsets[k][0],
                items[i].position[1] + offsets[k][1],
                items[i].position[2],
            ],
        )
        for k, i in enumerate(order)
    ]
    result = run_warehouse(scenario)
    assert result.finished and len(result.placed) == 4
    assert result.min_clearance > 0.03, result.min_clearance


def test_a_baseline_runs_the_warehouse():
    result = run_warehouse(_table(DrakeDiffIkConfig()))
    assert result.finished and len(result.placed) == 4
    assert not result.collided


def test_the_fault_systems_sit_in_the_warehouse_loop():
    scenario = _short_conveyor(command_latency_steps=2, encoder_noise_std=2e-4)
    diagram = build_warehouse_diagram(scenario).diagram
    for name in ("faults.command_latency", "measurement_noise"):
        assert diagram.HasSubsystemNamed(name), name
    assert not build_warehouse_diagram(_short_conveyor()).diagram.HasSubsystemNamed(
        "faults.command_latency"
    )


@pytest.mark.slow
def test_faults_change_the_run_and_a_seed_repeats_it():
    clean = run_warehouse(_short_conveyor())
    faulty = run_warehouse(
        _short_conveyor(command_latency_steps=1, encoder_noise_std=1e-4)
    )
    again = run_warehouse(
        _short_conveyor(command_latency_steps=1, encoder_noise_std=1e-4)
    )
    steps = min(clean.times.size, faulty.times.size)
    assert not np.allclose(
        clean.velocity_command[:steps], faulty.velocity_command[:steps]
    )
    np.testing.assert_array_equal(faulty.velocity_command, again.velocity_command)
    # One period of latency and 0.1 mrad of noise: still every item placed.
    assert len(faulty.placed) == 2, faulty.summary()


@pytest.mark.parametrize("field", ["command_latency_steps", "encoder_noise_std"])
def test_the_warehouse_refuses_bad_faults(tmp_path, field):
    from hjb_drake.loading import ScenarioError

    path = tmp_path / "w.yaml"
    path.write_text(f"kind: warehouse\nbad: {{faults: {{{field}: -1}}}}\n")
    with pytest.raises(ScenarioError, match=f"faults.{field}"):
        load_warehouse_scenario(path, "bad")
