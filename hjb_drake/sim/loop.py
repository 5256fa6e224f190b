"""The control loop every application shares, written once.

``add_control_loop`` adds, around a station and a target (any pair of
``desired_pose`` / ``desired_twist`` ports: a target source, the warehouse's
supervisor):

    target ─▶ [faults.target] ─▶ controller ─▶ [stale_target_guard, faults.jitter,
    faults.dropout, faults.command_latency] ─▶ station.velocity_command
    station.estimated_state ─▶ [measurement noise] ─▶ controller

(bracketed systems only when the scenario's faults or noise ask for them),
puts the scenario's command stage on the controller's output when it is on
(inside the controller's own update: no system of its own; it then also
does the stale-target stop, as a ramp, in place of ``stale_target_guard``),
and logs the controller's outputs, the arm's state and the fault signals at
the control period. The random sources are added in a fixed order (noise,
jitter, dropout): a seeded run draws the same numbers whichever application
built it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import Adder, MatrixGain, RandomSource, VectorLogSink

from hjb_drake.sim.configs import CommandStageConfig, FaultConfig, PlantConfig
from hjb_drake.sim.logs import add_loggers
from hjb_drake.sim.station import Ur10Station
from hjb_drake.systems.faults import (
    CommandDropout,
    CommandJitter,
    CommandLatency,
    StaleTargetGuard,
    TargetFault,
)
from hjb_drake.systems.velocity_controller import DIAGNOSTICS, JointVelocityController

# The controller's outputs every loop logs (all discrete state); the scalar
# diagnostics as one vector, whose columns `LOGGED_COLUMNS` names (for
# ``hjb_drake.sim.logs.StepLogs``).
CONTROLLER_SIGNALS = ("velocity_command", "pose_error", "diagnostics")
LOGGED_COLUMNS = {"diagnostics": DIAGNOSTICS}


@dataclass
class ControlLoop:
    """The loop's systems and signals."""

    controller: JointVelocityController
    # What the controller (and a supervisor) measures: the arm's state, with
    # noise when the scenario asks for it.
    measured_state: OutputPort
    # Loggers at the control period, by signal name.
    loggers: dict[str, VectorLogSink] = field(default_factory=dict)


def measurement_noise_std(plant: PlantConfig, faults: FaultConfig) -> float:
    """The joint-position noise the controller sees: the plant's and the
    fault's standard deviations combined (their variances add)."""
    return float(np.hypot(plant.measurement_noise_std, faults.encoder_noise_std))


def random_seed(plant: PlantConfig, faults: FaultConfig, seed: int) -> int | None:
    """The seed of a run's random context: `seed` when the loop draws random
    numbers (measurement noise, random faults), else None (no seeding)."""
    return seed if plant.measurement_noise_std > 0.0 or faults.random() else None


def _add_measurement_noise(builder, station: Ur10Station, std: float, period: float):
    """Gaussian noise of `std` on the measured joint positions; returns the
    noisy state port. Seeded through the diagram's random context."""
    n = station.plant.num_positions()
    noise = builder.AddNamedSystem(
        "measurement_noise",
        RandomSource(RandomDistribution.kGaussian, n, sampling_interval_sec=period),
    )
    scale = builder.AddNamedSystem(
        "measurement_noise_gain",
        MatrixGain(np.vstack([std * np.eye(n), np.zeros((n, n))])),
    )
    adder = builder.AddNamedSystem("measured_state", Adder(2, 2 * n))
    builder.Connect(noise.get_output_port(), scale.get_input_port())
    builder.Connect(scale.get_output_port(), adder.get_input_port(0))
    builder.Connect(station.estimated_state, adder.get_input_port(1))
    return adder.get_output_port()


def _add_random_source(builder, name: str, distribution, period: float):
    return builder.AddNamedSystem(
        name, RandomSource(distribution, 1, sampling_interval_sec=period)
    )


def _add_target_faults(builder, faults: FaultConfig, desired_pose, desired_twist):
    """The stale or jumping target between the target and the controller;
    returns (pose, twist, target_stamp or None)."""
    if faults.target_freeze_time is None and faults.target_jump_time is None:
        return desired_pose, desired_twist, None
    received = builder.AddNamedSystem(
        "faults.target",
        TargetFault(
            freeze_time=faults.target_freeze_time,
            freeze_duration=faults.target_freeze_duration,
            jump_time=faults.target_jump_time,
            jump=faults.target_jump,
        ),
    )
    builder.Connect(desired_pose, received.GetInputPort("desired_pose"))
    builder.Connect(desired_twist, received.GetInputPort("desired_twist"))
    stamp = (
        received.GetOutputPort("target_stamp")
        if faults.target_freeze_time is not None
        else None
    )
    return (
        received.GetOutputPort("desired_pose"),
        received.GetOutputPort("desired_twist"),
        stamp,
    )


def _add_command_faults(
    builder, faults: FaultConfig, command, n: int, period: float, target_stamp
) -> tuple[OutputPort, dict]:
    """The command-path fault systems in the order controller → stale target
    guard (when `target_stamp` is given) → jitter → dropout → latency;
    returns the port the plant reads and the fault signals to log."""
    signals = {}
    if target_stamp is not None:
        guard = builder.AddNamedSystem(
            "stale_target_guard",
            StaleTargetGuard(n, faults.target_timeout, period),
        )
        builder.Connect(command, guard.GetInputPort("velocity_command"))
        builder.Connect(target_stamp, guard.GetInputPort("target_stamp"))
        command = guard.GetOutputPort("velocity_command")
        signals["target_stale"] = guard.GetOutputPort("target_stale")
    if faults.controller_jitter_std > 0.0:
        jitter = builder.AddNamedSystem(
            "faults.jitter", CommandJitter(n, period, faults.controller_jitter_std)
        )
        noise = _add_random_source(
            builder, "faults.jitter_sample", RandomDistribution.kGaussian, period
        )
        builder.Connect(command, jitter.GetInputPort("velocity_command"))
        builder.Connect(noise.get_output_port(), jitter.GetInputPort("jitter_sample"))
        command = jitter.GetOutputPort("velocity_command")
    if faults.command_dropout_probability > 0.0:
        dropout = builder.AddNamedSystem(
            "faults.dropout",
            CommandDropout(
                n,
                period,
                faults.command_dropout_probability,
                hold=faults.dropout_holds_last_command,
            ),
        )
        sample = _add_random_source(
            builder, "faults.dropout_sample", RandomDistribution.kUniform, period
        )
        builder.Connect(command, dropout.GetInputPort("velocity_command"))
        builder.Connect(
            sample.get_output_port(), dropout.GetInputPort("dropout_sample")
        )
        command = dropout.GetOutputPort("velocity_command")
        signals["command_dropped"] = dropout.GetOutputPort("dropped")
    if faults.command_latency_steps > 0:
        delay = builder.AddNamedSystem(
            "faults.command_latency",
            CommandLatency(n, period, faults.command_latency_steps),
        )
        builder.Connect(command, delay.get_input_port())
        command = delay.get_output_port()
    return command, signals


def add_control_loop(
    builder: DiagramBuilder,
    station: Ur10Station,
    controller: JointVelocityController,
    *,
    desired_pose: OutputPort,
    desired_twist: OutputPort,
    collision_cost: OutputPort | None,
    plant: PlantConfig,
    faults: FaultConfig,
    period: float,
    command_stage: CommandStageConfig | None = None,
) -> ControlLoop:
    """Adds `controller` (named ``controller``) between the target ports and
    the station, with the scenario's command stage (when it is on with this
    `plant`), measurement noise and faults, and the loop's loggers
    (`CONTROLLER_SIGNALS`, ``estimated_state`` and the fault signals
    ``target_stale`` / ``command_dropped`` when those faults are on).
    `collision_cost`, when given, feeds the controller's C_o input."""
    stage_on = command_stage is not None and command_stage.is_on(plant)
    if stage_on:
        arm = station.plant
        controller.set_command_stage(
            command_stage.limits(
                controller.velocity_limits,
                (arm.GetPositionLowerLimits(), arm.GetPositionUpperLimits()),
                period,
            ),
            target_timeout=(
                faults.target_timeout if faults.target_freeze_time is not None else None
            ),
            latency_periods=command_stage.latency_periods,
        )
    controller = builder.AddNamedSystem("controller", controller)
    measured_state = station.estimated_state
    noise_std = measurement_noise_std(plant, faults)
    if noise_std > 0.0:
        measured_state = _add_measurement_noise(builder, station, noise_std, period)
    builder.Connect(measured_state, controller.GetInputPort("estimated_state"))
    pose, twist, target_stamp = _add_target_faults(
        builder, faults, desired_pose, desired_twist
    )
    builder.Connect(pose, controller.GetInputPort("desired_pose"))
    builder.Connect(twist, controller.GetInputPort("desired_twist"))
    if collision_cost is not None:
        builder.Connect(collision_cost, controller.GetInputPort("collision_cost"))
    stage_signals = {}
    if stage_on and command_stage.following_error_limit is not None:
        stage_signals["protective_stop"] = controller.GetOutputPort("protective_stop")
    if stage_on and target_stamp is not None:
        # The stage stops the arm for a stale target itself, as a ramp.
        builder.Connect(target_stamp, controller.GetInputPort("target_stamp"))
        stage_signals["target_stale"] = controller.GetOutputPort("target_stale")
        target_stamp = None
    applied_command, fault_signals = _add_command_faults(
        builder,
        faults,
        controller.GetOutputPort("velocity_command"),
        station.plant.num_positions(),
        period,
        target_stamp,
    )
    builder.Connect(applied_command, station.velocity_command)
    logged = {
        **{name: controller.GetOutputPort(name) for name in CONTROLLER_SIGNALS},
        "estimated_state": station.estimated_state,
        **stage_signals,
        **fault_signals,
    }
    return ControlLoop(
        controller=controller,
        measured_state=measured_state,
        loggers=add_loggers(builder, logged, period),
    )
