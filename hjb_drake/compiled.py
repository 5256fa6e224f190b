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

import numba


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
