"""The methods of the comparison, by name: any registered controller
(`hjb_drake.controllers`: ours, an installed package's entry points) or a
``module:attribute`` naming a ControllerSpec."""

from __future__ import annotations

from hjb_drake.benchmark.episodes import Method
from hjb_drake.control.registry import controller_names, resolve_controller

# Table I's default rows: its order, our law that reaches every reachable
# goal, then the peer a Drake user would reach for.
METHOD_NAMES = (
    "rrt_kdl",
    "svf_clik",
    "stomp",
    "rnn",
    "adp",
    "hjb",
    "hjb_reach",
    "drake_diffik",
)


def known_methods() -> tuple[str, ...]:
    """Every registered method name (a module:attribute is taken too)."""
    return controller_names()


def make_method(name: str, **config_fields) -> Method:
    """Returns the method `name` (a registered name or module:attribute)
    with its default config (fields overridden by `config_fields`).

    Raises:
        ValueError: one line naming `name` when it names no controller.
    """
    spec = resolve_controller(name)
    return Method(spec.name, spec.config_type(**config_fields), spec)


def method_error(names: list[str], flag: str = "--methods", also=()) -> str | None:
    """What is wrong with a list of method names (one line), or None: each
    a registered name, a module:attribute, or one of `also` (a driver's own
    variants)."""
    if not names:
        return f"{flag}: none given"
    for name in names:
        if name in also:
            continue
        if ":" not in name and name not in known_methods():
            known = ", ".join(dict.fromkeys([*also, *known_methods()]))
            return (
                f"{flag}: unknown {name} (known: {known}; or module:attribute "
                "naming a ControllerSpec)"
            )
        try:
            resolve_controller(name)
        except ValueError as exc:
            return f"{flag}: {exc}"
    return None


def methods_line(methods: list[Method]) -> str:
    """The methods of a page with their tags and origins (package and
    version, or module)."""
    parts = [f"{m.name} (!{type(m.config).__name__}, {m.spec.origin})" for m in methods]
    return "Methods: " + "; ".join(parts) + "."
