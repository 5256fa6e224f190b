"""The files that ship inside the package: the models and the scenario files.

Everything the package reads at run time is found here through
``importlib.resources``, so an installed wheel works from any directory and
nothing depends on a repository checkout.

A bare packaged file name (``scenarios.yaml``) finds its file from any
directory (`packaged_file`); naming scenarios is `hjb_drake.scenario_files`'s.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path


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


def packaged_file(filename: str) -> Path | None:
    """The packaged scenario file named `filename` (a bare file name, e.g.
    ``scenarios.yaml``) when no such file is in the working directory."""
    path = Path(filename)
    packaged = SCENARIOS_DIR / filename
    if not path.exists() and path.name == filename and packaged.is_file():
        return packaged
    return None
