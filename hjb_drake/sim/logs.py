"""Logging a diagram's signals at the control period, and reading them back
with one alignment rule.

Every logger publishes at the control instants t_k, before the discrete
updates at t_k. So the row k of a signal held in a discrete state (the
controller's outputs, the fault systems') is what was computed at t_{k-1},
while the row k of a signal computed from the state at t_k (the arm's state,
an observer's output, a target) is its value at t_k. `StepLogs` returns one
row per control step t_0 .. t_{N-1} of either kind: ``computed(signal)``
(the step computed at t_k) and ``at(signal)`` (the value at t_k).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink


def add_loggers(
    builder: DiagramBuilder, ports: Mapping[str, OutputPort], period: float
) -> dict[str, VectorLogSink]:
    """A ``VectorLogSink`` named ``log.<signal>`` per port, publishing every
    `period`."""
    loggers = {}
    for signal, port in ports.items():
        logger = LogVectorOutput(port, builder, publish_period=period)
        logger.set_name(f"log.{signal}")
        loggers[signal] = logger
    return loggers


class StepLogs:
    """The logs of one run (in `context`), aligned to the control steps.

    `columns` names the columns of a signal logged as one vector (e.g. the
    controller's ``diagnostics``: ``{"diagnostics": DIAGNOSTICS}``): each
    column is then also a signal of its own, of width 1."""

    def __init__(
        self,
        loggers: Mapping[str, VectorLogSink],
        context,
        columns: Mapping[str, Sequence[str]] | None = None,
    ):
        # A run resumed after Ctrl-C (the smooth stop) logs the instant it
        # resumed at again, the same values: each logger keeps its first
        # row of each time. (Per logger: the interrupt can come between two
        # loggers' publishes at one instant, so one of them holds that
        # instant twice and another once.)
        sample_times = None
        self._data = {}
        for signal, logger in loggers.items():
            log = logger.FindLog(context)
            times, first = np.unique(log.sample_times(), return_index=True)
            if sample_times is None:
                sample_times = times
            elif not np.array_equal(times, sample_times):
                raise RuntimeError(
                    f"the log of '{signal}' is sampled at other times than the others'"
                )
            self._data[signal] = log.data().T[first]
        for signal, names in (columns or {}).items():
            if signal not in self._data:
                continue
            data = self._data[signal]
            if data.shape[1] != len(names):
                raise ValueError(
                    f"the log of '{signal}' has {data.shape[1]} columns, "
                    f"not the {len(names)} named"
                )
            for column, name in enumerate(names):
                self._data[name] = data[:, column : column + 1]
        # The last sample has no step computed after it.
        self.num_steps = sample_times.size - 1
        self.times = sample_times[: self.num_steps]
        # The time of the last sample (the run's end).
        self.end_time = float(sample_times[-1])

    def __contains__(self, signal: str) -> bool:
        return signal in self._data

    def at(self, signal: str) -> np.ndarray:
        """The signal at t_k (num_steps, width)."""
        return self._data[signal][: self.num_steps]

    def computed(self, signal: str) -> np.ndarray:
        """The step computed at t_k by a discrete system (num_steps, width)."""
        return self._data[signal][1 : self.num_steps + 1]

    def computed_or_empty(self, signal: str) -> np.ndarray:
        """`computed` of the signal's first column, or an empty array when
        it was not logged (a fault system that is off)."""
        if signal not in self._data:
            return np.zeros(0)
        return self.computed(signal)[:, 0]
