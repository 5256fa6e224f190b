"""The benchmark programs, one module each with a ``main(argv)``: what
``hjb-drake benchmark NAME`` runs and what the repository's scripts
(``benchmarks/*.py``, ``examples/run_table_benchmark.py``) call.

Each writes its results under the working directory (``docs/results/`` by
default, the repository's committed results when run from its root)."""

# Benchmark name (its module here, hjb_drake.benchmark.drivers.<name>) ->
# the repository script that calls it.
DRIVERS = {
    "table1": "examples/run_table_benchmark.py",
    "scenarios": "benchmarks/scenario_table.py",
    "avoidance": "benchmarks/avoidance.py",
    "faults": "benchmarks/faults.py",
    "performance": "benchmarks/performance.py",
    "conveyor": "benchmarks/conveyor.py",
    "reproduce": "benchmarks/reproduce.py",
    "scaling": "benchmarks/scaling.py",
    "memory": "benchmarks/memory.py",
}
