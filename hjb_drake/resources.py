"""The files that ship inside the package: the models and the scenario files.

Everything the package reads at run time is found here through
``importlib.resources``, so an installed wheel works from any directory and
nothing depends on a repository checkout.

A scenario is named on the command line as ``FILE[:NAME]``, or by the bare
NAME of a packaged scenario (``regulation``, ``table_pick``): `resolve_spec`
turns either into a file and a name.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

import yaml


def _package_dir(name: str) -> Path:
    # The package is installed as plain files (pip never installs a wheel
    # zipped), so its data has a real path Drake's parser can read.
    path = Path(str(files("hjb_drake").joinpath(name)))
    if not path.is_dir():
        raise FileNotFoundError(f"hjb_drake's {name}/ is missing from {path.parent}")
    return path


# The models: package://hjb_drake_models/... resolves here (its package.xml).
MODELS_DIR = _package_dir("model/models")
MODELS_PACKAGE_XML = MODELS_DIR / "package.xml"

# The packaged scenario files, in the order `hjb-drake list` shows them.
SCENARIOS_DIR = _package_dir("scenarios")
EPISODE_SCENARIOS = SCENARIOS_DIR / "scenarios.yaml"
WAREHOUSE_SCENARIOS = SCENARIOS_DIR / "warehouse.yaml"
PACKAGED_SCENARIO_FILES = (EPISODE_SCENARIOS, WAREHOUSE_SCENARIOS)


def packaged_scenario_names(path: Path) -> list[str]:
    """The top-level scenario names of a packaged scenario file (``kind``
    says what the file holds, keys that start with ``_`` hold YAML anchors:
    neither is a scenario)."""
    root = yaml.compose(path.read_text())
    return [
        key.value
        for key, _ in root.value
        if key.value != "kind" and not str(key.value).startswith("_")
    ]


def find_packaged_scenario(name: str) -> Path | None:
    """The packaged file that holds scenario `name`, or None."""
    for path in PACKAGED_SCENARIO_FILES:
        if name in packaged_scenario_names(path):
            return path
    return None


class UnknownScenarioError(LookupError):
    """A scenario spec names neither a file nor a packaged scenario."""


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
    packaged = SCENARIOS_DIR / filename
    if Path(filename).name == filename and packaged.is_file():
        return packaged, name or None
    if not colon and "/" not in spec and not spec.endswith((".yaml", ".yml")):
        found = find_packaged_scenario(spec)
        if found is not None:
            return found, spec
        known = [n for f in PACKAGED_SCENARIO_FILES for n in packaged_scenario_names(f)]
        raise UnknownScenarioError(
            f"{spec}: no such scenario file, nor a packaged scenario "
            f"(packaged: {', '.join(known)})"
        )
    raise UnknownScenarioError(f"{filename}: no such scenario file")
