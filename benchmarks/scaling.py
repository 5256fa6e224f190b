"""How the Table I protocol's wall time grows with workers (the process
pool and a local Dask cluster), and the expected wall time of the full
protocol on 8 and 64 workers.

The program is `hjb_drake.benchmark.drivers.scaling` (`hjb-drake benchmark
scaling` runs the same); `--help` lists its flags."""

import sys

from hjb_drake.benchmark.drivers.scaling import main

if __name__ == "__main__":
    sys.exit(main())
