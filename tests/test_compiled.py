"""``hjb_drake.compiled``: the kernels' numba decorator, cached where numba
can cache and compiled in the process where it cannot."""

import types
import warnings

import numpy as np
import pytest

from hjb_drake import compiled as compiled_module
from hjb_drake.compiled import KernelCacheWarning, compiled


def _scaled_sum(x, s):
    total = 0.0
    for value in x:
        total += value
    return total / s


def _function_without_a_source_file():
    # numba caches a function beside its source file or under the user's
    # cache directory, named after that file: the same function with no
    # file has no cache location, as on a read-only install.
    code = _scaled_sum.__code__.replace(co_filename="<no source file>")
    return types.FunctionType(code, _scaled_sum.__globals__, "scaled_sum")


def test_a_kernel_numba_cannot_cache_is_compiled_in_the_process_with_one_warning(
    monkeypatch,
):
    monkeypatch.setattr(compiled_module, "_warned", False)
    with pytest.warns(KernelCacheWarning, match="NUMBA_CACHE_DIR"):
        kernel = compiled(_function_without_a_source_file())
    assert kernel(np.array([1.0, 2.0, 3.0]), 2.0) == 3.0
    # numpy's floating-point semantics: no ZeroDivisionError.
    assert kernel(np.array([1.0]), 0.0) == np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = compiled(_function_without_a_source_file())
    assert again(np.array([4.0]), 4.0) == 1.0


def test_a_kernel_with_a_cache_location_compiles_without_a_warning(monkeypatch):
    monkeypatch.setattr(compiled_module, "_warned", False)

    def double(x):
        return 2.0 * x

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        kernel = compiled(double)
    assert kernel(1.5) == 3.0
    assert not compiled_module._warned
    # numba's on-disk cache, not its no-cache stand-in (NullCache).
    assert type(kernel._cache).__name__ == "FunctionCache"


def test_the_package_kernels_keep_their_machine_code_on_disk():
    from hjb_drake.control import hjb_kernel
    from hjb_drake.control.avoid import cost_kernel, filters
    from hjb_drake.control.baselines import rnn
    from hjb_drake.model import serial_chain

    for kernel in (
        hjb_kernel.regulation_tick,
        hjb_kernel.hjb_feedback,
        serial_chain.pose_and_jacobian,
        serial_chain.points_and_jacobians,
        cost_kernel.watched_pairs,
        cost_kernel.pair_terms,
        filters.guarded_feedback,
        filters.approach_speed_scale,
        rnn.integrate_network,
    ):
        assert type(kernel._cache).__name__ == "FunctionCache", kernel


def test_other_numba_errors_are_not_hidden(monkeypatch):
    def refuse(**options):
        raise RuntimeError("something else")

    monkeypatch.setattr(compiled_module.numba, "njit", refuse)
    with pytest.raises(RuntimeError, match="something else"):
        compiled(lambda x: x)
