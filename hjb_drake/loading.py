"""Typed YAML: a file (or one named entry of it) read as a dataclass with
Drake's ``yaml_load_typed``, after a check of every field's name and type
that names the file and the dotted field of the first problem; and the value
checks the validators share. A problem is a `ScenarioError`, one line.

(No ``from __future__ import annotations``: the checks read the dataclass
field types at run time.)"""

import dataclasses
import functools
import math
import numbers
import types
import typing
from pathlib import Path
from typing import Union

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed

from hjb_drake.resources import packaged_file
from hjb_drake.task_space import InvalidQuaternionError, normalized_quaternion


class ScenarioError(ValueError):
    """A scenario file or value that cannot be used; the message names the
    file (when there is one) and the field."""


class _TaggedMapping(dict):
    """A YAML mapping that carried a ``!Tag``."""

    tag: str = ""


def _construct_tagged(loader, tag_suffix, node):
    mapping = _TaggedMapping(loader.construct_mapping(node, deep=True))
    mapping.tag = tag_suffix
    return mapping


class _RawLoader(yaml.SafeLoader):
    """Safe YAML that keeps tags (``_TaggedMapping``) and refuses a key
    given twice in one mapping (YAML itself keeps the last silently)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            # (The mapping's own keys: one merged in by ``<<`` may be
            # overridden, as YAML means it.)
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                if isinstance(key, str) and key in seen:
                    raise yaml.constructor.ConstructorError(
                        problem=f"duplicate key {key!r}",
                        problem_mark=key_node.start_mark,
                    )
                seen.add(key)
        return super().construct_mapping(node, deep=deep)


_RawLoader.add_multi_constructor("!", _construct_tagged)


def raw_loader() -> type[yaml.SafeLoader]:
    """The YAML loader `check_fields` expects: tagged mappings keep their
    ``!Tag``."""
    return _RawLoader


def _unwrap_optional(annotation):
    if typing.get_origin(annotation) in (Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        return args
    return [annotation]


def _optional(annotation) -> bool:
    return typing.get_origin(annotation) in (Union, types.UnionType) and (
        type(None) in typing.get_args(annotation)
    )


def _describe(value) -> str:
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return f"{type(value).__name__} {value!r}"


def _check_scalar(value, candidates, path: str) -> None:
    """Raises ScenarioError when a raw YAML `value` cannot be any of the
    scalar or list types in `candidates` (what pydrake would reject with a
    message naming no field)."""
    kinds = []
    for candidate in candidates:
        origin = typing.get_origin(candidate)
        if origin is list:
            if isinstance(value, list):
                return
            kinds.append("a list")
        elif dataclasses.is_dataclass(candidate):
            kinds.append("a mapping")
        elif candidate is float:
            if isinstance(value, int | float) and not isinstance(value, bool):
                return
            if isinstance(value, str):
                try:
                    float(value)
                    return
                except ValueError:
                    pass
            kinds.append("a number")
        elif candidate is int:
            if isinstance(value, int) and not isinstance(value, bool):
                return
            kinds.append("an integer")
        elif candidate is bool:
            if isinstance(value, bool):
                return
            kinds.append("true or false")
        elif candidate is str:
            if not isinstance(value, dict | list):
                return
            kinds.append("a string")
        else:
            return  # a type this check does not know: leave it to pydrake
    expected = " or ".join(dict.fromkeys(kinds))
    raise ScenarioError(f"{path}: expected {expected}, got {_describe(value)}")


@functools.cache
def field_types(schema) -> types.MappingProxyType:
    """The type of each field of a dataclass (its ClassVars are no fields),
    read-only: computed once per class (every validation reads it)."""
    names = {f.name for f in dataclasses.fields(schema)}
    return types.MappingProxyType(
        {
            key: hint
            for key, hint in typing.get_type_hints(schema).items()
            if key in names
        }
    )


def schema_types_changed() -> None:
    """Forgets the field types read so far: a schema's field type changed
    (the controller registry widens the ``controller`` unions when a
    controller is registered)."""
    field_types.cache_clear()
    _field_kinds.cache_clear()


def unknown_field(schema, key: str, where: str) -> ScenarioError:
    """The error for `key`, no field of `schema`: where it went, when the
    schema says (its ``moved_fields``), else the fields it has."""
    moved = getattr(schema, "moved_fields", {}).get(key)
    if moved:
        return ScenarioError(f"{where}: no longer a field: {moved}")
    known = ", ".join(field_types(schema))
    return ScenarioError(f"{where}: unknown field (known: {known})")


def check_attributes(value, path: str = "") -> None:
    """Raises ScenarioError naming the first attribute of a config, at any
    depth, that is no field of its dataclass: a misspelt or removed field
    set in Python (``scenario.controller.law = ...``), which the dataclass
    would otherwise keep and ignore."""
    if isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            check_attributes(item, f"{path}[{i}]")
        return
    if not dataclasses.is_dataclass(value) or isinstance(value, type):
        return
    fields = {f.name for f in dataclasses.fields(value)}
    prefix = f"{path}." if path else ""
    for key in vars(value):
        if key not in fields:
            raise unknown_field(type(value), key, prefix + key)
    for name, kind in _field_kinds(type(value)):
        item = getattr(value, name)
        if kind is not None:
            _check_kind(item, kind, prefix + name)
        check_attributes(item, prefix + name)


class _Kind(typing.NamedTuple):
    # What a field's value set in Python must be, where nothing later says
    # so: a flag, one of some configs, a list (of those).
    classes: tuple = ()
    flag: bool = False
    is_list: bool = False


@functools.cache
def _field_kinds(schema) -> tuple[tuple[str, _Kind | None], ...]:
    def kind_of(annotation) -> _Kind | None:
        candidates = _unwrap_optional(annotation)
        lists = [c for c in candidates if typing.get_origin(c) is list]
        if lists:
            (item_type,) = typing.get_args(lists[0])
            return (kind_of(item_type) or _Kind())._replace(is_list=True)
        classes = tuple(c for c in candidates if dataclasses.is_dataclass(c))
        if classes:
            return _Kind(classes=classes)
        if candidates == [bool]:
            return _Kind(flag=True)
        return None

    return tuple((name, kind_of(hint)) for name, hint in field_types(schema).items())


def _check_kind(value, kind: _Kind, path: str) -> None:
    """Raises ScenarioError when a value set in Python is not of its field's
    kind (a file's values are typed on loading; numbers and vectors have
    their own checks)."""
    if value is None:
        return
    if kind.is_list:
        if not isinstance(value, (list, tuple, np.ndarray)):
            raise ScenarioError(f"{path}: expected a list, got {_describe(value)}")
        item_kind = kind._replace(is_list=False)
        if item_kind != _Kind():
            for i, item in enumerate(value):
                _check_kind(item, item_kind, f"{path}[{i}]")
        return
    if kind.classes and not isinstance(value, kind.classes):
        names = ", ".join(c.__name__ for c in kind.classes)
        raise ScenarioError(f"{path}: expected one of {names}, got {_describe(value)}")
    if kind.flag and not isinstance(value, (bool, np.bool_)):
        raise ScenarioError(f"{path}: expected true or false, got {_describe(value)}")


def check_fields(value, annotation, path: str) -> None:
    """Raises ScenarioError naming the first unknown field, or the first
    value of the wrong type, under `path`."""
    candidates = _unwrap_optional(annotation)
    if value is None:
        if _optional(annotation) or annotation is typing.Any:
            return
        raise ScenarioError(f"{path}: no value (give one, or leave the field out)")
    classes = [c for c in candidates if dataclasses.is_dataclass(c)]
    if not (classes and isinstance(value, dict)):
        _check_scalar(value, candidates, path)
    if classes and isinstance(value, dict):
        if isinstance(value, _TaggedMapping):
            matching = [c for c in classes if c.__name__ == value.tag]
            if not matching:
                names = ", ".join(f"!{c.__name__}" for c in classes)
                raise ScenarioError(
                    f"{path}: unknown type !{value.tag} (expected one of {names})"
                )
            schema = matching[0]
        else:
            schema = classes[0]
        hints = field_types(schema)
        for key, item in value.items():
            if key == "<<":
                continue
            if key not in hints:
                raise unknown_field(schema, key, f"{path}.{key}")
            check_fields(item, hints[key], f"{path}.{key}")
        return
    for candidate in candidates:
        if typing.get_origin(candidate) is list and isinstance(value, list):
            (item_type,) = typing.get_args(candidate)
            for i, item in enumerate(value):
                check_fields(item, item_type, f"{path}[{i}]")


def read_scenario_root(filename: Path):
    """The YAML root of a scenario file (a mapping), or ScenarioError in one
    line naming the file (and the line, where YAML gives one): no file, a
    directory, a binary or non-UTF-8 file, empty, invalid YAML, a key given
    twice, a root that is not a mapping."""
    filename = Path(filename)
    if filename.is_dir():
        raise ScenarioError(f"{filename}: a directory, not a scenario file")
    if not filename.is_file():
        raise ScenarioError(f"{filename}: no such scenario file")
    try:
        text = filename.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            f"{filename}: not a text (UTF-8) file: byte {exc.start} is 0x"
            f"{exc.object[exc.start]:02x}"
        ) from None
    except OSError as exc:
        raise ScenarioError(f"{filename}: cannot be read: {exc.strerror}") from None
    try:
        raw = yaml.load(text, Loader=_RawLoader)
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{filename}{_yaml_error(exc)}") from None
    if raw is None:
        raise ScenarioError(f"{filename}: empty: no scenario in it")
    if not isinstance(raw, dict):
        raise ScenarioError(
            f"{filename}: the file must be a mapping (a scenario's fields, or "
            f"named scenarios), got {_describe(raw)}"
        )
    return raw


def _yaml_error(exc: yaml.YAMLError) -> str:
    """``:LINE:COLUMN: not valid YAML: what`` in one line, from PyYAML's
    several."""
    mark = getattr(exc, "problem_mark", None)
    where = f":{mark.line + 1}:{mark.column + 1}" if mark is not None else ""
    problem = getattr(exc, "problem", None) or str(exc)
    context = getattr(exc, "context", None)
    what = f"{problem} ({context})" if context else problem
    return f"{where}: not valid YAML: {' '.join(str(what).split())}"


def resolve_scenario_file(filename: str) -> Path:
    """`filename` when it exists, else the packaged scenario file of that
    name (``scenarios.yaml``, ``warehouse.yaml``), else `filename` (for the
    caller to report missing)."""
    return packaged_file(filename) or Path(filename)


# A file of named scenarios says what kind they are by a top-level
# ``kind: <kind>`` entry (no entry: episodes); which command runs each kind.
KIND_KEY = "kind"
SCENARIO_KINDS = {"episode": "hjb-drake run", "warehouse": "hjb-drake pick"}


def raw_kind(raw) -> str:
    """The kind of a loaded YAML root (``episode`` unless it says)."""
    if not isinstance(raw, dict) or KIND_KEY not in raw:
        return "episode"
    kind = raw[KIND_KEY]
    if kind not in SCENARIO_KINDS:
        raise ScenarioError(
            f"{KIND_KEY}: {kind!r} is not a scenario kind (one of "
            f"{', '.join(SCENARIO_KINDS)})"
        )
    return kind


def scenario_keys(raw) -> list[str]:
    """The scenario names of a file's root: its keys but ``kind`` and those
    starting with ``_`` (kept for YAML anchors)."""
    return [
        str(key)
        for key in (raw if isinstance(raw, dict) else {})
        if key != KIND_KEY and not str(key).startswith("_")
    ]


def load_typed(
    path, name, *, schema, validate, root: str = "scenario", kind: str = "episode"
):
    """Loads a YAML file (or its entry `name`) as the dataclass `schema`,
    checks every field's name and type first (naming the file and the dotted
    field path of the first problem), then calls ``validate(result)``. A file
    whose ``kind`` is not `kind` is refused with the command that runs it.
    Without a `name`, a file of one named scenario gives that one; with one,
    a file that is a single (un-named) scenario is refused, saying so.

    Raises:
        ScenarioError: naming the file and field of the first problem.
    """
    path_str = str(path)
    if name is None and ":" in path_str and not Path(path_str).exists():
        path_str, name = path_str.rsplit(":", 1)
    filename = resolve_scenario_file(path_str)
    raw = read_scenario_root(filename)
    try:
        file_kind = raw_kind(raw)
    except ScenarioError as exc:
        raise ScenarioError(f"{filename}: {exc}") from None
    if file_kind != kind:
        raise ScenarioError(
            f"{filename}: holds {file_kind} scenarios, not {kind} ones: run them "
            f"with `{SCENARIO_KINDS[file_kind]}`"
        )
    # A file is one scenario (some of its keys are the schema's fields; a
    # misspelt one is then reported as such) or named scenarios (none are).
    single = bool(set(raw) & set(field_types(schema)))
    if name is None and not single:
        names = scenario_keys(raw)
        if len(names) != 1:
            raise ScenarioError(
                f"{filename} holds {len(names)} scenarios: name one as "
                f"{filename}:NAME, NAME one of {', '.join(names)}"
            )
        (name,) = names
    if name is not None and single:
        raise ScenarioError(
            f"{filename}: one scenario, not named ones: give it without :{name}"
        )
    if name is not None:
        if name not in scenario_keys(raw):
            available = ", ".join(scenario_keys(raw))
            raise ScenarioError(
                f"{filename}: no scenario named {name!r} (has: {available})"
            )
        raw = raw[name]
    where = f"{filename}:{name}" if name else str(filename)
    try:
        check_fields(raw, schema, root)
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    try:
        loaded = yaml_load_typed(schema=schema, filename=str(filename), child_name=name)
    except Exception as exc:  # pydrake raises RuntimeError / TypeError / ...
        raise ScenarioError(f"{where}: {exc}") from exc
    if name and getattr(loaded, "name", None) == root:
        loaded.name = name
    try:
        validate(loaded)
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    return loaded


def interval_text(
    lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False
) -> str:
    """``[lo, hi]``, ``(lo, hi]``, ...: how a range reads in a message (and
    in the field comments, which state every field's range so)."""

    def text(bound):
        # (A whole-number bound in full: 2147483646, not 2.14748e+09.)
        return str(bound) if isinstance(bound, int) else f"{bound:g}"

    return f"{'(' if lo_open else '['}{text(lo)}, {text(hi)}{')' if hi_open else ']'}"


def check_range(
    value,
    lo: float,
    hi: float,
    path: str,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
    integer: bool = False,
) -> None:
    """Raises ScenarioError naming `path` unless `value` is a number (a
    whole number when `integer`) in the range from `lo` to `hi` (each end
    included unless `lo_open` / `hi_open`): ``path: must be in (0, 100],
    got 1e+308``. NaN, infinities, bools and strings are refused; every
    numeric field of a scenario has such a range, stated in the comment
    above it."""
    text = interval_text(lo, hi, lo_open=lo_open, hi_open=hi_open)
    what = "a whole number" if integer else "a number"
    suffix = f" {unit}" if unit else ""
    ok = isinstance(value, numbers.Integral) if integer else _is_number(value)
    # (A huge int is compared exactly; no float conversion to overflow.)
    if ok and not isinstance(value, bool) and (integer or math.isfinite(value)):
        above = value > lo if lo_open else value >= lo
        # (-0.0 is below a range from 0 too: numpy refuses it as a scale,
        # "scale < 0", where a standard deviation goes.)
        if value == 0 == lo and math.copysign(1.0, value) < 0:
            above = False
        below = value < hi if hi_open else value <= hi
        if above and below:
            return
    raise ScenarioError(f"{path}: must be {what} in {text}{suffix}, got {value!r}")


def check_vector(
    value,
    size: int | tuple[int, ...],
    path: str,
    *,
    positive: bool = False,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    unit: str = "",
) -> None:
    """Raises ScenarioError naming `path` unless `value` holds `size`
    finite numbers (`size` a tuple: any of those counts) and, with `lo` and
    `hi`, each in that range (``path[i]: must be in ...``)."""
    if value is None:
        raise ScenarioError(f"{path}: missing")
    sizes = size if isinstance(size, tuple) else (size,)
    try:
        array = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError, OverflowError):
        raise ScenarioError(
            f"{path}: expected a list of numbers, got {value!r}"
        ) from None
    if array.size not in sizes:
        expected = " or ".join(str(n) for n in sizes)
        raise ScenarioError(f"{path}: expected {expected} numbers, got {array.size}")
    if not np.all(np.isfinite(array)):
        raise ScenarioError(f"{path}: not finite: {array.tolist()}")
    if positive and not np.all(array > 0.0):
        raise ScenarioError(f"{path}: every element must be > 0, got {array.tolist()}")
    if lo is not None and hi is not None:
        for i, element in enumerate(array.tolist()):
            check_range(element, lo, hi, f"{path}[{i}]", lo_open=lo_open, unit=unit)


def _is_number(value) -> bool:
    # (A bool is an int to Python, not a number to a scenario; a string set
    # from Python would make math.isfinite raise.)
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def check_positive(value: float, path: str) -> None:
    if not (_is_number(value) and math.isfinite(value) and value > 0.0):
        raise ScenarioError(f"{path}: must be a positive number, got {value!r}")


def check_count(value: int, path: str, minimum: int = 0) -> None:
    """A whole number >= minimum (a seed, a number of steps)."""
    if (
        not isinstance(value, numbers.Integral)
        or isinstance(value, bool)
        or value < minimum
    ):
        raise ScenarioError(
            f"{path}: must be a whole number >= {minimum}, got {value!r}"
        )


def unit_quaternion(quaternion_wxyz, path: str, *, warn: bool = True) -> np.ndarray:
    """The unit quaternion (w, x, y, z) of four numbers at `path`
    (``task_space.normalized_quaternion``, which warns of a norm far from 1
    when `warn`); ScenarioError naming `path` for anything else."""
    check_vector(quaternion_wxyz, 4, path)
    try:
        return normalized_quaternion(quaternion_wxyz, name=path, warn=warn)
    except InvalidQuaternionError as exc:
        raise ScenarioError(str(exc)) from None


def check_nonnegative(value: float, path: str) -> None:
    if not (_is_number(value) and math.isfinite(value) and value >= 0.0):
        raise ScenarioError(f"{path}: must be a number >= 0, got {value!r}")
