"""The rendered warehouse camera against the truth (distance, occlusion,
the belt, mount and lighting faults, cost per frame) and in pick-and-place
runs beside the pose-noise camera.

The program is `hjb_drake.benchmark.drivers.camera` (`hjb-drake benchmark camera`
runs the same); `--help` lists its flags."""

import sys

from hjb_drake.benchmark.drivers.camera import main

if __name__ == "__main__":
    sys.exit(main())
