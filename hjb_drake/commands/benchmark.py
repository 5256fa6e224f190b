"""``hjb-drake benchmark``: runs one of the repository's benchmark scripts.

The benchmarks stay scripts (``examples/run_table_benchmark.py``,
``benchmarks/*.py``); this command
imports the one named and calls its ``main(argv)`` with the remaining
arguments, so ``hjb-drake benchmark table1 --smoke`` is
``python examples/run_table_benchmark.py --smoke``. They need the repository
checkout (an editable install), not only the installed package.
"""

from __future__ import annotations

import argparse
import importlib.util
import inspect
import sys
from pathlib import Path

from hjb_drake.cli import REPO_ROOT

# Benchmark name -> its script, relative to the repository root.
BENCHMARKS = {
    "table1": Path("examples/run_table_benchmark.py"),
    "scenarios": Path("benchmarks/scenario_table.py"),
    "avoidance": Path("benchmarks/avoidance.py"),
    "faults": Path("benchmarks/faults.py"),
    "performance": Path("benchmarks/performance.py"),
    "conveyor": Path("benchmarks/conveyor.py"),
}


def add_parser(subparsers) -> argparse.ArgumentParser:
    lines = "\n".join(f"  {name:10s} {path}" for name, path in BENCHMARKS.items())
    parser = subparsers.add_parser(
        "benchmark",
        help="run a benchmark (" + ", ".join(BENCHMARKS) + ")",
        description="Runs a benchmark script's main with the arguments after "
        "its name; `hjb-drake benchmark NAME --help` shows that script's flags.",
        epilog=f"benchmarks:\n{lines}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("name", choices=list(BENCHMARKS), metavar="NAME")
    parser.add_argument(
        "arguments", nargs=argparse.REMAINDER, help="passed to the benchmark"
    )
    parser.set_defaults(func=execute)
    return parser


def load_benchmark(name: str):
    """Imports the script of benchmark `name` as a module."""
    path = REPO_ROOT / BENCHMARKS[name]
    if not path.is_file():
        raise FileNotFoundError(
            f"{path}: benchmark script missing (the benchmarks need the repository "
            "checkout: pip install -e .)"
        )
    spec = importlib.util.spec_from_file_location(f"hjb_benchmark_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def execute(args: argparse.Namespace) -> int:
    """Runs the benchmark; returns its exit code."""
    try:
        module = load_benchmark(args.name)
    except FileNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if inspect.signature(module.main).parameters:
        # (argparse in the script names itself after sys.argv[0].)
        program, sys.argv[0] = sys.argv[0], f"hjb-drake benchmark {args.name}"
        try:
            return module.main(args.arguments)
        finally:
            sys.argv[0] = program
    # A script whose main takes no arguments: it has no flags but --help.
    if args.arguments in (["-h"], ["--help"]):
        print(module.__doc__)
        return 0
    if args.arguments:
        print(
            f"error: benchmark {args.name} takes no arguments "
            f"(got {' '.join(args.arguments)})",
            file=sys.stderr,
        )
        return 2
    return module.main()
