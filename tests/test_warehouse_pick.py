"""Warehouse pick-and-place diagrams, simulated (issue: warehousing)."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from hjb_drake.apps.warehouse.config import Blackout
from hjb_drake.apps.warehouse.diagram import build_warehouse_diagram, start_positions
from hjb_drake.apps.warehouse.pick_place import phase_code
from hjb_drake.apps.warehouse.run import run_warehouse
from hjb_drake.apps.warehouse.scenario import (
    WarehouseScenario,
    load_warehouse_scenario,
)
from hjb_drake.cli.common import make_meshcat
from hjb_drake.loading import ScenarioError
from hjb_drake.resources import WAREHOUSE_SCENARIOS

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = WAREHOUSE_SCENARIOS


def _within_limits(result) -> bool:
    return bool(
        np.all(np.abs(result.velocity_command) <= result.velocity_limits + 1e-9)
        and np.isfinite(result.velocity_command).all()
    )


@pytest.fixture(scope="module")
def table_result():
    return run_warehouse(load_warehouse_scenario(SCENARIOS, "table_pick"))


@pytest.fixture(scope="module")
def conveyor_result():
    return run_warehouse(load_warehouse_scenario(SCENARIOS, "conveyor_pick"))


def test_table_pick_places_every_item_without_collision(table_result):
    result = table_result
    assert result.finished
    assert len(result.placed) == result.num_items == 4
    assert not result.collided and result.min_clearance > 0.0
    assert _within_limits(result)
    # Each item was grasped within the tolerance and carried: a cycle each.
    assert np.all(result.cycle_times > 0) and np.all(result.cycle_times < 15)


@pytest.mark.slow
def test_conveyor_at_02_mps_picks_at_least_9_of_10(conveyor_result):
    result = conveyor_result
    assert result.scenario.conveyor.speed == 0.2 and result.scenario.use_camera
    assert result.num_items == 10
    assert len(result.picked) >= 9, result.summary()
    assert not result.collided
    assert _within_limits(result)


@pytest.mark.slow
def test_conveyor_approach_tracks_the_moving_item(conveyor_result):
    # Once the blend onto the item is over, the tracking law holds the tool
    # within the grasp tolerance of its moving reference.
    for _, elapsed, error in conveyor_result.approach_errors():
        late = elapsed > 1.5
        assert np.all(error[late] < 0.01)


def _conveyor(**changes) -> WarehouseScenario:
    scenario = load_warehouse_scenario(SCENARIOS, "conveyor_pick")
    scenario.conveyor.max_items = 2
    scenario.duration = 25.0
    for key, value in changes.items():
        section, field = key.split("__")
        setattr(getattr(scenario, section), field, value)
    return scenario


def test_a_camera_blackout_does_not_make_the_arm_lunge():
    # Item 0 enters the window at 2.5 s; the camera sees nothing for 0.5 s
    # from 3.0 s, in the middle of the approach.
    scenario = _conveyor(rendered_camera__blackouts=[Blackout(3.0, 3.5)])
    result = run_warehouse(scenario)
    assert _within_limits(result)
    assert result.stale is not None and result.stale[result.times > 3.4].max() == 1
    blackout = (result.times >= 3.0) & (result.times <= 4.0)
    # The reference never jumps: the tool's command stays below 90 % of the
    # limits and no grasp happens while the estimate is stale.
    assert (
        np.max(np.abs(result.velocity_command[blackout]) / result.velocity_limits) < 0.9
    )
    stale = result.stale > 0.5
    assert not np.any(result.phase[stale] == phase_code("lift"))
    assert result.records[0].outcome == "placed", result.summary()


def test_an_item_spawned_out_of_reach_is_skipped_with_its_reason():
    # Item 1 rides 1.2 m across the belt's centre line: beyond the arm (and
    # the rendered camera's pick region: the pose-noise camera sees it).
    scenario = _conveyor(conveyor__lateral_offsets=[0.0, 1.2])
    scenario.camera_kind = "pose_noise"
    result = run_warehouse(scenario)
    records = {r.index: r for r in result.records}
    assert records[0].outcome == "placed"
    assert records[1].outcome == "skipped"
    assert records[1].reason.startswith("out of reach"), records[1].reason
    assert math.isnan(records[1].grasped)
    assert result.finished


def test_an_item_the_rendered_camera_never_sees_is_skipped_when_it_passes():
    # Item 1 rides 1.2 m across the belt, outside the camera's pick region.
    scenario = _conveyor(conveyor__lateral_offsets=[0.0, 1.2])
    result = run_warehouse(scenario)
    records = {r.index: r for r in result.records}
    assert records[0].outcome == "placed"
    assert records[1].outcome == "skipped"
    assert records[1].reason.startswith("left the reachable window while the arm")
    assert result.finished


def test_perfect_perception_runs_without_the_camera():
    scenario = _conveyor(conveyor__max_items=1)
    scenario.use_camera = False
    result = run_warehouse(scenario)
    assert result.estimated_item_position is None
    assert len(result.placed) == 1


@pytest.mark.parametrize(
    "text, message",
    [
        ("bad: {scene: shelf}", "scene: unknown scene 'shelf'"),
        ("bad: {scene: conveyor, conveyor: {max_items: 0}}", "conveyor.max_items"),
        ("bad: {supervisor: {capture_radius: -1}}", "supervisor.capture_radius"),
        ("bad: {supervisor: {grip: 1}}", "supervisor.grip: unknown field"),
        ("bad: {camera: {latency: fast}}", "camera.latency: expected a number"),
        ("bad: {table: {items: [{position: [1, 2]}]}}", "table.items[0].position"),
        ("bad: {controller: {law: hjb_avoid}}", "controller.law: no longer a field"),
        ("bad: {controller: !HjbAvoidd {}}", "unknown type !HjbAvoidd"),
        ("bad: {faults: {command_latency_steps: -1}}", "faults.command_latency_steps"),
        ("bad: {plant: {mode: rigid}}", "plant.mode: no longer a field"),
    ],
)
def test_a_bad_warehouse_scenario_names_its_file_and_field(tmp_path, text, message):
    path = tmp_path / "warehouse.yaml"
    path.write_text("kind: warehouse\n" + text + "\n")
    with pytest.raises(ScenarioError) as error:
        load_warehouse_scenario(path, "bad")
    assert str(path) in str(error.value) and message in str(error.value)


def test_items_are_drawn_and_go_from_the_table_to_the_cup_to_the_box():
    meshcat = make_meshcat()
    scenario = load_warehouse_scenario(SCENARIOS, "table_pick")
    warehouse = build_warehouse_diagram(scenario, meshcat=meshcat)
    simulator = Simulator(warehouse.diagram)
    context = simulator.get_mutable_context()
    warehouse.station.set_initial_positions(
        warehouse.diagram, context, start_positions(scenario)
    )
    supervisor = warehouse.supervisor
    sup_context = supervisor.GetMyContextFromRoot(context)
    poses = lambda: (
        supervisor.GetOutputPort("item_poses").Eval(sup_context).reshape(-1, 7)
    )
    table = np.array([item.position for item in scenario.table.items])
    assert np.allclose(poses()[:, :3], table)
    carried = None
    while simulator.get_context().get_time() < 8.0:
        simulator.AdvanceTo(simulator.get_context().get_time() + 0.1)
        state = supervisor.state(sup_context)
        if state.carried == 0 and carried is None:
            # In the cup: under the tool centre point, with the tool.
            X = warehouse.kinematics.transform(
                warehouse.station.estimated_state.Eval(
                    warehouse.station.integrator.GetMyContextFromRoot(context)
                )[:6]
            )
            carried = poses()[0, :3]
            assert np.linalg.norm(carried - X.translation()) < 0.02
        if state.placed:
            break
    assert carried is not None and state.placed
    rest = supervisor.plan.rest_position(0)
    assert np.allclose(poses()[0, :3], rest)
    assert np.allclose(poses()[1:, :3], table[1:])
    for i in range(len(table)):
        assert meshcat.HasPath(f"/drake/visualizer/item_{i}")
    assert meshcat.HasPath("/drake/visualizer/storage_box")


def test_table_example_prints_its_summary_and_writes_replay_and_plot(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location(
        "run_table_pick", ROOT / "examples" / "run_table_pick.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--output-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "4 items, 4 seen, 4 picked, 4 placed, 0 skipped" in out
    assert "cycle time per item" in out and "min clearance" in out
    html = (tmp_path / "table_pick.html").read_text()
    assert "<html" in html.lower() and len(html) > 100_000
    assert (tmp_path / "table_pick.png").read_bytes()[:4] == b"\x89PNG"


def test_conveyor_example_rejects_a_bad_flag_value_naming_the_field(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location(
        "run_conveyor_pick", ROOT / "examples" / "run_conveyor_pick.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    code = module.main(["--belt-speed", "-0.1", "--output-dir", str(tmp_path)])
    assert code == 2
    assert "conveyor.speed" in capsys.readouterr().err
