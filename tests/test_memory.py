"""An episode's diagram is freed once the run is over, on every path a user
drives from Python (both plants, every controller kind, the warehouse, a
benchmark job): nothing keeps it alive. What did, 2.1 MB an episode: a
held CacheEntry, a bound method as an abstract port's or a cache entry's
calc, a GeometryId returned by the plant (each on drake 1.58); a bound
method as a vector output port's calc (drake 1.51 with Python 3.10); and on
drake 1.51 with Python 3.11, any system class without ``__slots__``
(hjb_drake.systems.callbacks says why).

The counts come from a process of their own (tests/memory_probe.py), so
that what earlier tests of the suite left alive does not count."""

import ast
import importlib
import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest
from pydrake.systems.framework import Diagram, LeafSystem

import hjb_drake
from hjb_drake.controllers import controllers
from hjb_drake.systems.callbacks import keeps_diagram_alive

PROBE = Path(__file__).with_name("memory_probe.py")
CASES = [
    "regulation",
    "regulation_dynamic",
    "tracking_circle",
    *(
        f"regulation_obstacle_{config.__name__}"
        for config in [spec.config_type for spec in controllers()]
    ),
    "table_pick",
    "conveyor_pick",
    "benchmark_jobs",
]


def _probe(cases: list[str]) -> dict:
    """The probe's counts for `cases`."""
    done = subprocess.run(
        [sys.executable, str(PROBE), *cases],
        check=False,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-4000:]
    return json.loads(done.stdout.splitlines()[-1])["cases"]


@pytest.fixture(scope="module")
def counts() -> dict:
    return _probe(CASES)


@pytest.mark.parametrize("case", CASES)
def test_an_episode_frees_its_diagram(counts, case):
    count = counts[case]
    # One more run after the warm-up leaves no more diagrams alive (on
    # failure, the message says what refers to the one left).
    assert count["after"] == count["before"], json.dumps(count, indent=1)


def test_the_probe_counts_a_diagram_kept_alive():
    # The count can fail: a run that keeps its diagram counts one.
    count = _probe(["kept_alive"])["kept_alive"]
    assert count["after"] - count["before"] == 1
    assert count["referrers"], "no referrer reported"


def _system_classes() -> list[type]:
    """Every system class the package defines (its modules imported)."""
    for module in pkgutil.walk_packages(hjb_drake.__path__, "hjb_drake."):
        if not module.name.endswith(".__main__"):
            importlib.import_module(module.name)
    found, todo = [], [LeafSystem, Diagram]
    while todo:
        for subclass in todo.pop().__subclasses__():
            todo.append(subclass)
            if subclass.__module__.startswith("hjb_drake."):
                found.append(subclass)
    return found


def test_every_system_class_declares_slots():
    # A system class without __slots__ keeps every diagram holding one of
    # its systems alive on drake 1.51 with Python 3.11; the probe covers
    # the shipped paths, this every system class.
    classes = _system_classes()
    assert len(classes) >= 25, classes
    missing = [
        f"{cls.__module__}.{cls.__qualname__}"
        for cls in classes
        if "__slots__" not in vars(cls)
    ]
    assert not missing, missing


def test_a_system_class_with_slots_frees_its_diagram():
    class Slotted(LeafSystem):
        __slots__ = ()

        def __init__(self):
            super().__init__()
            self._port = self.DeclareVectorInputPort("u", 1)
            self._self = self  # a cycle through the system itself

    assert not keeps_diagram_alive(Slotted)


# The yardstick of benchmarks/performance.py, which is no product code.
_STRONG_CALLBACKS_ALLOWED = {"hjb_drake/benchmark/minimal_loop.py"}


def _method_names(paths: list[Path]) -> set[str]:
    """The names of the methods the classes of `paths` define."""
    return {
        item.name
        for path in paths
        for node in ast.walk(ast.parse(path.read_text()))
        if isinstance(node, ast.ClassDef)
        for item in node.body
        if isinstance(item, ast.FunctionDef)
    }


def _strong_callbacks(path: Path, methods: set[str]) -> list[str]:
    """The Declare*Output*/Declare*Event*/Declare*Cache* calls in `path` that
    hand Drake a bound method of `self` (one of `methods`), or a
    functools.partial of one, rather than a ``weak_method``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr.startswith("Declare")
            and any(kind in node.func.attr for kind in ("Output", "Event", "Cache"))
        ):
            continue
        for argument in [*node.args, *(k.value for k in node.keywords)]:
            if isinstance(argument, ast.Call) and ast.unparse(argument.func) in (
                "functools.partial",
                "partial",
            ):
                argument = argument.args[0]
            if (
                isinstance(argument, ast.Attribute)
                and isinstance(argument.value, ast.Name)
                and argument.value.id == "self"
                and argument.attr in methods
            ):
                found.append(f"{path}:{node.lineno}: {ast.unparse(argument)}")
    return found


def test_every_system_hands_drake_weak_methods():
    # A bound method as a port's calc or an event's handler keeps the
    # system, and its diagram, alive on some pydrake (see above); the memory
    # probe covers the shipped scenes, this every system.
    root = Path(__file__).resolve().parents[1]
    paths = sorted((root / "hjb_drake").rglob("*.py"))
    methods = _method_names(paths)
    found = [
        line
        for path in paths
        if str(path.relative_to(root)) not in _STRONG_CALLBACKS_ALLOWED
        for line in _strong_callbacks(path, methods)
    ]
    assert not found, "\n".join(found)
    # (The check can fail: the yardstick hands Drake its own bound method.)
    yardstick = root / "hjb_drake/benchmark/minimal_loop.py"
    strong = _strong_callbacks(yardstick, methods)
    assert [line.rpartition(": ")[2] for line in strong] == ["self._update"]


def test_the_memory_benchmark_writes_a_section_per_toolchain(tmp_path):
    from hjb_drake.benchmark.drivers import memory

    page = tmp_path / "memory.md"
    # An earlier run's section on another toolchain stays on the page.
    page.write_text("# Memory\n\n## Python 0.0, drake 0.0\n\nother's table\n")
    argv = ["--episodes", "2", "--first", "1", "--paths", "sweep"]
    assert memory.main([*argv, "--output", str(page)]) == 0
    text = page.read_text()
    assert "## Python 0.0, drake 0.0\n\nother's table" in text
    assert f"## {memory._toolchain()}" in text
    row = next(line for line in text.splitlines() if line.startswith("| run_scen"))
    # Readings after episodes 1 and 2, the growth, no diagram kept.
    cells = [cell.strip() for cell in row.strip("|").split("|")]
    assert float(cells[1]) > 0 and float(cells[2]) > 0
    assert cells[5] == "0"
