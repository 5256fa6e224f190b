"""Fair comparison (paper V-D): scale each method's gain so that all reach
the same median convergence time on a calibration set.

The protocol, for any method (ours or a registered one), is
`calibrate_methods` with a `CalibrationProtocol`:

- the calibration set: `calibration_tasks`, ``num_tasks`` regulation tasks
  spread over the task set's regulation case (every len/num_tasks-th, one
  start per target), each run once (trial 0) under the episode protocol;
- the target: the median convergence time of the reference method (the
  paper's law, ``hjb``) at gain 1 on that set, unless a target is given;
- each method's ``gain`` field: searched (`calibrate_gain`, up to
  ``max_evaluations`` medians) until its median is within ``tolerance``
  of the target, else the closest found.

Table I uses ``CalibrationProtocol()`` (8 tasks, 10 evaluations) and, with
``--smoke``, ``SMOKE_CALIBRATION`` (2 tasks, 4 evaluations).

Convergence time falls roughly as 1/gain, so the search multiplies the gain
by (median time / target) and repeats (a secant step in log-log), with
bisection once the target is bracketed. A method whose median does not move
with its gain (the HJB law at 125 Hz, whose speed is bounded by its sampled-
data guard and the joint-velocity limits, not by Q) keeps the gain closest to
the target and says so.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hjb_drake.benchmark.episodes import Method, Protocol, run_episode
from hjb_drake.benchmark.tasks import RegulationTask
from hjb_drake.control.configs import MAX_GAIN


@dataclass
class CalibrationResult:
    method: str
    gain: float
    median_time: float
    target_time: float
    converged_fraction: float
    # (gain, median convergence time) of every evaluation.
    history: list[tuple[float, float]] = field(default_factory=list)

    @property
    def relative_error(self) -> float:
        return abs(self.median_time - self.target_time) / self.target_time


def median_convergence_time(
    method: Method, tasks: list[RegulationTask], protocol: Protocol
) -> tuple[float, float]:
    """Returns (median convergence time with non-converged runs counted as
    +inf, converged fraction) on trial 0 of `tasks`."""
    times = [
        run_episode(method, "regulation", task, index, 0, protocol).convergence_time
        for index, task in enumerate(tasks)
    ]
    times = np.where(np.isfinite(times), times, np.inf)
    return float(np.median(times)), float(np.mean(np.isfinite(times)))


def calibrate_gain(
    method: Method,
    tasks: list[RegulationTask],
    protocol: Protocol,
    target_time: float,
    *,
    tolerance: float = 0.05,
    max_evaluations: int = 10,
    gain_range: tuple[float, float] = (1e-3, MAX_GAIN),
) -> CalibrationResult:
    """Finds the gain whose median convergence time is `target_time` within
    `tolerance` (relative), or the closest one found."""
    gain = float(method.config.gain)
    history: list[tuple[float, float]] = []
    low = high = None  # gains known to be too slow / too fast
    best = None
    for _ in range(max_evaluations):
        median, fraction = median_convergence_time(
            method.with_gain(gain), tasks, protocol
        )
        history.append((gain, median))
        error = (
            abs(median - target_time) / target_time if np.isfinite(median) else np.inf
        )
        if best is None or error < best[2]:
            best = (gain, median, error, fraction)
        if error <= tolerance:
            break
        if median > target_time:
            low = gain if low is None else max(low, gain)
        else:
            high = gain if high is None else min(high, gain)
        if low is not None and high is not None:
            gain = float(np.sqrt(low * high))
        elif np.isfinite(median):
            gain = gain * median / target_time
        else:
            gain = gain * 2.0
        gain = float(np.clip(gain, *gain_range))
        if len(history) >= 3 and all(
            abs(m - history[-1][1]) < 1e-9 for _, m in history[-3:]
        ):
            break  # the median does not respond to the gain
    gain, median, _, fraction = best
    return CalibrationResult(method.name, gain, median, target_time, fraction, history)


@dataclass(frozen=True)
class CalibrationProtocol:
    """How every method's gain is calibrated (see the module docstring)."""

    # Regulation tasks in the calibration set.
    num_tasks: int = 8
    # Median convergence times evaluated per method, at most.
    max_evaluations: int = 10
    # Relative distance to the target that ends the search.
    tolerance: float = 0.05
    # The method whose median at gain 1 is the target (when none is given).
    reference_method: str = "hjb"
    # The target median convergence time, s (None: the reference's).
    target_time: float | None = None


# The smoke runs' protocol.
SMOKE_CALIBRATION = CalibrationProtocol(num_tasks=2, max_evaluations=4)


def calibration_tasks(task_set, num_tasks: int) -> list[RegulationTask]:
    """The calibration set: `num_tasks` regulation tasks spread over the
    task set's regulation case (every len/num_tasks-th from the first)."""
    regulation = task_set.regulation
    return regulation[:: max(1, len(regulation) // num_tasks)][:num_tasks]


def calibration_target(
    calibration: CalibrationProtocol, tasks: list[RegulationTask], protocol: Protocol
) -> float:
    """The median convergence time every gain is calibrated to: the
    protocol's target, else the reference method's at gain 1."""
    if calibration.target_time is not None:
        return calibration.target_time
    from hjb_drake.benchmark.methods import make_method

    target, _ = median_convergence_time(
        make_method(calibration.reference_method), tasks, protocol
    )
    return target


def calibrate_methods(
    methods: list[Method],
    tasks: list[RegulationTask],
    protocol: Protocol,
    calibration: CalibrationProtocol,
    target_time: float,
    report=None,
) -> list[CalibrationResult]:
    """Calibrates every method's gain to `target_time` on `tasks` (see the
    module docstring); `report(method, result)` is called after each."""
    results = []
    for method in methods:
        result = calibrate_gain(
            method,
            tasks,
            protocol,
            target_time,
            tolerance=calibration.tolerance,
            max_evaluations=calibration.max_evaluations,
        )
        results.append(result)
        if report is not None:
            report(method, result)
    return results


def load_calibration(path, methods: list[str]) -> list[CalibrationResult]:
    """Reads the calibration a run wrote (``calibration.json``), in the order
    of `methods`; a method missing from it is an error naming the file."""
    records = {r["method"]: r for r in json.loads(Path(path).read_text())}
    missing = [name for name in methods if name not in records]
    if missing:
        raise ValueError(f"{path}: no calibration for {', '.join(missing)}")
    results = []
    for name in methods:
        record = dict(records[name])
        record["history"] = [tuple(h) for h in record.get("history", [])]
        results.append(CalibrationResult(**record))
    return results
