"""The package's shape: every module imports on its own, the import graph
between its modules has no cycle, and the public paths users import stay."""

import ast
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "hjb_drake"


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = sorted(_module_name(p) for p in PACKAGE.rglob("*.py"))


def _imports(path: Path, modules: set[str]) -> set[str]:
    """The package's modules `path` imports, at any depth of its code (a
    function-level import counts: it is still a dependency)."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            targets = [base] + [f"{base}.{alias.name}" for alias in node.names]
        else:
            continue
        for target in targets:
            # The deepest module of ours that the name refers to.
            while target and target not in modules:
                target = target.rpartition(".")[0]
            if not target or target == name:
                continue
            found.add(target)
            # Importing a.b.c runs a/b/__init__.py first: the packages on the
            # way are dependencies too (except this module's own packages,
            # which are being imported already).
            parent = target.rpartition(".")[0]
            while parent and parent != "hjb_drake":
                if not (name == parent or name.startswith(parent + ".")):
                    found.add(parent)
                parent = parent.rpartition(".")[0]
    return found


def import_graph() -> dict[str, set[str]]:
    modules = set(MODULES)
    graph = {}
    for path in PACKAGE.rglob("*.py"):
        graph[_module_name(path)] = _imports(path, modules)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle of the graph as a list of modules, or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for child in sorted(graph.get(node, ())):
            if state.get(child) == 1:
                return stack[stack.index(child) :] + [child]
            if state.get(child) is None and (cycle := visit(child)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if state.get(node) is None and (cycle := visit(node)):
            return cycle
    return None


def test_the_import_graph_has_no_cycle():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_cycle_finder_finds_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_pure_math_knows_nothing_of_drake_systems_or_yaml():
    """The laws, the avoidance law and the task-space math import neither
    the systems framework nor YAML."""
    for path in [
        PACKAGE / "control" / "laws.py",
        PACKAGE / "task_space.py",
        *(PACKAGE / "control" / "avoid").glob("*.py"),
    ]:
        text = path.read_text()
        for forbidden in ("pydrake.systems", "import yaml", "hjb_drake.systems"):
            assert forbidden not in text, f"{path.name} imports {forbidden}"


def _import_alone(module: str) -> str | None:
    """None when `module` imports in a fresh interpreter, else the error."""
    result = subprocess.run(
        [sys.executable, "-c", f"import {module}"],
        check=False,
        capture_output=True,
        text=True,
        timeout=300,
    )
    if result.returncode == 0:
        return None
    return f"{module}: {result.stderr.strip().splitlines()[-1]}"


def test_every_module_imports_on_its_own():
    """Each module in a fresh interpreter (so no other import hides a
    missing one or a cycle), several at a time."""
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        failures = [f for f in pool.map(_import_alone, MODULES) if f]
    assert not failures, "\n".join(failures)


def test_the_public_api_stays_at_its_paths():
    from hjb_drake.laws import (
        collision_cost,
        hjb_regulation_velocity,
        hjb_tracking_velocity,
    )
    from hjb_drake.scenario import load_scenario, load_scenario_text
    from hjb_drake.simulate import EpisodeResult, run_scenario
    from hjb_drake.task_space import pose_error

    assert all(
        callable(f)
        for f in (
            pose_error,
            collision_cost,
            hjb_regulation_velocity,
            hjb_tracking_velocity,
            load_scenario,
            load_scenario_text,
            run_scenario,
        )
    )
    fields = EpisodeResult.__dataclass_fields__
    for name in (
        "times",
        "q",
        "u",
        "e",
        "collision_cost",
        "clearance",
        "converged",
        "convergence_time",
        "antc",
    ):
        assert name in fields, name
