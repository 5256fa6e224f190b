"""Picks moving items off the conveyor into the storage box (the paper's
warehouse case II): the HJB tracking law follows each item on the camera's
filtered estimate, with the belt's velocity as its feed-forward.

    python examples/run_conveyor_pick.py
    python examples/run_conveyor_pick.py --belt-speed 0.4 --items 5
    python examples/run_conveyor_pick.py --camera-latency 0.15

Prints the summary (items seen, picked, placed, skipped and why, cycle time
per item, minimum clearance) and writes ``<output-dir>/conveyor_pick.html``
and ``conveyor_pick.png``.
"""

from __future__ import annotations

import sys

from hjb_drake.cli.warehouse import run_warehouse_example, warehouse_argument_parser


def main(argv: list[str] | None = None) -> int:
    parser = warehouse_argument_parser(__doc__.split("\n\n")[0], "conveyor_pick")
    parser.add_argument("--belt-speed", type=float, help="m/s (default 0.2)")
    parser.add_argument("--items", type=int, help="how many items (default 10)")
    parser.add_argument(
        "--camera-latency",
        type=float,
        help="s, of the camera in use (default 0.05)",
    )
    parser.add_argument(
        "--camera-noise",
        type=float,
        help="m per axis: the pose-noise camera instead of the rendered one "
        "(its default 0.001)",
    )
    args = parser.parse_args(argv)

    def adjust(scenario) -> None:
        if args.belt_speed is not None:
            scenario.conveyor.speed = args.belt_speed
        if args.items is not None:
            scenario.conveyor.max_items = args.items
        if args.camera_noise is not None:
            scenario.camera_kind = "pose_noise"
            scenario.camera.position_noise_std = args.camera_noise
            scenario.estimator.measurement_noise_std = args.camera_noise
        if args.camera_latency is not None:
            scenario.set_camera_latency(args.camera_latency)

    return run_warehouse_example(args, adjust)


if __name__ == "__main__":
    sys.exit(main())
