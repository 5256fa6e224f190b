"""Fair comparison (paper V-D): scale each method's gain so that all reach
the same median convergence time on a calibration set.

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
