"""Runs the paper's three scenarios in both plant modes with the default and
the paper's gains, and writes the table to outputs/scenarios.md (the
committed page: ``--output docs/results/scenarios.md``).

The program is `hjb_drake.benchmark.drivers.scenarios` (`hjb-drake benchmark scenarios`
runs the same); `--help` lists its flags."""

import sys

from hjb_drake.benchmark.drivers.scenarios import main

if __name__ == "__main__":
    sys.exit(main())
