"""``hjb-drake benchmark``: runs one of the package's benchmark programs.

Each benchmark is a module of `hjb_drake.benchmark.drivers` with a
``main(argv)``; this command imports the one named and calls it with the
remaining arguments, so ``hjb-drake benchmark table1 --smoke`` is
``python examples/run_table_benchmark.py --smoke``. They ship in the package:
an installed wheel runs them from any directory (results go under the
working directory).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from hjb_drake.benchmark.drivers import DRIVERS


def add_parser(subparsers) -> argparse.ArgumentParser:
    lines = "\n".join(f"  {name:12s} = python {path}" for name, path in DRIVERS.items())
    parser = subparsers.add_parser(
        "benchmark",
        help="run a benchmark (" + ", ".join(DRIVERS) + ")",
        description="Runs a benchmark program with the arguments after its "
        "name; `hjb-drake benchmark NAME --help` shows its flags.",
        epilog=f"benchmarks:\n{lines}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("name", choices=list(DRIVERS), metavar="NAME")
    parser.add_argument(
        "arguments", nargs=argparse.REMAINDER, help="passed to the benchmark"
    )
    parser.set_defaults(func=execute)
    return parser


def load_benchmark(name: str):
    """The driver module of benchmark `name`."""
    return importlib.import_module(f"hjb_drake.benchmark.drivers.{name}")


def execute(args: argparse.Namespace) -> int:
    """Runs the benchmark; returns its exit code."""
    module = load_benchmark(args.name)
    # (argparse in the driver names itself after sys.argv[0].)
    program, sys.argv[0] = sys.argv[0], f"hjb-drake benchmark {args.name}"
    try:
        return module.main(args.arguments)
    finally:
        sys.argv[0] = program
