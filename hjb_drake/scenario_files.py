"""Finding scenarios: which file and entry a command-line spec names, the
scenarios a file holds and their kind.

A scenario is named as ``FILE[:NAME]``, or by the bare NAME of a packaged
scenario (``regulation``, ``table_pick``): `resolve_spec` turns either into a
file and a name. Reading the scenario itself is `hjb_drake.loading`'s.
"""

from __future__ import annotations

from pathlib import Path

from hjb_drake.loading import (
    ScenarioError,
    raw_kind,
    read_scenario_root,
    resolve_scenario_file,
    scenario_keys,
)
from hjb_drake.resources import PACKAGED_SCENARIO_FILES, packaged_file


class UnknownScenarioError(ScenarioError):
    """A scenario spec names neither a file nor a packaged scenario."""


def scenario_names(filename) -> list[str]:
    """The scenarios of a scenario file (a path, or a packaged file's name):
    its top-level keys in file order, except ``kind`` and those starting with
    ``_`` (kept for YAML anchors)."""
    return scenario_keys(read_scenario_root(resolve_scenario_file(str(filename))))


def file_kind(filename) -> str:
    """The kind of scenarios a file holds (its top-level ``kind``; none:
    ``episode``)."""
    path = resolve_scenario_file(str(filename))
    try:
        return raw_kind(read_scenario_root(path))
    except ScenarioError as exc:
        if str(exc).startswith(str(path)):
            raise
        raise ScenarioError(f"{path}: {exc}") from None


def find_packaged_scenario(name: str) -> Path | None:
    """The packaged file that holds scenario `name`, or None."""
    for path in PACKAGED_SCENARIO_FILES:
        if name in scenario_names(path):
            return path
    return None


def resolve_spec(spec: str) -> tuple[Path, str | None]:
    """The scenario file and name that ``FILE[:NAME]`` or a packaged
    scenario's bare ``NAME`` refers to.

    In order: an existing file (a path that contains a colon included);
    ``FILE:NAME`` with an existing FILE; a packaged file by its name
    (``warehouse.yaml[:NAME]``); a packaged scenario by its name. Anything
    else raises `UnknownScenarioError` saying what was looked for."""
    path = Path(spec)
    if path.exists():
        return path, None
    filename, colon, name = spec.rpartition(":")
    if colon and filename and Path(filename).exists():
        return Path(filename), name or None
    if not colon:
        filename, name = spec, ""
    packaged = packaged_file(filename)
    if packaged is not None:
        return packaged, name or None
    if not colon and "/" not in spec and not spec.endswith((".yaml", ".yml")):
        found = find_packaged_scenario(spec)
        if found is not None:
            return found, spec
        known = [n for f in PACKAGED_SCENARIO_FILES for n in scenario_names(f)]
        raise UnknownScenarioError(
            f"{spec}: no such scenario file, nor a packaged scenario "
            f"(packaged: {', '.join(known)})"
        )
    raise UnknownScenarioError(f"{filename}: no such scenario file")
