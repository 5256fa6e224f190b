"""Picks items from the cluttered table into the storage box (the paper's
warehouse case I), seen by the simulated eye-to-hand camera.

    python examples/run_table_pick.py
    python examples/run_table_pick.py --no-camera --plant dynamic

Prints the summary (items seen, picked, placed, skipped and why, cycle time
per item, minimum clearance) and writes ``<output-dir>/table_pick.html`` (a
Meshcat replay) and ``table_pick.png`` (the tracking error during each
approach, the phases, the clearance and the perception error).
"""

from __future__ import annotations

import sys

from hjb_drake.cli.warehouse import run_warehouse_example, warehouse_argument_parser


def main(argv: list[str] | None = None) -> int:
    parser = warehouse_argument_parser(__doc__.split("\n\n")[0], "table_pick")
    return run_warehouse_example(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
