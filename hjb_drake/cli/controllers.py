"""``hjb-drake list-controllers``: every registered controller, one line
each, with its scenario tag, what it handles and where it came from."""

from __future__ import annotations

import argparse

from hjb_drake.control.registry import broken_entry_points, controllers


def add_parser(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "list-controllers",
        help="list the registered controllers (ours and installed plug-ins)",
        description="Lists every registered controller: its method name "
        "(for --methods), its scenario tag (controller: !Tag {...}), its "
        "display name, what it handles, and its origin (package and "
        "version, or module). Packages add controllers through "
        "`hjb_drake.controllers` entry points; an entry point that does not "
        "load is listed with why, and makes the exit code 2.",
    )
    parser.set_defaults(func=execute)
    return parser


def execute(args: argparse.Namespace) -> int:
    rows = [
        (
            spec.name,
            f"!{spec.tag}",
            spec.display_name or spec.name,
            spec.handles.describe(),
            spec.origin,
        )
        for spec in controllers()
    ]
    header = ("NAME", "TAG", "DISPLAY NAME", "HANDLES", "ORIGIN")
    widths = [max(len(row[i]) for row in [header, *rows]) for i in range(4)]
    for row in [header, *rows]:
        print("  ".join(f"{cell:<{w}}" for cell, w in zip(row, widths)) + "  " + row[4])
    broken = broken_entry_points()
    for name, why in broken.items():
        print(f"{name}  (entry point not loaded: {why})")
    return 2 if broken else 0
