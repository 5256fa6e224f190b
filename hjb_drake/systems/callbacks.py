"""Callbacks a system hands to Drake without keeping itself alive.

pydrake 1.58 frees a diagram of Python systems once nothing refers to it,
except where a system's abstract output port computes with a bound method of
the system itself: the port's calc then holds the system through C++, out of
the garbage collector's sight, and the system keeps its whole diagram (the
plant, SceneGraph, the contexts) alive. Measured: 2.1 MB an episode kept in
a benchmark worker, every episode. ``weak_method`` breaks that reference.
(drake 1.51 keeps every Python system alive whatever its callbacks: nothing
here can free those.)
"""

from __future__ import annotations

import weakref
from collections.abc import Callable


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
