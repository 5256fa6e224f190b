"""Callbacks a system hands to Drake without keeping itself alive.

A system's calc or event handler that is a bound method of the system holds
the system through C++, out of the garbage collector's sight, and the
system then keeps its whole diagram (the plant, SceneGraph, the contexts)
alive: measured, 2.1 MB an episode kept in a benchmark worker, every
episode. pydrake 1.58 frees that cycle for a vector output port's calc and
an event's handler, not for an abstract output port's or a cache entry's
calc; pydrake 1.51 on Python 3.10 not for a vector output port's calc
either. Every system of ours therefore hands Drake ``weak_method``s. (pydrake 1.51 on Python 3.11
keeps even a bare ``LeafSystem()`` of a built diagram alive: nothing here
frees those; ``pydrake_frees_python_systems`` tells which pydrake runs.)
"""

from __future__ import annotations

import functools
import gc
import weakref
from collections.abc import Callable

from pydrake.systems.framework import DiagramBuilder, LeafSystem


def weak_method(method) -> Callable:
    """A function calling the bound `method` through a weak reference to its
    object (the object must outlive every call, as a system outlives its
    ports' calculations and its events). The method's function and a plain
    weak reference, not a ``weakref.WeakMethod`` (a Python class): a call
    costs 0.2 µs more than the bound method's, against 1.2 µs (measured)."""
    function = method.__func__
    reference = weakref.ref(method.__self__)

    def call(*args, **kwargs):
        return function(reference(), *args, **kwargs)

    call.__name__ = method.__name__
    call.__qualname__ = method.__qualname__
    return call


class _BareSystem(LeafSystem):
    pass


@functools.cache
def pydrake_frees_python_systems() -> bool:
    """Whether this pydrake frees a built diagram's Python-defined systems
    once nothing refers to the diagram (1.58 does; 1.51 does on Python 3.10
    and not on 3.11). Where it does, an episode's diagram is freed after the
    run (tests/test_memory.py). Found by building one, once per process
    (about a millisecond)."""
    builder = DiagramBuilder()
    builder.AddSystem(_BareSystem())
    builder.Build()
    del builder
    for _ in range(10):
        if gc.collect() == 0:
            break
    return not any(type(o) is _BareSystem for o in gc.get_objects())
