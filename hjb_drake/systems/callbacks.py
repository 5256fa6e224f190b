"""Callbacks a system hands to Drake without keeping itself alive.

pydrake 1.58 frees a diagram of Python systems once nothing refers to it,
except where a system's abstract output port computes with a bound method of
the system itself: the port's calc then holds the system through C++, out of
the garbage collector's sight, and the system keeps its whole diagram (the
plant, SceneGraph, the contexts) alive. Measured: 2.1 MB an episode kept in
a benchmark worker, every episode. ``weak_method`` breaks that reference.
(drake 1.51 keeps an episode's diagram alive whatever its callbacks:
nothing here frees those; ``pydrake_frees_episode_diagrams`` tells which
Drake runs.)
"""

from __future__ import annotations

import weakref
from collections.abc import Callable

from hjb_drake.versions import drake_version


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


# The oldest Drake whose bindings free an episode's diagram of Python systems
# once nothing of ours refers to it. Measured on drake 1.51.1: on Python 3.11
# a bare LeafSystem() in a built diagram is never freed; on 3.10 a bare one
# is, but a system whose vector output port computes with a bound method (a
# path 1.58 frees) keeps its diagram, and an episode's diagram stays alive
# whatever our callbacks are wrapped in. On 1.58 none is kept (tests/
# test_memory.py).
FIRST_DRAKE_FREEING_DIAGRAMS = (1, 58)


def pydrake_frees_episode_diagrams() -> bool:
    """Whether this Drake frees an episode's diagram once the run is over
    (drake >= 1.58; an unknown version, e.g. a source build, counts as
    not)."""
    try:
        release = tuple(int(part) for part in drake_version().split(".")[:2])
    except ValueError:
        return False
    return release >= FIRST_DRAKE_FREEING_DIAGRAMS
