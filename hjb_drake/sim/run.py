"""Simulating a built diagram the way every application does: a seeded
random context when the run draws random numbers, the arm's start, an
optional monitor and real-time pacing, a Meshcat recording, and a run to
the last control instant (plus half a period, so it is logged)."""

from __future__ import annotations

import copy
import time
from collections.abc import Callable

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import Diagram

from hjb_drake.sim.station import Ur10Station


def simulate(
    diagram: Diagram,
    station: Ur10Station,
    q0,
    *,
    duration: float,
    period: float,
    random_seed: int | None = None,
    monitor: Callable | None = None,
    realtime_rate: float | None = None,
    meshcat: Meshcat | None = None,
    simulator_config: SimulatorConfig | None = None,
) -> tuple[Simulator, float]:
    """Runs `diagram` from joint positions `q0` (at rest) for `duration`
    seconds; returns the simulator (its context holds the logs) and the wall
    time of the run, s.

    `random_seed`, when given, seeds the diagram's random sources (measurement
    noise, random faults). With a `meshcat`, the run is recorded and the
    recording published (keep it with ``hjb_drake.sim.viz.write_html_replay``);
    with a `realtime_rate` (for a person watching, never in tests or batch
    runs) it is paced and shown as it happens. `simulator_config` (Drake's
    own, applied with ``ApplySimulatorConfig``) sets the integrator and the
    rest (the station's ``simulator_config()`` by default, which integrates
    the held command exactly); `realtime_rate` overrides its
    ``target_realtime_rate``."""
    simulator = Simulator(diagram)
    config = copy.copy(simulator_config or station.simulator_config())
    if realtime_rate is not None:
        config.target_realtime_rate = realtime_rate
    ApplySimulatorConfig(config, simulator)
    context = simulator.get_mutable_context()
    if random_seed is not None:
        # (Before the start positions: it resets every other state.)
        diagram.SetRandomContext(context, RandomGenerator(random_seed))
    station.set_initial_positions(diagram, context, np.asarray(q0, dtype=float))
    if monitor is not None:
        simulator.set_monitor(monitor)
    if meshcat is not None:
        meshcat.StartRecording(
            set_visualizations_while_recording=realtime_rate is not None
        )
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration + 0.5 * period)
    wall_time = time.perf_counter() - start
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
    return simulator, wall_time
