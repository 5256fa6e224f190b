"""The obstacle problem, measured: the paper's law, hjb_avoid, Drake's
DiffIK and Drake's DiffIK with its collision constraint on the benchmark's midway-obstacle regulation tasks (Table I's set),
beside the same tasks without the obstacle, with the sphere replaced by the
cube or the cylinder inscribed in it, and with the sphere moving across the
start-goal line.

The program is `hjb_drake.benchmark.drivers.avoidance` (`hjb-drake benchmark avoidance`
runs the same); `--help` lists its flags."""

import sys

from hjb_drake.benchmark.drivers.avoidance import main

if __name__ == "__main__":
    sys.exit(main())
