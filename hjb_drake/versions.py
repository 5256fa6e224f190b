"""What a result was made with: the Python, Drake and numpy versions and the
machine's core count, as one line for the header of a generated page."""

from __future__ import annotations

import os
import platform
from importlib.metadata import PackageNotFoundError, version

import numpy as np


def drake_version() -> str:
    """The installed Drake's version (``unknown`` outside a pip install)."""
    try:
        return version("drake")
    except PackageNotFoundError:
        return "unknown"


def software_versions() -> str:
    """``Python 3.11.7, drake 1.51.1, numpy 2.4.6, 2 cores (Linux x86_64)``."""
    return (
        f"Python {platform.python_version()}, drake {drake_version()}, "
        f"numpy {np.__version__}, {os.cpu_count()} cores "
        f"({platform.system()} {platform.machine()})"
    )


def provenance_line() -> str:
    """The header line of a generated page: what wrote it."""
    return f"Written with {software_versions()}."
