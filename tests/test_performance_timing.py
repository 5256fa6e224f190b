"""How benchmarks/performance.py times what its ratios compare: alternated,
each timed pass after an untimed one of its own (no timing asserted)."""

import types

import numpy as np

from hjb_drake.benchmark.drivers import performance


def test_alternated_rounds_warm_each_pass_and_interleave_them():
    calls = []

    def pass_of(name):
        def run():
            calls.append(name)
            return np.array([float(len(calls))])

        return run

    times = performance.alternated_rounds({"a": pass_of("a"), "b": pass_of("b")}, 3)
    # Round after round, each pass twice in a row (untimed, then timed).
    assert calls == ["a", "a", "b", "b"] * 3
    # Only the timed passes' results are kept, in round order.
    assert times["a"].tolist() == [2.0, 6.0, 10.0]
    assert times["b"].tolist() == [4.0, 8.0, 12.0]


def test_best_wall_times_alternate_the_runs_and_keep_each_ones_shortest(
    monkeypatch,
):
    calls = []
    runs = {"ours": lambda: calls.append("ours"), "minimal": lambda: calls.append("m")}
    # A clock whose readings make ours take 3, 1, 2, 4 s and the minimal loop
    # 5, 6, 2, 7 s, round after round.
    durations = iter([3.0, 5.0, 1.0, 6.0, 2.0, 2.0, 4.0, 7.0])
    readings = []
    for duration in durations:
        start = readings[-1] + 1.0 if readings else 0.0
        readings += [start, start + duration]
    clock = iter(readings)
    monkeypatch.setattr(
        performance, "time", types.SimpleNamespace(perf_counter=lambda: next(clock))
    )
    best = performance._best_wall_times(runs, 4)
    assert calls == ["ours", "m"] * 4
    assert best == {"ours": 1.0, "minimal": 2.0}
