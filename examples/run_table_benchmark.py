"""Regenerates the paper's Table I under its protocol (section V-D).

The program is `hjb_drake.benchmark.drivers.table1` (`hjb-drake benchmark table1`
runs the same); `--help` lists its flags."""

import sys

from hjb_drake.benchmark.drivers.table1 import main

if __name__ == "__main__":
    sys.exit(main())
