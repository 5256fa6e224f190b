"""The visual servoing laws (the HJB image-space law, IBVS, PBVS) on a
free-flying camera: converged, features in view, path length.

The program is `hjb_drake.benchmark.drivers.servo` (`hjb-drake benchmark servo`
runs the same); `--help` lists its flags."""

import sys

from hjb_drake.benchmark.drivers.servo import main

if __name__ == "__main__":
    sys.exit(main())
