"""Callbacks a system hands to Drake without keeping itself alive.

pydrake 1.58 frees a diagram of Python systems once nothing refers to it,
except where a system's abstract output port computes with a bound method of
the system itself: the port's calc then holds the system through C++, out of
the garbage collector's sight, and the system keeps its whole diagram (the
plant, SceneGraph, the contexts) alive. Measured: 2.1 MB an episode kept in
a benchmark worker, every episode. ``weak_method`` breaks that reference.
(drake 1.51 keeps every Python system alive whatever its callbacks: nothing
here can free those; ``pydrake_frees_python_systems`` tells which pydrake
runs.)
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
    ports' calculations)."""
    reference = weakref.WeakMethod(method)

    def call(*args):
        return reference()(*args)

    call.__name__ = method.__name__
    call.__qualname__ = method.__qualname__
    return call


class _Probe(LeafSystem):
    pass


@functools.cache
def pydrake_frees_python_systems() -> bool:
    """Whether this pydrake frees a diagram's Python-defined systems once
    nothing refers to the diagram (drake 1.58 does; 1.51 keeps every one
    alive, and with it the whole diagram). Found by building one: about a
    millisecond, once per process."""
    builder = DiagramBuilder()
    builder.AddSystem(_Probe())
    builder.Build()
    del builder
    for _ in range(10):
        if gc.collect() == 0:
            break
    return not any(type(o) is _Probe for o in gc.get_objects())
