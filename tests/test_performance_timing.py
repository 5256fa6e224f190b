"""How benchmarks/performance.py times what its ratios compare: alternated,
each timed pass after an untimed one of its own (no timing asserted)."""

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


def test_best_wall_times_alternate_the_runs_and_keep_each_ones_shortest():
    calls = []
    runs = {"ours": lambda: calls.append("ours"), "minimal": lambda: calls.append("m")}
    best = performance._best_wall_times(runs, 4)
    assert calls == ["ours", "m"] * 4
    assert set(best) == {"ours", "minimal"}
    assert all(value >= 0.0 for value in best.values())
