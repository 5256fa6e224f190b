"""The behaviour reference: a fixed set of runs whose figures a refactoring
must reproduce (``record`` writes benchmarks/reference_set.json, ``check``
compares).

The program is `hjb_drake.benchmark.drivers.reproduce` (`hjb-drake benchmark
reproduce` runs the same); `--help` lists its flags."""

import sys

from hjb_drake.benchmark.drivers.reproduce import main

if __name__ == "__main__":
    sys.exit(main())
