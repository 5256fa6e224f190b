"""The conveyor's operating envelope: pick success and cycle time as the
belt speed, the camera's latency and its noise grow
(``conveyor_pick``, kinematic plant, 10 items a run).

The program is `hjb_drake.benchmark.drivers.conveyor` (`hjb-drake benchmark conveyor`
runs the same); `--help` lists its flags."""

import sys

from hjb_drake.benchmark.drivers.conveyor import main

if __name__ == "__main__":
    sys.exit(main())
