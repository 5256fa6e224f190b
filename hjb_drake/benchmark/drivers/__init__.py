"""The benchmark programs, one module each with a ``main(argv)``: what
``hjb-drake benchmark NAME`` runs and what the repository's scripts
(``benchmarks/*.py``, ``examples/run_table_benchmark.py``) call.

Each writes its results under the working directory: under ``outputs/``
when not told where (`hjb_drake.output_files.OUTPUTS`), never over the
repository's committed pages; a maintainer regenerates those by naming them
(``--output-dir docs/results``, ``--out docs/results``, ``--output
docs/performance.md``: each driver's ``--help`` says which)."""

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
    "fig2": "benchmarks/fig2.py",
    "memory": "benchmarks/memory.py",
    "camera": "benchmarks/camera.py",
    "servo": "benchmarks/servo.py",
}
