"""Where a run's files go, checked before it runs, and written whole.

A command plans its output paths first (`plan_output_files`): the output
folder is created, every path is checked to be writable as a file, and a
scenario's name becomes a plain file name inside the folder (never a path
that leaves it). Each file is then written to a temporary name beside it
and renamed into place (`write_atomically`), so an interrupted or failed
write leaves the previous file or none, never half of one.
"""

from __future__ import annotations

import os
import re
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path

from hjb_drake.loading import ScenarioError


class OutputPathError(ScenarioError):
    """An output path that cannot be written (the message names it)."""


def file_stem(name: str) -> str:
    """`name` as a file name: path separators and anything but letters,
    digits, ``.``, ``_`` and ``-`` become ``_``, with no leading dot (no
    hidden file, no ``..``); ``scenario`` when nothing is left."""
    stem = re.sub(r"[^A-Za-z0-9._-]", "_", str(name)).lstrip(".")
    return stem or "scenario"


def check_output_file(path: Path, what: str) -> None:
    """Raises OutputPathError, its message starting with `what` (the flag
    that gave the path, or "output"), when `path` cannot be written; makes
    its folder."""
    path = Path(path)
    if path.is_dir():
        raise OutputPathError(f"{what} {path}: is a directory, not a file")
    parent = path.parent
    if parent.exists() and not parent.is_dir():
        raise OutputPathError(f"{what} {path}: {parent} is a file, not a directory")
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputPathError(
            f"{what} {path}: cannot create {parent}: {exc.strerror}"
        ) from None
    # (A file made and removed there: permissions, read-only mounts and
    # pseudo file systems alike; os.access says yes to root everywhere.)
    try:
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        raise OutputPathError(
            f"{what} {path}: {parent} is not writable ({exc.strerror})"
        ) from None


def plan_output_files(
    output_dir,
    name: str,
    suffixes: Mapping[str, str],
    overrides: Mapping[str, object | None] | None = None,
    flags: Mapping[str, str] | None = None,
) -> dict[str, Path]:
    """The paths a run writes, checked (and their folders created) before
    it runs: ``<output_dir>/<file_stem(name)><suffix>`` for each kind, or
    the path `overrides` gives for that kind.

    Args:
        output_dir: the output folder (created when missing).
        name: the scenario's name (made a file name: `file_stem`).
        suffixes: kind -> suffix, e.g. ``{"html": ".html"}``.
        overrides: kind -> an explicit path (``--html OUT``), or None.
        flags: kind -> the command-line flag that gave its override, for
            the message (``--<kind>`` by default).

    Raises:
        OutputPathError: naming the first path that cannot be written.
    """
    output_dir = Path(output_dir)
    if output_dir.exists() and not output_dir.is_dir():
        raise OutputPathError(f"--output-dir {output_dir}: is a file, not a directory")
    overrides = overrides or {}
    flags = flags or {}
    stem = file_stem(name)
    paths = {}
    # The explicit paths first: one that cannot be written leaves no output
    # folder made for the others.
    for kind in sorted(suffixes, key=lambda kind: overrides.get(kind) is None):
        given = overrides.get(kind)
        if given is None:
            try:
                output_dir.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise OutputPathError(
                    f"--output-dir {output_dir}: cannot be created: {exc.strerror}"
                ) from None
        path = (
            Path(given) if given is not None else output_dir / f"{stem}{suffixes[kind]}"
        )
        what = flags.get(kind, f"--{kind}") if given is not None else "output"
        check_output_file(path, what)
        paths[kind] = path
    return {kind: paths[kind] for kind in suffixes}


def write_atomically(path, write: Callable[[Path], object]) -> Path:
    """Calls ``write(temporary)`` for a temporary file beside `path` (same
    suffix, so writers that read the format from it still do), then renames
    it to `path`; on any error the temporary is removed and `path` is left
    as it was. Returns `path`."""
    path = Path(path)
    temporary = path.with_name(f".{path.stem}.partial-{os.getpid()}{path.suffix}")
    try:
        write(temporary)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)
    return path
