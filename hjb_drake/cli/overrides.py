"""Command-line overrides of a scenario: ``key.sub=value`` through Drake's YAML.

Each override becomes a small YAML document (``controller: {gain: 2.0}``)
read with ``yaml_load_typed(..., defaults=scenario)``, so Drake's loader
checks the value's type against the dataclass field exactly as it does for a
scenario file. A field holding one of several config types (``controller``,
``target``) keeps its current type: the snippet carries its ``!Tag``; a
tagged value replaces it with another (``controller=!HjbAvoidConfig {}``).
A list is replaced whole (``obstacles=[{center: [0, 0, 0.5]}]``). Setting
one of two alternatives (a pose's ``rpy_deg``) clears the other
(``quaternion_xyzw``).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Union

import yaml
from pydrake.common.yaml import yaml_load_typed

from hjb_drake.apps.episode.scenario import validate_scenario
from hjb_drake.loading import (
    ScenarioError,
    check_fields,
    field_types,
    raw_loader,
    unknown_field,
)


def _is_union(annotation) -> bool:
    return typing.get_origin(annotation) in (Union, types.UnionType)


def _snippet(scenario, keys: list[str], value_text: str) -> str:
    """The YAML document that sets ``scenario.<keys>`` to `value_text`,
    tagging every level whose field is a union of config types."""
    lines = []
    node = scenario
    for depth, key in enumerate(keys):
        where = ".".join(keys[: depth + 1])
        if not dataclasses.is_dataclass(node):
            parent = ".".join(keys[:depth])
            raise ScenarioError(f"{where}: {parent} has no fields to set")
        hints = field_types(type(node))
        if key not in hints:
            raise unknown_field(type(node), key, where)
        child = getattr(node, key)
        indent = "  " * depth
        if depth == len(keys) - 1:
            lines.append(f"{indent}{key}: {value_text}")
        else:
            tag = ""
            if _is_union(hints[key]) and dataclasses.is_dataclass(child):
                tag = f" !{type(child).__name__}"
            lines.append(f"{indent}{key}:{tag}")
        node = child
    return "\n".join(lines) + "\n"


def _annotation(scenario, keys: list[str]):
    """The declared type of the field ``scenario.<keys>`` (the keys are
    known to exist: `_snippet` checked them)."""
    node = scenario
    for key in keys[:-1]:
        node = getattr(node, key)
    return field_types(type(node))[keys[-1]]


def parse_override(text: str) -> tuple[str, str]:
    """Splits ``key.sub=value``; raises ScenarioError when there is no key."""
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key or any(not part for part in key.split(".")):
        raise ScenarioError(f"--set {text!r}: expected KEY=VALUE, e.g. duration=2.0")
    return key, value.strip()


def apply_override(scenario, text: str):
    """Returns a copy of `scenario` with one ``key.sub=value`` override
    applied (not validated: see `apply_overrides`).

    Raises:
        ScenarioError: naming the key, for an unknown field, a value that is
            not YAML or a value of the wrong type.
    """
    key, value_text = parse_override(text)
    if not value_text:
        raise ScenarioError(
            f"--set {key}=: no value (give one; null, where the field takes it)"
        )
    try:
        value = yaml.load(value_text, Loader=raw_loader())
    except yaml.YAMLError as exc:
        problem = str(exc).splitlines()[0]
        raise ScenarioError(f"--set {key}: not a YAML value: {problem}") from None
    try:
        document = _snippet(scenario, key.split("."), value_text)
        # The value's shape, checked as a file's is (a string where a list
        # of obstacles is expected would otherwise be read letter by letter).
        check_fields(value, _annotation(scenario, key.split(".")), key)
    except ScenarioError as exc:
        problem = str(exc).removeprefix(f"{key}: ")
        raise ScenarioError(f"--set {key}={value_text}: {problem}") from None
    try:
        changed = yaml_load_typed(
            schema=type(scenario), data=document, defaults=scenario
        )
    except Exception as exc:  # noqa: BLE001 (pydrake raises RuntimeError, TypeError, ...)
        problem = " ".join(str(exc).split())
        raise ScenarioError(f"--set {key}={value_text}: {problem}") from None
    _clear_alternatives(changed, key.split("."))
    return changed


def _clear_alternatives(scenario, keys: list[str]) -> None:
    """Where the field set is one of a group its dataclass takes exactly one
    of (``one_of_fields``: a pose's ``quaternion_xyzw`` and ``rpy_deg``),
    and it was set to a value, clears the others: the value given replaces
    the inherited one rather than contradicting it."""
    parent = scenario
    for key in keys[:-1]:
        parent = getattr(parent, key)
    name = keys[-1]
    if getattr(parent, name) is None:
        return
    for group in getattr(type(parent), "one_of_fields", ()):
        if name in group:
            for other in group:
                if other != name:
                    setattr(parent, other, None)


def apply_overrides(scenario, overrides: list[str], validate=validate_scenario):
    """Applies ``key.sub=value`` overrides in order and validates the result
    with `validate` (any scenario dataclass: a ``Scenario`` by default, a
    ``WarehouseScenario`` with its validator).

    Validation comes after the last override, so that several overrides can
    change related fields together (``start.pose=null
    start.joint_positions=[...]``).

    An override of a field the resulting scenario does not read (its
    ``unused_fields()``), or of one inside it, is refused, since it would
    change nothing.

    Raises:
        ScenarioError: naming the key of the first override that cannot be
            applied, that sets a field the scenario does not read, or the
            field the overrides left invalid.
    """
    for text in overrides:
        scenario = apply_override(scenario, text)
    unused = scenario.unused_fields() if hasattr(scenario, "unused_fields") else {}
    _refuse_unused(scenario, overrides, unused)
    if overrides:
        try:
            validate(scenario)
        except ScenarioError as exc:
            raise ScenarioError(f"after --set {' '.join(overrides)}: {exc}") from None
    return scenario


def _refuse_unused(scenario, overrides: list[str], unused: dict[str, str]) -> None:
    for text in overrides:
        key, _ = parse_override(text)
        for field_path, why in unused.items():
            if key == field_path or key.startswith(field_path + "."):
                raise ScenarioError(
                    f"--set {key}: {getattr(scenario, 'name', 'the scenario')} "
                    f"does not read it: {why}"
                )
