"""Callbacks a system hands to Drake without keeping itself alive.

A system's calc or event handler that is a bound method of the system holds
the system through C++, out of the garbage collector's sight, and the
system then keeps its whole diagram (the plant, SceneGraph, the contexts)
alive: measured, 2.1 MB an episode kept in a benchmark worker, every
episode. pydrake 1.58 frees that cycle for a vector output port's calc and
an event's handler, not for an abstract output port's or a cache entry's
calc; pydrake 1.51 on Python 3.10 not for a vector output port's calc
either. Every system of ours therefore hands Drake ``weak_method``s.

The other half of a system's part in freeing its diagram is its class's
``__slots__ = ()``: on pydrake 1.51 (pybind11) with Python 3.11, a Python
subclass of a pydrake class that declares no slots gets an instance dict
of its own beside the base's managed one, the collector's traversal
visits it twice, and no cycle through the system is ever freed, the
builder/system/diagram cycle ``DiagramBuilder.AddSystem`` and ``Build``
make among them. ``keeps_diagram_alive`` tells whether a system class does.
"""

from __future__ import annotations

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


def keeps_diagram_alive(system_type: type[LeafSystem]) -> bool:
    """Whether a built diagram holding a `system_type()` (constructed with
    no arguments) stays alive once nothing refers to it, in this pydrake.
    A class without ``__slots__`` does on pydrake 1.51 with Python 3.11
    (see above); one with them does nowhere. About a millisecond."""
    builder = DiagramBuilder()
    system = weakref.ref(builder.AddSystem(system_type()))
    builder.Build()
    del builder
    for _ in range(10):
        if gc.collect() == 0:
            break
    return system() is not None
