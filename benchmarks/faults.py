"""Fault sweeps: how the HJB controller degrades as each injected fault
(``scenario.faults``) grows, on a few seeded scenarios of
the packaged scenarios.yaml on the kinematic plant and on the dynamic plant
with the command stage.

The program is `hjb_drake.benchmark.drivers.faults` (`hjb-drake benchmark faults`
runs the same); `--help` lists its flags."""

import sys

from hjb_drake.benchmark.drivers.faults import main

if __name__ == "__main__":
    sys.exit(main())
