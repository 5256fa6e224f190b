"""The controller registry: every controller a scenario, the CLI or a
benchmark can name, ours and anyone's, registered the same way.

A controller is a `ControllerSpec`: its config dataclass (whose class name
is its scenario-file tag, ``controller: !DlsConfig {gain: 2.0}``), its
factory (``factory(config, context) -> JointVelocityController``, the
context a `ControllerContext`), its method name (``--methods dls``), its
display name, and what it `Handles`. ``register_controller(spec)`` adds one;
the scenario schemas' ``controller`` fields then accept its tag
(`controller_union`, `declare_controller_field`).

Where specs come from, in this order: ours (`hjb_drake.control.ours`), then
the ``hjb_drake.controllers`` entry points of the installed packages (each
names a ControllerSpec: ``dls = "hjb_dls:SPEC"``), both on the first use of
the registry; then any ``module:attribute`` given where a method name is
expected (`resolve_controller`). The public path is `hjb_drake.controllers`;
``hjb-drake list-controllers`` lists them with their origins.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import importlib.metadata
import re
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.loading import ScenarioError, schema_types_changed

if TYPE_CHECKING:
    from hjb_drake.geometry.arm_spheres import ArmSpheres
    from hjb_drake.model.kinematics import ArmKinematics
    from hjb_drake.sim.configs import CollisionCostConfig
    from hjb_drake.systems.velocity_controller import JointVelocityController

# The entry-point group a package declares its controllers in.
ENTRY_POINT_GROUP = "hjb_drake.controllers"

# The obstacle kinds a scenario may hold (the class names of
# hjb_drake.sim.configs' obstacle entries).
OBSTACLE_KINDS = frozenset({"SphereObstacle", "BoxObstacle", "CylinderObstacle"})


@dataclass(frozen=True)
class Handles:
    """What a controller takes into account. A scenario asking for more
    than it handles gets one warning naming the controller and what it
    does not handle (in the result's notes), or is refused when the
    controller cannot run there (``refuses_unhandled_obstacles``)."""

    # The obstacle kinds it avoids (class names, see OBSTACLE_KINDS); empty:
    # it ignores obstacles.
    obstacle_kinds: frozenset[str] = OBSTACLE_KINDS
    # Whether it avoids moving obstacles (of those kinds).
    moving_obstacles: bool = True
    # Whether it follows a moving target (uses the target's twist).
    tracking: bool = True
    # True: a scenario with an obstacle it does not handle is refused (it
    # cannot run there); False: it runs, blind to it, and the result warns.
    refuses_unhandled_obstacles: bool = False

    def describe(self) -> str:
        """One phrase: ``spheres, boxes (static); tracking``."""
        plural = {
            "SphereObstacle": "spheres",
            "BoxObstacle": "boxes",
            "CylinderObstacle": "cylinders",
        }
        kinds = [plural.get(k, k) for k in sorted(self.obstacle_kinds)]
        obstacles = ", ".join(kinds) if kinds else "no obstacles"
        if kinds:
            obstacles += " (moving too)" if self.moving_obstacles else " (static)"
        return obstacles + ("; tracking" if self.tracking else "; no tracking")


@dataclass(frozen=True)
class ControllerContext:
    """What a controller is built against besides its config (the second
    argument of every factory)."""

    # The end effector's pose and Jacobian on the arm-only model (with the
    # scenario's tool offset); num_positions, velocity_limits(),
    # position_limits().
    kinematics: ArmKinematics
    # The scenario's obstacles (hjb_drake.sim.configs obstacle entries:
    # SphereObstacle, BoxObstacle, CylinderObstacle; `velocity` for moving).
    obstacles: Sequence
    # The paper's collision-cost weights w and k.
    collision_cost: CollisionCostConfig
    # Builds the arm's collision-sphere cover (`spheres` builds it on first
    # use, for the controllers that need it).
    make_spheres: Callable[[], ArmSpheres]
    # The control period, s (the scenario's control_period): build the
    # controller with it (``JointVelocityController(..., period=...)``);
    # a controller whose period differs is refused.
    period: float = DEFAULT_CONTROL_PERIOD
    # The scenario's random_seed (for a controller with randomness of its
    # own; the diagram's random context is seeded with it too).
    random_seed: int = 0

    @functools.cached_property
    def spheres(self) -> ArmSpheres:
        return self.make_spheres()


# A factory: (config, context) -> the controller system.
ControllerFactory = Callable[[Any, ControllerContext], "JointVelocityController"]

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.-]*$")


@dataclass(frozen=True)
class ControllerSpec:
    """One controller, as the registry holds it.

    Args (fields):
        name: the method name (``--methods NAME``, the benchmark pages'
            rows): letters, digits, ``_ . -``.
        config_type: its config dataclass; its class name is the scenario
            tag. It has a ``gain: float`` field, the speed scale the
            benchmark's calibration sets (`hjb_drake.benchmark.calibration`).
            Defaults for every field; no ``from __future__ import
            annotations`` in its module (pydrake's YAML reads the field
            types at run time). It may not subclass another registered
            config type, nor be subclassed by one (the YAML dumper would
            write the base's tag): share fields through a base that is no
            registered type.
        factory: ``factory(config, context) -> JointVelocityController``.
            (An entry point's module is imported while the scenario schemas
            are being defined: import `hjb_drake.controllers` and the
            systems there, not ``hjb_drake.apps`` at module level.)
        display_name: how summaries and pages name it (default: `name`).
        handles: what it takes into account (see `Handles`).
        validate: ``validate(config)`` raising ScenarioError naming the
            field (``controller.gain: ...``) of the first bad value; every
            config's ``gain`` is checked to be positive before it.
        origin: where it came from; set on registration (a package and its
            version, or a module).
    """

    name: str
    config_type: type
    factory: ControllerFactory
    display_name: str = ""
    handles: Handles = Handles()
    validate: Callable[[Any], None] | None = None
    origin: str = ""

    @property
    def tag(self) -> str:
        return self.config_type.__name__

    @property
    def label(self) -> str:
        """How a summary names it: ``hjb_reach (!HjbReachConfig)``."""
        return f"{self.display_name or self.name} (!{self.tag})"


_SPECS: dict[str, ControllerSpec] = {}
_BY_TYPE: dict[type, ControllerSpec] = {}
# Schemas whose field holds a controller: (schema, field name).
_CONTROLLER_FIELDS: list[tuple[type, str]] = []
# Entry points that failed to load: name -> why (listed by the CLI).
_BROKEN: dict[str, str] = {}
_loaded = False


def _origin_of(spec: ControllerSpec) -> str:
    module = spec.config_type.__module__
    return f"module {module}"


def register_controller(spec: ControllerSpec) -> ControllerSpec:
    """Adds `spec` to the registry (the same spec again is a no-op) and
    returns it as registered (with its origin).

    Raises:
        ValueError: naming the spec, for a name or tag already taken by
            another, a config type that is no dataclass, has no ``gain``
            field, or is a subclass or base of a registered one.
    """
    existing = _SPECS.get(spec.name)
    if existing is not None and _same(existing, spec):
        return existing
    problem = _problem(spec, existing)
    if problem:
        raise ValueError(f"controller {spec.name!r}: {problem}")
    spec = dataclasses.replace(spec, origin=spec.origin or _origin_of(spec))
    _SPECS[spec.name] = spec
    _BY_TYPE[spec.config_type] = spec
    _update_controller_fields()
    return spec


def _problem(spec: ControllerSpec, existing: ControllerSpec | None) -> str | None:
    """Why `spec` cannot be registered (None: it can)."""
    if not isinstance(spec.name, str) or not _NAME.match(spec.name):
        return "a method name is letters, digits and _ . - (no comma, no colon)"
    if existing is not None:
        return f"the name is taken ({existing.origin})"
    config_type = spec.config_type
    if not (isinstance(config_type, type) and dataclasses.is_dataclass(config_type)):
        return "config_type must be a dataclass type"
    if spec.tag in {s.tag for s in _SPECS.values()}:
        return f"the tag !{spec.tag} is taken"
    if "gain" not in {f.name for f in dataclasses.fields(config_type)}:
        return (
            f"{spec.tag} has no `gain` field (the speed scale the benchmark's "
            "calibration sets)"
        )
    for other, other_spec in _BY_TYPE.items():
        if issubclass(config_type, other) or issubclass(other, config_type):
            return (
                f"{spec.tag} and !{other.__name__} ({other_spec.name}) are "
                "subclass and base: share fields through a base that is no "
                "registered type"
            )
    if not callable(spec.factory):
        return "factory is not callable"
    return None


def _same(a: ControllerSpec, b: ControllerSpec) -> bool:
    # The same controller registered twice (an entry point also named by
    # module:attribute, or a spec a worker process registers again).
    # (By name and config type: a process that unpickled a spec holds new
    # factory objects for the same functions.)
    return a.name == b.name and a.config_type is b.config_type


def _load_registered() -> None:
    """Registers ours, then the installed packages' entry points, once."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    importlib.import_module("hjb_drake.control.ours")
    for entry_point in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        dist = entry_point.dist
        origin = (
            f"{dist.name} {dist.version}" if dist is not None else entry_point.value
        )
        try:
            spec = entry_point.load()
            if not isinstance(spec, ControllerSpec):
                raise ValueError(  # noqa: TRY004
                    f"{entry_point.value} is a {type(spec).__name__}, not a "
                    "ControllerSpec"
                )
            register_controller(dataclasses.replace(spec, origin=origin))
        except Exception as exc:  # noqa: BLE001 (a broken plug-in is named, not fatal)
            why = " ".join(str(exc).split()) or type(exc).__name__
            _BROKEN[entry_point.name] = f"{origin}: {why}"
            print(
                f"warning: controller entry point {entry_point.name!r} "
                f"({origin}) not loaded: {why}",
                file=sys.stderr,
            )


def controllers() -> tuple[ControllerSpec, ...]:
    """Every registered controller, in registration order (ours first)."""
    _load_registered()
    return tuple(_SPECS.values())


def broken_entry_points() -> dict[str, str]:
    """The entry points that did not load: name -> origin and why."""
    _load_registered()
    return dict(_BROKEN)


def controller_names() -> tuple[str, ...]:
    return tuple(spec.name for spec in controllers())


def spec_for(config) -> ControllerSpec:
    """The spec of a config (by its exact type).

    Raises:
        ScenarioError: naming ``controller`` when the type is unregistered.
    """
    _load_registered()
    spec = _BY_TYPE.get(type(config))
    if spec is None:
        known = ", ".join(f"!{s.tag}" for s in _SPECS.values())
        raise ScenarioError(
            f"controller: a {type(config).__name__} is no registered controller "
            f"config (known: {known}; see hjb_drake.controllers)"
        )
    return spec


def resolve_controller(name: str) -> ControllerSpec:
    """The spec a method name names: a registered name, or
    ``module:attribute`` naming a ControllerSpec (imported and registered).

    Raises:
        ValueError: one line naming `name` (unknown, or a module:attribute
            that does not import, does not exist or is no ControllerSpec).
    """
    _load_registered()
    if name in _SPECS:
        return _SPECS[name]
    if ":" not in name:
        raise ValueError(
            f"unknown {name} (known: {', '.join(_SPECS)}; or module:attribute "
            "naming a ControllerSpec)"
        )
    module_name, _, attribute = name.partition(":")
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # noqa: BLE001 (any import failure is the name's)
        raise ValueError(
            f"{name}: module {module_name!r} does not import: "
            f"{' '.join(str(exc).split())}"
        ) from None
    spec = module
    for part in attribute.split("."):
        spec = getattr(spec, part, None)
        if spec is None:
            raise ValueError(f"{name}: {module_name} has no attribute {attribute!r}")
    if not isinstance(spec, ControllerSpec):
        raise ValueError(  # noqa: TRY004 (a bad name, as the others)
            f"{name}: a {type(spec).__name__}, not a ControllerSpec "
            "(hjb_drake.controllers.ControllerSpec)"
        )
    if spec.name in _SPECS and _same(_SPECS[spec.name], spec):
        return _SPECS[spec.name]
    return register_controller(
        dataclasses.replace(spec, origin=f"module {module_name}")
    )


def controller_label(config) -> str:
    """How a summary names the controller of `config`:
    ``hjb_reach (!HjbReachConfig)``."""
    return spec_for(config).label


def validate_controller(config) -> None:
    """Raises ScenarioError naming the first invalid field of a
    ``controller`` entry: an unregistered type, a gain outside (0,
    MAX_GAIN] (every controller's speed scale, what calibration searches),
    then the spec's own checks."""
    from hjb_drake.control.configs import MAX_GAIN
    from hjb_drake.loading import check_range

    spec = spec_for(config)
    check_range(config.gain, 0.0, MAX_GAIN, "controller.gain", lo_open=True)
    if spec.validate is not None:
        spec.validate(config)


def make_controller(config, context: ControllerContext) -> JointVelocityController:
    """The controller system `config` describes, built by its factory."""
    try:
        spec = spec_for(config)
    except ScenarioError as exc:
        raise TypeError(str(exc)) from None
    system = spec.factory(config, context)
    check_controller_period(system, context.period, f"{spec.label}'s factory")
    return system


def check_controller_period(system, period: float, who: str) -> None:
    """Raises ValueError when a built controller does not run at the
    scenario's control period (its log would have a row per period and a
    command per its own period, silently)."""
    own = getattr(system, "period", None)
    if own is None or abs(own - period) > 1e-12 * max(1.0, period):
        raise ValueError(
            f"{who} built a controller with period {own} s, but the "
            f"scenario's control_period is {period:g} s: build it with "
            "context.period"
        )


# ---------------------------------------------------------------------------
# The schemas' controller fields.


def controller_union():
    """The union of every registered config type (what a schema's
    ``controller`` field holds), ours first: its first type, HjbReachConfig,
    is what an untagged entry is (pydrake's YAML rule)."""
    types_ = [spec.config_type for spec in controllers()]
    return functools.reduce(lambda a, b: a | b, types_[1:], types_[0])


def declare_controller_field(schema: type, name: str = "controller") -> type:
    """Makes `schema`'s field `name` hold `controller_union()`, now and
    after every later registration (pydrake's YAML loader and dumper and
    `hjb_drake.loading` read a dataclass's field types at run time: the
    field's type is updated in place). Returns `schema`."""
    _CONTROLLER_FIELDS.append((schema, name))
    _set_field_type(schema, name, controller_union())
    return schema


def _set_field_type(schema: type, name: str, union) -> None:
    schema.__dataclass_fields__[name].type = union
    schema.__annotations__[name] = union


def _update_controller_fields() -> None:
    if not _CONTROLLER_FIELDS:
        return
    union = controller_union()
    for schema, name in _CONTROLLER_FIELDS:
        _set_field_type(schema, name, union)
    schema_types_changed()
