"""Fault injection (scenario.faults): each fault's systems are wired only
when it is on, and each does what it says, read off the logs of short
kinematic runs (where q_{k+1} - q_k = T × the command the plant received)."""

import numpy as np
import pytest
from helpers import kinematic_scenario

from hjb_drake.apps.episode.diagram import build_diagram
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import load_scenario_text, validate_scenario
from hjb_drake.loading import ScenarioError

T = 0.008


def _run(scenarios_file, name="regulation", duration=1.0, **faults):
    scenario = kinematic_scenario(scenarios_file, name, duration)
    for key, value in faults.items():
        setattr(scenario.faults, key, value)
    validate_scenario(scenario)
    return run_scenario(scenario)


def _applied(result) -> np.ndarray:
    """The command the plant received over each period (N - 1, n)."""
    return np.diff(result.q, axis=0) / T


FAULT_SYSTEMS = {
    "command_latency_steps": (2, ["faults.command_latency"]),
    "controller_jitter_std": (0.002, ["faults.jitter", "faults.jitter_sample"]),
    "command_dropout_probability": (0.2, ["faults.dropout", "faults.dropout_sample"]),
    "encoder_noise_std": (1e-4, ["measurement_noise"]),
    "target_freeze_time": (0.2, ["faults.target", "stale_target_guard"]),
    "target_jump_time": (0.2, ["faults.target"]),
}
ALL_FAULT_SYSTEMS = sorted({n for _, names in FAULT_SYSTEMS.values() for n in names})


def test_no_fault_systems_by_default(scenarios_file):
    scenario = kinematic_scenario(scenarios_file, "regulation", 0.1)
    assert not scenario.faults.any()
    diagram = build_diagram(scenario).diagram
    for name in ALL_FAULT_SYSTEMS:
        assert not diagram.HasSubsystemNamed(name)


@pytest.mark.parametrize("field", FAULT_SYSTEMS)
def test_each_fault_wires_its_systems(scenarios_file, field):
    value, names = FAULT_SYSTEMS[field]
    scenario = kinematic_scenario(scenarios_file, "regulation", 0.1)
    setattr(scenario.faults, field, value)
    diagram = build_diagram(scenario).diagram
    for name in ALL_FAULT_SYSTEMS:
        assert diagram.HasSubsystemNamed(name) == (name in names), name


def test_faults_load_from_yaml_and_are_checked():
    text = """
    start: {joint_positions: [0, -1.57, 1.57, -1.57, -1.57, 0]}
    target: !FixedTarget
      pose: {position: [-0.5, 0.5, 0.2], quaternion_xyzw: [0, 1, 0, 0]}
    faults: {command_latency_steps: 2, target_jump_time: 1.0,
             target_jump: [0.01, 0, 0]}
    """
    scenario = load_scenario_text(text)
    assert scenario.faults.command_latency_steps == 2
    assert scenario.faults.target_jump == [0.01, 0, 0]
    for bad, field in [
        ("command_dropout_probability: 1.5", "command_dropout_probability"),
        ("command_latency_steps: -1", "command_latency_steps"),
        ("controller_jitter_std: -0.1", "controller_jitter_std"),
        ("target_timeout: 0", "target_timeout"),
        ("latency: 3", "faults.latency"),
    ]:
        with pytest.raises(ScenarioError, match=field):
            load_scenario_text(text.replace("command_latency_steps: 2", bad))
    with pytest.raises(ScenarioError, match="faults.target_jump"):
        load_scenario_text(text.replace("[0.01, 0, 0]", "[1, 2]"))


def test_without_faults_the_plant_gets_the_command(scenarios_file):
    result = _run(scenarios_file, duration=0.5)
    assert np.allclose(_applied(result), result.u[:-1], atol=1e-8)


@pytest.mark.parametrize("k", [1, 3])
def test_latency_delays_the_command_by_k_periods(scenarios_file, k):
    result = _run(scenarios_file, duration=0.5, command_latency_steps=k)
    applied = _applied(result)
    assert np.allclose(applied[:k], 0.0)
    assert np.allclose(applied[k:], result.u[: -1 - k], atol=1e-8)


@pytest.mark.parametrize("hold", [True, False])
def test_dropout_holds_the_last_command_or_sends_zero(scenarios_file, hold):
    result = _run(
        scenarios_file,
        duration=1.0,
        command_dropout_probability=0.3,
        dropout_holds_last_command=hold,
    )
    applied = _applied(result)
    dropped = result.command_dropped[:-1].astype(bool)
    assert 0.15 < dropped.mean() < 0.45
    kept = ~dropped
    assert np.allclose(applied[kept], result.u[:-1][kept], atol=1e-8)
    for j in np.flatnonzero(dropped)[1:]:
        expected = applied[j - 1] if hold else np.zeros(6)
        assert np.allclose(applied[j], expected, atol=1e-8)
    # Seeded: the same losses again.
    again = _run(
        scenarios_file,
        duration=1.0,
        command_dropout_probability=0.3,
        dropout_holds_last_command=hold,
    )
    assert np.array_equal(again.command_dropped, result.command_dropped)


def test_jitter_blends_the_previous_and_the_new_command(scenarios_file):
    result = _run(scenarios_file, duration=0.5, controller_jitter_std=0.004)
    applied, u = _applied(result)[1:], result.u
    alphas = []
    for j, a in enumerate(applied, start=1):
        d = u[j - 1] - u[j]
        if np.linalg.norm(d) < 1e-6:
            continue
        alpha = float((a - u[j]) @ d / (d @ d))
        assert np.allclose(a, u[j] + alpha * d, atol=1e-9)
        alphas.append(alpha)
    alphas = np.array(alphas)
    assert np.all((alphas >= -1e-9) & (alphas <= 1 + 1e-9))
    assert alphas.mean() > 0.1  # about E|N(0, 0.5²)| = 0.4 of the period


def test_encoder_noise_is_seeded_and_adds_to_plant_noise(scenarios_file):
    clean = _run(scenarios_file, duration=0.3)
    noisy = _run(scenarios_file, duration=0.3, encoder_noise_std=1e-3)
    again = _run(scenarios_file, duration=0.3, encoder_noise_std=1e-3)
    assert not np.allclose(noisy.u, clean.u)
    assert np.array_equal(noisy.u, again.u)


def test_stale_target_stops_the_arm_after_the_timeout_and_resumes(scenarios_file):
    result = _run(
        scenarios_file,
        "tracking_circle",
        duration=1.5,
        target_freeze_time=0.4,
        target_freeze_duration=0.4,
        target_timeout=0.1,
    )
    t = result.times
    stale = result.target_stale.astype(bool)
    # Stale from the timeout (within a period) to the end of the freeze.
    # (Row k: the command held over [t_k, t_k+1), stopped at t_k+1.)
    assert not stale[t < 0.5 - T - 1e-9].any()
    assert stale[(t > 0.5 + 1e-9) & (t < 0.8 - T - 1e-9)].all()
    assert not stale[t > 0.8 + 1e-9].any()
    applied = _applied(result)
    assert np.allclose(applied[stale[:-1]], 0.0)
    # Resumed: the arm moves again and catches the circle up.
    assert np.linalg.norm(applied[-10:], axis=1).min() > 1e-3
    assert result.final_rms_error < 5e-3


def test_frozen_fixed_target_only_pauses_the_arm(scenarios_file):
    result = _run(
        scenarios_file,
        duration=3.0,
        target_freeze_time=0.3,
        target_freeze_duration=0.5,
    )
    assert result.target_stale.sum() > 0.3 / T
    assert result.converged


def test_target_jump_steps_the_error(scenarios_file):
    jump = np.array([0.03, -0.02, 0.0])
    result = _run(
        scenarios_file, duration=2.0, target_jump_time=1.0, target_jump=list(jump)
    )
    j = int(np.searchsorted(result.times, 1.0 - 1e-9))
    # e = p - p_r: the error drops by the jump at the jump's control step.
    step = result.e[j, :3] - result.e[j - 1, :3]
    assert np.allclose(
        step, -jump + (result.e[j - 1, :3] - result.e[j - 2, :3]), atol=2e-3
    )
    assert np.linalg.norm(result.e[j, :3]) > 0.03
