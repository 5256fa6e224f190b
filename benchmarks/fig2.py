"""The paper's Fig. 2: its three experiments for the paper's law,
hjb_reach and ADP, in its five panels, as one figure and a page.

The program is `hjb_drake.benchmark.drivers.fig2` (`hjb-drake benchmark fig2`
runs the same); `--help` lists its flags. The committed page:
``python benchmarks/fig2.py --output-dir docs/results``."""

import sys

from hjb_drake.benchmark.drivers.fig2 import main

if __name__ == "__main__":
    sys.exit(main())
