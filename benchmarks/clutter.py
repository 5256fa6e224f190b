"""Reaching among obstacles on tasks sampled unlike the paper's: hjb_reach,
the hybrid (hjb_reach + a global planner when it stalls) and hjb_reach on
the same tasks without obstacles; converged, obstacle and self contacts,
clearance, ANTC ratio, planner calls.

The program is `hjb_drake.benchmark.drivers.clutter`; `--help` lists its
flags."""

import sys

from hjb_drake.benchmark.drivers.clutter import main

if __name__ == "__main__":
    sys.exit(main())
