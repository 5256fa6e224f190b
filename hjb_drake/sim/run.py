"""Simulating a built diagram the way every application does: a seeded
random context when the run draws random numbers, the arm's start, an
optional monitor and real-time pacing, a Meshcat recording, a run to the
last control instant (plus half a period, so it is logged), and on Ctrl-C
a smooth stop when the controller has a command stage."""

from __future__ import annotations

import copy
import sys
import time
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import (
    ApplySimulatorConfig,
    InitializeParams,
    Simulator,
    SimulatorConfig,
)
from pydrake.systems.framework import Diagram, EventStatus

from hjb_drake.loading import check_positive
from hjb_drake.sim.station import Ur10Station
from hjb_drake.systems.velocity_controller import JointVelocityController

# After Ctrl-C the stop ramp is simulated for this many periods more than
# the ramp itself (commands still on their way: latency, the servo).
STOP_MARGIN_PERIODS = 10


class SimulationRun(NamedTuple):
    """What `simulate` returns."""

    # The simulator; its context holds the logs.
    simulator: Simulator
    # Wall time of the run, s.
    wall_time: float
    # The simulated time at which Ctrl-C stopped the run (None: it ran to
    # the end).
    interrupted_at: float | None = None
    # The simulated time the arm was brought to rest after Ctrl-C (None:
    # no smooth stop: it ran to the end, or there is no command stage).
    stopped_at: float | None = None


class ProgressMonitor:
    """A Simulator monitor that, once a run has taken `after` seconds of
    wall time, prints ``simulated T of D s (P %), R x real time`` to `stream`
    every `interval` seconds."""

    def __init__(self, duration: float, *, after=3.0, interval=5.0, stream=None):
        self._duration = float(duration)
        self._interval = float(interval)
        self._stream = stream if stream is not None else sys.stderr
        self._start = time.monotonic()
        self._next = self._start + float(after)

    def __call__(self, root_context) -> EventStatus:
        now = time.monotonic()
        if now >= self._next:
            self._next = now + self._interval
            t = root_context.get_time()
            rate = t / (now - self._start)
            print(
                f"simulated {t:.1f} of {self._duration:g} s "
                f"({100.0 * t / self._duration:.0f} %), {rate:.1f}x real time",
                file=self._stream,
                flush=True,
            )
        return EventStatus.Succeeded()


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
    progress: bool = False,
    controller: JointVelocityController | None = None,
) -> SimulationRun:
    """Runs `diagram` from joint positions `q0` (at rest) for `duration`
    seconds; returns the simulator (its context holds the logs), the wall
    time of the run, s, and where Ctrl-C stopped it (a KeyboardInterrupt
    ends the run cleanly: the logs hold what was simulated, the recording is
    published). With a `controller` that has a command stage, Ctrl-C first
    brings the arm to rest (``request_stop``: a ramp at the acceleration
    limit) and simulates that ramp; a second Ctrl-C ends it at once.

    With `progress`, a run that takes more than a few seconds of wall time
    prints a status line now and then (``ProgressMonitor``; for a person at
    a terminal or a log: it costs a Python call per simulator step).

    `random_seed`, when given, seeds the diagram's random sources (measurement
    noise, random faults). With a `meshcat`, the run is recorded and the
    recording published (keep it with ``hjb_drake.sim.viz.write_html_replay``);
    with a `realtime_rate` (for a person watching, never in tests or batch
    runs) it is paced and shown as it happens. `simulator_config` (Drake's
    own, applied with ``ApplySimulatorConfig``) sets the integrator and the
    rest (the station's ``simulator_config()`` by default, which integrates
    the held command exactly); `realtime_rate` overrides its
    ``target_realtime_rate``."""
    # (A ScenarioError is a ValueError naming the argument.)
    if realtime_rate is not None:
        check_positive(realtime_rate, "realtime_rate")
    check_positive(duration, "duration")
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
    monitors = [
        m for m in (monitor, ProgressMonitor(duration) if progress else None) if m
    ]
    if len(monitors) == 1:
        simulator.set_monitor(monitors[0])
    elif monitors:
        simulator.set_monitor(_first_not_succeeded(monitors))
    if meshcat is not None:
        meshcat.StartRecording(
            set_visualizations_while_recording=realtime_rate is not None
        )
    simulator.Initialize()
    start = time.perf_counter()
    interrupted_at = stopped_at = None
    try:
        simulator.AdvanceTo(duration + 0.5 * period)
    except (KeyboardInterrupt, SystemError) as error:
        if not is_interrupt(error):
            raise
        interrupted_at = context.get_time()
        if controller is not None and controller.command_stage is not None:
            stopped_at = _stop_smoothly(simulator, controller, period)
    wall_time = time.perf_counter() - start
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
    return SimulationRun(simulator, wall_time, interrupted_at, stopped_at)


def _stop_smoothly(simulator, controller: JointVelocityController, period: float):
    """Requests a stop of `controller` and simulates the ramp to rest;
    returns the time it ended (None if a second Ctrl-C cut it short)."""
    context = simulator.get_mutable_context()
    controller_context = controller.GetMyMutableContextFromRoot(context)
    controller.request_stop(controller_context)
    ramp = controller.stopping_time(controller_context)
    try:
        # (The interrupted AdvanceTo left the simulator out of step with the
        # context's time; this re-publishes the loggers' sample at that
        # time, which StepLogs reads once.)
        simulator.Initialize(InitializeParams(suppress_initialization_events=True))
        simulator.AdvanceTo(
            context.get_time() + ramp + STOP_MARGIN_PERIODS * period + 0.5 * period
        )
    except (KeyboardInterrupt, SystemError) as error:
        if not is_interrupt(error):
            raise
        return None
    return context.get_time()


def is_interrupt(error: BaseException) -> bool:
    """Whether `error` is Ctrl-C: a KeyboardInterrupt, or an error it caused.
    A compiled kernel (numba) calls back into Python (to box the arrays it
    returns); a Ctrl-C that lands there comes out of the kernel as a
    SystemError whose cause is the KeyboardInterrupt."""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return True
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return False


def _first_not_succeeded(monitors):
    def monitor(root_context):
        for each in monitors:
            status = each(root_context)
            if status.severity() != EventStatus.Succeeded().severity():
                return status
        return EventStatus.Succeeded()

    return monitor
