"""Diagram simulations of the paper's scenarios, in both plant modes."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from hjb_drake.apps.episode.diagram import build_diagram
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import load_scenario
from hjb_drake.control.configs import HjbAvoidConfig, HjbConfig
from hjb_drake.model.arm import make_arm_model
from hjb_drake.sim.station import add_ur10_station
from hjb_drake.systems import HjbController

MODES = ["kinematic", "dynamic"]


def _scenario(scenarios_file, name, mode, **overrides):
    scenario = load_scenario(scenarios_file, name)
    scenario.plant.mode = mode
    for key, value in overrides.items():
        setattr(scenario, key, value)
    return scenario


def test_diagram_names_and_graph(scenarios_file):
    hjb = build_diagram(load_scenario(scenarios_file, "regulation_obstacle"))
    for name in [
        "ur10.plant",
        "controller",
        "ur10.servo_reference",
        "target",
        "collision_observer",
        "scene_graph",
        "log.velocity_command",
    ]:
        assert hjb.diagram.HasSubsystemNamed(name), name
    assert "controller" in hjb.diagram.GetGraphvizString()
    kinematic = _scenario(scenarios_file, "regulation", "kinematic")
    assert build_diagram(kinematic).diagram.HasSubsystemNamed("ur10.kinematic_arm")


@pytest.mark.parametrize("mode", MODES)
def test_regulation_converges_within_5_s(scenarios_file, mode):
    result = run_scenario(_scenario(scenarios_file, "regulation", mode, duration=5.0))
    assert result.converged
    assert result.convergence_time < 5.0
    assert result.final_rms_error < 1e-3
    # Settled, not chattering: no command component flips sign at the end.
    assert result.final_sign_flips == 0
    assert not np.any(result.fault)
    assert result.peak_velocity_ratio <= 1.0 + 1e-12
    # It starts 0.5 m away: the law's first commands hit the limits and say
    # so. On the kinematic plant (no command stage) they are sent as they
    # are, a step from rest to full speed; on the dynamic plant the command
    # stage ramps them at 1.4 rad/s², so the arm never gets near the limits.
    assert result.saturated[0] == 1.0
    if mode == "kinematic":
        assert np.isclose(result.peak_velocity_ratio, 1.0)
        assert not result.command_limited.any()
    else:
        assert result.command_limited[0] == 1.0
        assert result.peak_velocity_ratio < 0.5
    assert np.isfinite(result.antc) and result.antc > 0
    # One row per control step.
    assert np.allclose(np.diff(result.times), 0.008)
    assert result.u.shape == (result.times.size, 6) and result.e.shape[1] == 6


@pytest.mark.parametrize("mode", MODES)
def test_tracking_circle_steady_state_error_below_5_mm(scenarios_file, mode):
    # (On the dynamic plant the command stage's acceleration limit makes the
    # catch-up longer: it converges at about 5.7 s instead of 1.2 s.)
    kinematic = mode == "kinematic"
    result = run_scenario(
        _scenario(
            scenarios_file, "tracking_circle", mode, duration=5.0 if kinematic else 8.0
        )
    )
    steady = result.times >= (3.0 if kinematic else 5.5)
    position_error = np.linalg.norm(result.e[steady, :3], axis=1)
    assert position_error.max() < 5e-3
    # The target really moved along the circle meanwhile.
    radius = np.linalg.norm(result.desired_pose[:, :3] - [-0.8, 0.0, 0.5], axis=1)
    assert np.allclose(radius, 0.2)
    assert np.ptp(result.desired_pose[:, 0]) > 0.39


@pytest.mark.parametrize("mode", MODES)
def test_regulation_obstacle_reports_clearance(scenarios_file, mode):
    result = run_scenario(_scenario(scenarios_file, "regulation_obstacle", mode))
    assert np.all(np.isfinite(result.clearance))
    assert result.min_clearance == pytest.approx(np.min(result.clearance))
    assert result.collided == (result.min_clearance < 0.0)
    # The end effector is part of the arm: the arm is never farther away.
    ee = result.end_effector_clearance[:, 0]
    assert np.all(result.clearance <= ee + 1e-6)
    assert np.all(result.collision_cost > 0.0)
    assert "minimum clearance after the start (whole arm)" in result.summary()


def test_paper_gains_chatter_at_125_hz_and_the_guard_fixes_them(scenarios_file):
    as_written = _scenario(scenarios_file, "regulation", "kinematic", duration=3.0)
    as_written.controller.gains = "paper"
    as_written.controller.step_fraction = 0.0
    chattering = run_scenario(as_written)
    assert not chattering.converged
    assert chattering.final_sign_flips > 100
    guarded = _scenario(scenarios_file, "regulation", "kinematic", duration=3.0)
    guarded.controller.gains = "paper"
    result = run_scenario(guarded)
    assert result.converged and result.final_sign_flips == 0


@pytest.mark.parametrize("mode", MODES)
def test_nan_desired_pose_in_a_running_diagram(scenarios_file, mode):
    """A NaN on desired_pose gives a zero command and the fault flag; the
    simulation keeps running and the arm holds still."""
    scenario = _scenario(scenarios_file, "regulation", mode)
    builder = DiagramBuilder()
    station = add_ur10_station(builder, scenario.plant, [], control_period=0.008)
    controller = builder.AddSystem(
        HjbController(make_arm_model().kinematics(), np.ones(6), np.ones(6))
    )
    nan_pose = builder.AddSystem(ConstantVectorSource(np.full(7, np.nan)))
    builder.Connect(nan_pose.get_output_port(), controller.GetInputPort("desired_pose"))
    builder.Connect(station.estimated_state, controller.GetInputPort("estimated_state"))
    builder.Connect(
        controller.GetOutputPort("velocity_command"), station.velocity_command
    )
    u_log = LogVectorOutput(
        controller.GetOutputPort("velocity_command"), builder, 0.008
    )
    fault_log = LogVectorOutput(controller.GetOutputPort("fault"), builder, 0.008)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    q0 = np.array([0.1, -1.2, 1.4, -1.7, -1.5, 0.3])
    station.set_initial_positions(diagram, simulator.get_mutable_context(), q0)
    simulator.AdvanceTo(0.2)
    context = simulator.get_context()
    u = u_log.FindLog(context).data()
    assert np.all(np.isfinite(u)) and np.all(u == 0.0)
    assert np.all(fault_log.FindLog(context).data()[0, 1:] == 1.0)
    q = station.estimated_state.Eval(
        station.plant.GetMyContextFromRoot(context)
        if mode == "dynamic"
        else station.integrator.GetMyContextFromRoot(context)
    )[:6]
    assert np.allclose(q, q0, atol=2e-3)


def test_hjb_avoid_keeps_the_arm_out_where_the_paper_law_goes_in(scenarios_file):
    """The example's scenario: the paper's law drives the wrist into the
    sphere; law hjb_avoid (same ports, selected in the scenario) does not,
    and still converges. (Both start touching it: −0.09 cm at t = 0.)"""
    paper = _scenario(scenarios_file, "regulation_obstacle_clear_goal", "kinematic")
    paper.controller = HjbConfig()
    avoid = _scenario(scenarios_file, "regulation_obstacle_clear_goal", "kinematic")
    avoid.controller = HjbAvoidConfig()
    hjb = build_diagram(avoid)
    assert hjb.controller.get_name() == "controller"
    assert type(hjb.controller).__name__ == "HjbAvoidController"
    results = {"paper": run_scenario(paper), "avoid": run_scenario(avoid)}
    after = {k: r.clearance[r.times >= 0.3].min() for k, r in results.items()}
    assert after["paper"] < 0.0
    assert after["avoid"] >= 0.01
    assert results["avoid"].converged and results["avoid"].convergence_time < 5.0
