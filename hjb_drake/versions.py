"""What a result was made with: the Python, Drake and numpy versions and the
machine's core count and processor, as one line for the header of a
generated page (speeds and, through numpy's CPU-specific BLAS kernels, the
last digits of some results depend on the processor)."""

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


def processor_name() -> str:
    """The processor's model name (Linux's /proc/cpuinfo; else what
    ``platform.processor`` says, or an empty string)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as cpuinfo:
            for line in cpuinfo:
                if line.startswith("model name"):
                    return " ".join(line.partition(":")[2].split())
    except OSError:
        pass
    return platform.processor()


def software_versions() -> str:
    """``Python 3.11.7, drake 1.51.1, numpy 2.4.6, 2 cores (Linux x86_64,
    AMD EPYC)``."""
    machine = f"{platform.system()} {platform.machine()}"
    processor = processor_name().replace("(", "[").replace(")", "]")
    if processor:
        machine += f", {processor}"
    return (
        f"Python {platform.python_version()}, drake {drake_version()}, "
        f"numpy {np.__version__}, {os.cpu_count()} cores ({machine})"
    )


def provenance_line() -> str:
    """The header line of a generated page: what wrote it."""
    return f"Written with {software_versions()}."
