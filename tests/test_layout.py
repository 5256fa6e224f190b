"""The package's shape: every module imports on its own, the import graph
between its modules has no cycle, and the public paths users import stay."""

import ast
from pathlib import Path

import pytest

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


PURE_MODULES = [
    "hjb_drake.task_space",
    "hjb_drake.control.laws",
    "hjb_drake.control.reach",
    "hjb_drake.model.analytic_ik",
    "hjb_drake.geometry.shapes",
    "hjb_drake.geometry.paths",
    *sorted(m for m in MODULES if m.startswith("hjb_drake.control.avoid")),
]


def _dependencies(graph: dict[str, set[str]], module: str) -> set[str]:
    """Every module of ours `module` imports, directly or not."""
    seen, stack = set(), [module]
    while stack:
        for child in graph.get(stack.pop(), ()):
            if child not in seen:
                seen.add(child)
                stack.append(child)
    return seen


@pytest.mark.parametrize("module", PURE_MODULES)
def test_pure_math_knows_nothing_of_drake_systems_or_yaml(module):
    """The laws, the avoidance law, the shapes, the paths and the task-space
    math import neither the systems framework nor YAML, not even through
    the modules of ours they import."""
    modules = {module} | _dependencies(import_graph(), module)
    for name in modules:
        assert not name.startswith(("hjb_drake.systems", "hjb_drake.sim")), (
            f"{module} depends on {name}"
        )
        path = PACKAGE.parent / (name.replace(".", "/") + ".py")
        if not path.is_file():
            path = PACKAGE.parent / name.replace(".", "/") / "__init__.py"
        text = path.read_text()
        for forbidden in ("pydrake.systems", "import yaml"):
            assert forbidden not in text, f"{name} (for {module}) imports {forbidden}"
