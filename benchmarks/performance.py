"""Performance, measured: the control step against Drake's differential IK
and the baselines, simulation speed, growth with obstacles and workers.

The program is `hjb_drake.benchmark.drivers.performance` (`hjb-drake benchmark performance`
runs the same); `--help` lists its flags."""

import sys

from hjb_drake.benchmark.drivers.performance import main

if __name__ == "__main__":
    sys.exit(main())
