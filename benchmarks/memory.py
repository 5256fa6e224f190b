"""Resident memory over long loops of episodes in one process (a
run_scenario sweep on both plants, every controller kind, the warehouse,
the benchmark runner in-process), written to docs/results/memory.md: run it
once under each interpreter, each run fills its toolchain's section.

The program is `hjb_drake.benchmark.drivers.memory` (`hjb-drake benchmark
memory` runs the same); `--help` lists its flags."""

import sys

from hjb_drake.benchmark.drivers.memory import main

if __name__ == "__main__":
    sys.exit(main())
