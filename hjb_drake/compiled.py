"""How this package compiles its kernels with numba: ``compiled``.

Every kernel follows numpy's floating-point semantics (``error_model
="numpy"``: a division by zero gives inf or NaN, never an exception) and
keeps its machine code in numba's on-disk cache, so that a process loads
it in about 0.25 s instead of compiling it for about 8 s. numba caches
beside the source when that is writable, else in the user's cache
directory, or in ``NUMBA_CACHE_DIR`` when that is set. Where none of these
is writable (a read-only install with a read-only home, as in some
containers and cluster sandboxes) numba refuses ``cache=True`` at import;
the kernels are then compiled in each process instead, and one warning
says so and how to give them a cache.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import numba
from numba.core import event


class KernelCacheWarning(RuntimeWarning):
    """numba has nowhere to cache the kernels: each process compiles them."""


_warned = False


def compiled(function):
    """``function`` compiled by numba in nopython mode, cached on disk
    when a cache location is writable."""
    try:
        return numba.njit(cache=True, error_model="numpy")(function)
    except RuntimeError as error:
        if "no locator available" not in str(error):
            raise
    _warn_once()
    return numba.njit(cache=False, error_model="numpy")(function)


def _warn_once() -> None:
    global _warned
    if _warned:
        return
    _warned = True
    warnings.warn(
        "hjb_drake: numba has no writable cache location here (the package "
        "and the user's cache directory are read-only), so its kernels are "
        "compiled in every process (about 8 s); set NUMBA_CACHE_DIR to a "
        "writable directory to compile them once",
        KernelCacheWarning,
        stacklevel=3,
    )


class _FirstCompileListener(event.Listener):
    """Calls `announce` when the first of this package's kernels starts to
    compile in this process (numba emits ``numba:compile`` only for a real
    compilation: a kernel loaded from the on-disk cache emits nothing)."""

    def __init__(self, announce: Callable[[str], None]):
        self._announce = announce
        self._done = False

    def on_start(self, ev) -> None:
        dispatcher = ev.data.get("dispatcher") if ev.data else None
        module = getattr(getattr(dispatcher, "py_func", None), "__module__", "")
        if self._done or not str(module).startswith("hjb_drake."):
            return
        self._done = True
        self._announce(
            "compiling hjb_drake's kernels for this machine (numba: once, "
            "about 20-40 s; later runs load them from numba's cache)"
        )

    def on_end(self, ev) -> None:
        pass


def announce_first_compilation(announce: Callable[[str], None]) -> None:
    """Has `announce` called with one line when this process first compiles
    one of the package's kernels (the CLI prints it: the first run would
    otherwise sit at 0 % while numba compiles)."""
    event.register("numba:compile", _FirstCompileListener(announce))
