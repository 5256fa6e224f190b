"""A property-based fuzz of the whole scenario schema (issue 35, "well-typed
extremes crash"): valid packaged scenarios, episode and warehouse, with any
numeric field (anywhere: plant, command stage, controller of any type,
obstacles of any kind, faults, target, start, camera, conveyor, estimator,
supervisor...) set to an extreme (±0, tiny, huge, ±1e308, ±inf, NaN,
negative, a float where an int goes, a list of the wrong length).

Either validation refuses the scenario with a ScenarioError whose one line
names the field, or the scenario builds and runs a few control periods. The
runs (and the command line's) happen in a subprocess, one per batch: a
Drake assertion (``Failure at ... condition '...' failed``) aborts the
process, which the return code shows. The fields are found by walking the
scenario dataclasses, so a field added later is fuzzed too, and the comment
above each numeric field states its range (checked here against the
validators)."""

from __future__ import annotations

import copy
import dataclasses
import functools
import json
import math
import re
import subprocess
import sys
import types
import typing
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from hjb_drake.apps.episode.scenario import (
    Scenario,
    dump_scenario,
    load_scenario,
    validate_scenario,
)
from hjb_drake.apps.warehouse.config import Blackout
from hjb_drake.apps.warehouse.scenario import (
    WarehouseScenario,
    load_warehouse_scenario,
    validate_warehouse_scenario,
)
from hjb_drake.cli.schema import field_comments
from hjb_drake.control.baselines import BASELINE_CONFIGS
from hjb_drake.control.configs import (
    MAX_GAIN,
    HjbAvoidConfig,
    HjbConfig,
    HjbReachConfig,
)
from hjb_drake.loading import ScenarioError
from hjb_drake.sim.configs import (
    MULTIBODY_PLANT_CHOICES,
    BoxObstacle,
    CylinderObstacle,
    IdealVelocityDriver,
    SphereObstacle,
)

ROOT = Path(__file__).resolve().parents[1]

# The fuzz's own profile (the suite's settings stay as they are): the same
# examples on every run (CI is deterministic), no deadline (a first
# validation builds the arm model), no example database.
settings.register_profile(
    "scenario_fuzz",
    derandomize=True,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
FUZZ = settings.get_profile("scenario_fuzz")

# ---------------------------------------------------------------------------
# The scenarios fuzzed: every packaged one, each controller, each obstacle
# kind, the warehouse scenes (kinematic plant: the runs stay short).


def _kinematic(scenario):
    scenario.plant.driver = IdealVelocityDriver()
    return scenario


def _episode(name, **changes):
    scenario = load_scenario("scenarios.yaml", name)
    for key, value in changes.items():
        setattr(scenario, key, value)
    return scenario


def _with_obstacles(controller):
    scenario = _kinematic(_episode("regulation_obstacle_clear_goal"))
    scenario.controller = controller
    scenario.obstacles = [
        SphereObstacle(center=[-0.3, 0.6, 0.6], radius=0.05, velocity=[0.0, 0.01, 0]),
        BoxObstacle(center=[0.4, 0.4, 0.6], size=[0.1, 0.1, 0.1], rpy_deg=[0, 0, 30]),
        CylinderObstacle(center=[0.5, -0.5, 0.6], radius=0.05, length=0.2),
    ]
    return scenario


def _inside(controller):
    """The arm deep inside a large sphere (allowed), the collision cost at
    the top of its ranges: the exponentials of a clearance of -100 m."""
    scenario = _kinematic(_episode("regulation", controller=controller))
    scenario.obstacles = [SphereObstacle(center=[0.0, 0.0, 0.5], radius=100.0)]
    scenario.collision_cost.w = scenario.collision_cost.k = 1e3
    scenario.allow_start_in_collision = scenario.allow_target_in_collision = True
    return scenario


def _conveyor_with_blackout():
    scenario = load_warehouse_scenario("warehouse.yaml", "conveyor_pick")
    scenario.camera.blackouts = [Blackout(start=0.5, end=1.0)]
    scenario.rendered_camera.blackouts = [Blackout(start=0.5, end=1.0)]
    return scenario


def _tracking_rpy():
    scenario = _kinematic(_episode("tracking_circle"))
    scenario.target.quaternion_xyzw = None
    scenario.target.rpy_deg = [180.0, 0.0, 0.0]
    return scenario


BASES = {
    "regulation": lambda: _kinematic(_episode("regulation")),
    "regulation/dynamic": lambda: _episode("regulation"),
    "regulation_obstacle": lambda: _kinematic(_episode("regulation_obstacle")),
    "tracking_circle": _tracking_rpy,
    "regulation/joint_start": lambda: _kinematic(
        _episode(
            "regulation",
            start=dataclasses.replace(
                _episode("regulation").start,
                pose=None,
                joint_positions=[0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0],
            ),
        )
    ),
    "obstacles/hjb_avoid": lambda: _with_obstacles(HjbAvoidConfig()),
    "obstacles/hjb_reach": lambda: _with_obstacles(HjbReachConfig()),
    "obstacles/drake_diffik_collision": lambda: _with_obstacles(
        BASELINE_CONFIGS["drake_diffik_collision"]()
    ),
    "table_pick": lambda: load_warehouse_scenario("warehouse.yaml", "table_pick"),
    "conveyor_pick": _conveyor_with_blackout,
}
for _name in (
    "hjb_avoid",
    "hjb_reach",
    "adp",
    "svf_clik",
    "rnn",
    "drake_diffik_collision",
):
    _config = {"hjb_avoid": HjbAvoidConfig, "hjb_reach": HjbReachConfig}.get(_name)
    BASES[f"inside/{_name}"] = lambda config=_config or BASELINE_CONFIGS[_name]: (
        _inside(config())
    )
for _name, _config in {
    "hjb": HjbConfig,
    "hjb_avoid": HjbAvoidConfig,
    **BASELINE_CONFIGS,
}.items():
    BASES[f"regulation/{_name}"] = lambda config=_config: _kinematic(
        _episode("regulation", controller=config())
    )


@functools.cache
def _base(name):
    scenario = BASES[name]()
    validate(scenario)
    return scenario


def base(name):
    """A fresh copy of the base scenario `name` (each is loaded once)."""
    return copy.deepcopy(_base(name))


def validate(scenario):
    """The validator of the scenario's kind. (A mutated quaternion warns that
    it is normalized: expected here, kept out of the test output.)"""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "start.pose|target", UserWarning)
        if isinstance(scenario, WarehouseScenario):
            validate_warehouse_scenario(scenario)
        else:
            validate_scenario(scenario)


# ---------------------------------------------------------------------------
# The numeric fields of a scenario, found by walking its dataclasses.

# The length of a list field whose default is null (when the fuzz sets one).
_NULL_LIST_SIZES = {"quaternion_xyzw": 4, "rpy_deg": 3, "box_floor": 3, "home": 3}


def _unwrap(annotation):
    """`annotation` without its ``| None``."""
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        return args[0] if len(args) == 1 else annotation
    return annotation


def numeric_leaves(value, prefix=""):
    """(path, kind, size) of every numeric field under `value`: kind
    ``float``, ``int`` or ``list`` (of floats, `size` long)."""
    leaves = []
    if hasattr(type(value), "__fields__") and not dataclasses.is_dataclass(value):
        # A Drake config (MultibodyPlantConfig): its numeric fields.
        for f in type(value).__fields__:
            item = getattr(value, f.name)
            if isinstance(item, float):
                leaves.append((f"{prefix}{f.name}", "float", 0))
        return leaves
    hints = typing.get_type_hints(type(value))
    for f in dataclasses.fields(value):
        path = f"{prefix}{f.name}"
        item = getattr(value, f.name)
        hint = _unwrap(hints[f.name])
        origin = typing.get_origin(hint)
        if hint is bool or hint is str:
            continue
        if hint is float or hint is int:
            leaves.append((path, hint.__name__, 0))
        elif origin is list:
            (element,) = typing.get_args(hint)
            if element is float:
                size = (
                    len(item) if item is not None else _NULL_LIST_SIZES.get(f.name, 6)
                )
                leaves.append((path, "list", size))
            elif typing.get_origin(element) is list:
                for i, row in enumerate(item):
                    leaves.append((f"{path}[{i}]", "list", len(row)))
            else:
                for i, entry in enumerate(item or []):
                    leaves.extend(numeric_leaves(entry, f"{path}[{i}]."))
        elif item is not None:
            leaves.extend(numeric_leaves(item, f"{path}."))
    return leaves


_STEP = re.compile(r"([A-Za-z_]\w*)|\[(\d+)\]")


def _steps(path):
    return [
        (name, int(index) if index else None) for name, index in _STEP.findall(path)
    ]


def set_field(scenario, path, value):
    """Sets the field (or list element) at a dotted path."""
    *parents, (name, index) = _steps(path)
    target = scenario
    for parent, parent_index in parents:
        target = getattr(target, parent) if parent else target[parent_index]
    if name:
        setattr(target, name, value)
    else:
        target[index] = value


def get_field(scenario, path):
    target = scenario
    for name, index in _steps(path):
        target = getattr(target, name) if name else target[index]
    return target


# ---------------------------------------------------------------------------
# The extremes.

_FLOATS = [
    0.0,
    -0.0,
    5e-324,
    1e-300,
    1e-9,
    -1e-9,
    -1.0,
    1.0,
    7,  # an int where a float goes
    1e6,
    1e12,
    1e308,
    -1e308,
    math.inf,
    -math.inf,
    math.nan,
    2**64,
]
_INTS = [0, -1, 1, 2**31 - 2, 2**31, 2**63, 10**30, -(10**30), 1.5, 1e308, math.nan]


def _values(kind, default):
    scaled = []
    if isinstance(default, (int, float)) and not isinstance(default, bool):
        scaled = [default * k for k in (1e-6, 1e-3, 0.5, 2.0, 1e3, 1e6)]
    if kind == "int":
        return st.sampled_from(_INTS + [int(v) for v in scaled if math.isfinite(v)])
    return st.sampled_from(_FLOATS + scaled)


@st.composite
def mutation(draw, scenario, path, kind, size):
    """One (path, value): a scalar set to an extreme, or a list's element
    set to one, or a list of the wrong length."""
    current = get_field(scenario, path)
    if kind != "list":
        return path, draw(_values(kind, current))
    if current is None:
        current = [1.0] * size
    how = draw(st.sampled_from(["element", "element", "length", "all"]))
    if how == "length":
        wrong = draw(st.sampled_from([0, 1, size - 1, size + 1, 100]))
        return path, [draw(_values("float", 1.0)) for _ in range(wrong)]
    if how == "all":
        return path, [draw(_values("float", current[0] if current else 1.0))] * size
    values = list(current) or [1.0] * max(size, 1)
    i = draw(st.integers(0, len(values) - 1))
    values[i] = draw(_values("float", values[i]))
    return path, values


@st.composite
def cases(draw, bases=tuple(BASES)):
    """(base name, [(path, value), ...]): one to three mutations of one
    base scenario."""
    name = draw(st.sampled_from(bases))
    scenario = base(name)
    leaves = numeric_leaves(scenario)
    chosen = draw(
        st.lists(st.sampled_from(leaves), min_size=1, max_size=3, unique=True)
    )
    return name, [draw(mutation(scenario, *leaf)) for leaf in chosen]


def apply(name, mutations):
    scenario = base(name)
    for path, value in mutations:
        set_field(scenario, path, copy.deepcopy(value))
    return scenario


def _field_of(message):
    return message.split(": ", 1)[0]


def names_a_mutated_field(message, mutations):
    """Whether a one-line message names a field set (or its parent entry:
    ``obstacles[0]: a moving obstacle...``, ``target.pose: give exactly one
    of ...``; or one of its elements; or names it as the bound of another:
    ``... less than controller.influence_distance``)."""
    field = _field_of(message)
    for path, _ in mutations:
        if path in message:
            return True
        if path.startswith(field) and path[len(field) : len(field) + 1] in (".", "["):
            return True
    return False


def check_refusal(exc, mutations):
    message = str(exc)
    assert "\n" not in message, message
    assert names_a_mutated_field(message, mutations), (message, mutations)


# ---------------------------------------------------------------------------
# The properties: validation in this process (it runs no Drake code that
# could abort), the runs in a subprocess.


def test_every_base_scenario_is_valid_and_has_numeric_fields():
    for name in BASES:
        scenario = base(name)
        validate(scenario)
        assert len(numeric_leaves(scenario)) > 20, name


@functools.cache
def fuzz_validation(max_examples, bases=tuple(BASES)):
    """Runs the validation property on `max_examples` generated cases (the
    same ones on every run) and returns each case (base, mutations) with
    whether validation accepted it: the runs' cases."""
    seen = {}

    @settings(FUZZ, max_examples=max_examples)
    @given(case=cases(bases))
    def validation_accepts_or_names_the_field(case):
        name, mutations = case
        scenario = apply(name, mutations)
        try:
            validate(scenario)
        except ScenarioError as exc:
            check_refusal(exc, mutations)
            accepted = False
        else:
            # What validation accepts, the scenario file keeps (the CLI
            # writes <name>.scenario.yaml).
            if isinstance(scenario, Scenario):
                dump_scenario(scenario)
            accepted = True
        seen.setdefault(repr(case), (name, mutations, accepted))

    validation_accepts_or_names_the_field()
    return list(seen.values())


# The validation fuzz's examples (about 25 ms each).
FUZZ_EXAMPLES = 240


def test_validation_accepts_or_names_the_field():
    outcomes = fuzz_validation(FUZZ_EXAMPLES)
    accepted = sum(accepted for *_, accepted in outcomes)
    # (Both sides are exercised: most extremes are refused, some pass.)
    assert 30 <= accepted <= len(outcomes) - 80, (accepted, len(outcomes))


def _every_leaf():
    """Each numeric field path once, with the first base that has it."""
    leaves = {}
    for name in BASES:
        for path, kind, size in numeric_leaves(_base(name)):
            leaves.setdefault(path, (name, path, kind, size))
    return list(leaves.values())


_HUGE = {"float": [1e308, -1e308, math.nan, math.inf], "int": [10**30, -(10**30)]}


@pytest.mark.parametrize("value_index", range(4))
def test_every_numeric_field_has_a_range(value_index):
    """Every numeric field of every base, set to ±1e308, NaN or inf (±1e30
    for a count), is refused naming it: no field is unbounded."""
    unbounded = []
    for name, path, kind, size in _every_leaf():
        values = _HUGE["float" if kind == "list" else kind]
        value = values[value_index % len(values)]
        if kind == "list":
            value = [value] * max(size, 1)
        scenario = base(name)
        set_field(scenario, path, value)
        try:
            validate(scenario)
        except ScenarioError as exc:
            check_refusal(exc, [(path, value)])
        else:
            unbounded.append((name, path, value))
    assert not unbounded


# "Range: [lo, hi]" (or "(lo, hi]", "each in ...", "a whole number in ...")
# in a field's comment: the range that field's validator checks.
_RANGE = re.compile(
    r"Range: (?:null or )?(?:each(?: \w+)? in |a whole number in )?"
    r"([\[(])(-?[\d.e+-]+), (-?[\d.e+-]+)([\])])(?![^.;]*(?:,| the ))"
)


def _stated_ranges():
    ranges = []
    for name in ("regulation", "regulation/dynamic", "conveyor_pick"):
        scenario = base(name)
        for path, kind, size in numeric_leaves(scenario):
            match = _RANGE.search(_comment(scenario, path) or "")
            if match:
                ranges.append((name, path, kind, size, match.groups()))
    return ranges


def _comment(scenario, path):
    """The comment above the field at `path` (followed when it is "See
    `other`."), or None for a field of a Drake config."""
    *parents, name = path.split(".")
    owner = scenario
    for parent in parents:
        owner = get_field(owner, parent)
    if not dataclasses.is_dataclass(owner):
        return None
    comments = field_comments(type(owner))
    name = re.sub(r"\[\d+\]$", "", name)
    comment = comments.get(name, "")
    see = re.fullmatch(r"See `(\w+)`\.", comment)
    return comments.get(see.group(1), "") if see else comment


def test_every_numeric_field_states_its_range():
    """In the comment above it (and so on the schema page)."""
    silent = [
        (name, path)
        for name, path, _, _ in _every_leaf()
        if "Range" not in (_comment(_base(name), path) or "Range")
    ]
    assert not silent


def test_the_stated_ranges_are_the_checked_ones():
    """Just outside a range a field's comment states, the field is refused
    naming it; at its closed ends (and inside) accepted, unless another
    field's bound refuses it (then named too)."""
    ranges = _stated_ranges()
    assert len(ranges) > 60
    for name, path, kind, size, (left, lo, hi, right) in ranges:
        lo, hi = float(lo), float(hi)
        if kind == "int":
            lo, hi = int(lo), int(hi)
        step = 1 if kind == "int" else max(abs(lo), abs(hi), 1.0) * 1e-6
        for value, inside in (
            (lo, left == "["),
            (hi, right == "]"),
            (lo - step, False),
            (hi + step, False),
        ):
            scenario = base(name)
            set_field(scenario, path, [value] * size if kind == "list" else value)
            try:
                validate(scenario)
            except ScenarioError as exc:
                message = str(exc)
                check_refusal(exc, [(path, value)])
                own = re.match(re.escape(path) + r"(\[\d+\])?: must be", message)
                # (Inside, only another field's rule may refuse it.)
                assert not (inside and own), (path, value, message)
            else:
                assert inside, (path, value, "accepted outside its stated range")


# ---------------------------------------------------------------------------
# The runs: accepted cases, a few control periods each, in one subprocess.

# Fields that only bound how long a plan or a tick may take: their in-range
# extremes are slow, not wrong (validation still fuzzes them).
_BUDGETS = {
    "controller.planning_checks",
    "controller.planning_time",
    "controller.max_iterations",
    "controller.min_iterations",
    "controller.num_rollouts",
    "controller.num_waypoints",
    "controller.upsampling",
    "controller.substeps",
    "controller.max_substeps",
    "controller.ik_attempts",
    "controller.patience",
}


def _runnable(mutations):
    return not any(path in _BUDGETS for path, _ in mutations)


def run_batch(batch_file):
    """Runs each case of a JSON batch (base, mutations) for a few control
    periods; prints one JSON line per case: ok, or the exception."""
    from hjb_drake.apps.episode.preflight import PreflightError
    from hjb_drake.apps.episode.run import run_scenario
    from hjb_drake.apps.warehouse.run import run_warehouse
    from hjb_drake.model.ik import UnreachableTargetError

    warnings.simplefilter("ignore")
    for name, mutations in json.loads(Path(batch_file).read_text()):
        mutations = [(path, _decode(value)) for path, value in mutations]
        print(json.dumps({"case": [name, repr(mutations)]}), flush=True)
        scenario = apply(name, mutations)
        scenario.duration = min(scenario.duration, 3.5 * scenario.control_period)
        try:
            if isinstance(scenario, WarehouseScenario):
                run_warehouse(scenario)
            else:
                run_scenario(scenario)
            outcome = "ok"
        except (ScenarioError, UnreachableTargetError, PreflightError) as exc:
            outcome = f"refused: {' '.join(str(exc).split())}"
        except Exception as exc:  # noqa: BLE001 - what the test reports
            outcome = f"crash: {type(exc).__name__}: {exc}"
        print(json.dumps({"outcome": outcome}), flush=True)


def _encode(value):
    # JSON has no inf/NaN/huge ints of its own.
    if isinstance(value, float) and not math.isfinite(value):
        return {"float": repr(value)}
    if isinstance(value, int) and abs(value) > 2**53:
        return {"int": str(value)}
    if isinstance(value, list):
        return [_encode(v) for v in value]
    return value


def _decode(value):
    if isinstance(value, dict):
        return float(value["float"]) if "float" in value else int(value["int"])
    if isinstance(value, list):
        return [_decode(v) for v in value]
    return value


def _subprocess(args, **kwargs):
    return subprocess.run(
        [sys.executable, *args],
        check=False,
        capture_output=True,
        text=True,
        cwd=kwargs.pop("cwd", ROOT),
        timeout=kwargs.pop("timeout", 300),
        **kwargs,
    )


def _run_in_subprocess(accepted, tmp_path):
    """The outcome of each case (``ok``, ``refused: ...``) run in one
    subprocess, which must end normally (a Drake assertion aborts it)."""
    batch = tmp_path / "batch.json"
    batch.write_text(
        json.dumps([[n, [(p, _encode(v)) for p, v in m]] for n, m in accepted])
    )
    done = _subprocess([__file__, "--run-batch", str(batch)])
    lines = [
        json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")
    ]
    started = [line["case"] for line in lines if "case" in line]
    outcomes = [line["outcome"] for line in lines if "outcome" in line]
    assert done.returncode == 0, (
        f"the run subprocess ended with {done.returncode} in case {started[-1:]}: "
        f"{done.stderr[-2000:]}"
    )
    assert len(outcomes) == len(accepted)
    return outcomes


# At the top of their ranges, the gains and weights multiply to finite
# numbers: Q gain² (the reported OverflowError's product) and DiffIK's
# gain K (its LinearConstraint's A, the reported abort) run.
_BIG = [("controller.gain", MAX_GAIN)]
LARGEST_GAINS = [
    ("regulation/hjb", _BIG + [("controller.q_diag", [1e7] * 6)]),
    ("regulation", _BIG + [("controller.joint_q_diag", [1e7] * 6)]),
    ("regulation/hjb", _BIG + [("controller.r_diag", [1e-3] * 6)]),
    ("regulation/drake_diffik", _BIG + [("controller.position_gain", 1e3)]),
    ("regulation/drake_diffik", _BIG + [("controller.orientation_gain", 1e3)]),
    ("obstacles/drake_diffik_collision", _BIG + [("controller.position_gain", 1e3)]),
    ("regulation/adp", _BIG + [("controller.q_diag", [1e7] * 6)]),
] + [(name, _BIG) for name in BASES if name.startswith("inside/")]


@pytest.fixture(scope="module")
def run_outcomes(tmp_path_factory):
    """{case: outcome} of the fuzz's accepted cases and LARGEST_GAINS, run
    in one subprocess (the import is paid once)."""
    accepted = [
        (name, mutations)
        for name, mutations, ok in fuzz_validation(FUZZ_EXAMPLES)
        if ok and _runnable(mutations)
    ]
    for name, mutations in LARGEST_GAINS:
        validate(apply(name, mutations))
    cases_run = LARGEST_GAINS + accepted
    outcomes = _run_in_subprocess(cases_run, tmp_path_factory.mktemp("runs"))
    return {repr(case): outcome for case, outcome in zip(cases_run, outcomes)}


def test_what_validation_accepts_runs(run_outcomes):
    crashes = {c: o for c, o in run_outcomes.items() if o.startswith("crash")}
    assert not crashes
    assert len(run_outcomes) >= 40  # (with LARGEST_GAINS)
    ok = sum(o == "ok" for o in run_outcomes.values())
    assert ok >= len(run_outcomes) // 2


def test_the_largest_gains_run(run_outcomes):
    for case in LARGEST_GAINS:
        assert run_outcomes[repr(case)] == "ok", case


# ---------------------------------------------------------------------------
# The command line: `hjb-drake run` / `pick` with --set, in one subprocess
# for a sample of cases (exit 0 or 2, one `error:` line naming the field,
# no traceback, nothing written on exit 2).


def _yaml_value(value):
    if isinstance(value, list):
        return "[" + ", ".join(_yaml_value(v) for v in value) + "]"
    if isinstance(value, float):
        if math.isnan(value):
            return ".nan"
        if math.isinf(value):
            return ".inf" if value > 0 else "-.inf"
        return repr(value)
    return str(value)


_CLI_BASES = {
    "regulation": ("run", "scenarios.yaml:regulation"),
    "regulation_obstacle": ("run", "scenarios.yaml:regulation_obstacle"),
    "tracking_circle": ("run", "scenarios.yaml:tracking_circle"),
    "table_pick": ("pick", "warehouse.yaml:table_pick"),
}


def cli_command(name, mutations, out):
    command, spec = _CLI_BASES[name]
    args = [command, spec, "--set", "duration=0.03", "--output-dir", str(out)]
    if command == "run":
        args += ["--plant", "kinematic"]
        if name == "tracking_circle":
            args += ["--set", "target.quaternion_xyzw=null"]
            args += ["--set", "target.rpy_deg=[180, 0, 0]"]
    for path, value in mutations:
        args += ["--set", f"{path}={_yaml_value(value)}"]
    return args


def run_cli_batch(batch_file):
    """Runs `hjb-drake` (hjb_drake.cli.main) on each command line of a JSON
    batch; prints one JSON line per case: its exit code and stderr."""
    import contextlib
    import io
    import traceback

    from hjb_drake.cli import main

    for args in json.loads(Path(batch_file).read_text()):
        print(json.dumps({"case": args}), flush=True)
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = main(args)
            except SystemExit as exc:
                code = exc.code
            except BaseException:  # noqa: BLE001 - an uncaught one is the bug
                traceback.print_exc(file=err)
                code = "traceback"
        print(json.dumps({"code": code, "stderr": err.getvalue()}), flush=True)


_CLI_BASE_NAMES = tuple(_CLI_BASES)


def cli_names_a_mutated_field(line, mutations):
    """Whether an ``error: ...`` line names a field set: ``error: --set
    KEY=VALUE: problem`` (KEY one), or ``error: after --set ...: FIELD:
    problem`` / ``error: FILE:NAME with the command-line overrides: FIELD:
    problem`` (the message after the prefix names one)."""
    where, _, message = line.removeprefix("error: ").partition(": ")
    if where.startswith("--set "):
        key = where.removeprefix("--set ").split("=", 1)[0]
        return any(path == key or path.startswith(key) for path, _ in mutations)
    assert where.startswith("after --set ") or where.endswith("overrides"), line
    return names_a_mutated_field(message, mutations)


# The three reported crashes on the command line (the DiffIK one aborted
# the process in Drake): `--set controller=!X {gain: 1e308}`.
REPORTED = ["!HjbReachConfig", "!HjbConfig", "!DrakeDiffIkConfig"]


def _reported_command(controller, out):
    return [
        "run",
        "regulation",
        "--plant",
        "kinematic",
        "--set",
        f"controller={controller} {{gain: 1e308}}",
        "--output-dir",
        str(out),
    ]


def _reported_line(controller):
    return (
        f"error: after --set controller={controller} {{gain: 1e308}}: "
        "controller.gain: must be a number in (0, 1000], got 1e+308"
    )


@pytest.fixture(scope="module")
def cli_results(tmp_path_factory):
    """[(mutations, output dir, args, {code, stderr})] of the command lines
    run in one subprocess: a sample of the validation fuzz's cases on the
    command line's scenarios (every fourth, accepted or not), then the
    reported crashes (mutations None)."""
    tmp = tmp_path_factory.mktemp("cli")
    sample = fuzz_validation(40, _CLI_BASE_NAMES)[::4]
    cases_run = [
        (mutations, tmp / f"out{i}", cli_command(name, mutations, tmp / f"out{i}"))
        for i, (name, mutations, _) in enumerate(sample)
        if _runnable(mutations)
    ]
    cases_run += [
        (None, tmp / c[1:], _reported_command(c, tmp / c[1:])) for c in REPORTED
    ]
    (tmp / "batch.json").write_text(json.dumps([args for *_, args in cases_run]))
    done = _subprocess([__file__, "--run-cli-batch", str(tmp / "batch.json")])
    assert done.returncode == 0, done.stderr[-2000:]
    results = [json.loads(x) for x in done.stdout.splitlines() if x.startswith("{")]
    results = [r for r in results if "code" in r]
    assert len(results) == len(cases_run)
    return [(*case, result) for case, result in zip(cases_run, results)]


def test_the_command_line_exits_0_or_2_naming_the_field(cli_results):
    codes = []
    for mutations, out, args, result in cli_results:
        if mutations is None:
            continue
        codes.append(result["code"])
        assert result["code"] in (0, 2), (args, result)
        if result["code"] == 2:
            (line,) = result["stderr"].strip().splitlines()
            assert line.startswith("error: "), line
            assert cli_names_a_mutated_field(line, mutations), (args, line)
            assert not out.exists() or not any(out.iterdir()), (args, line)
        else:
            assert "Traceback" not in result["stderr"], result
            assert out.exists() and any(out.iterdir()), args
    assert 0 in codes and 2 in codes, codes


# ---------------------------------------------------------------------------
# The three reported crashes, by name.


@pytest.mark.parametrize("controller", REPORTED)
def test_a_gain_of_1e308_is_refused_in_a_file(tmp_path, controller):
    path = tmp_path / "s.yaml"
    path.write_text(
        "s:\n"
        f"  controller: {controller} {{gain: 1e308}}\n"
        "  start: {joint_positions: [0, -1.5708, 1.5708, -1.5708, -1.5708, 0]}\n"
        "  target: !FixedTarget\n"
        "    pose: {position: [-0.5, 0.5, 0.2], rpy_deg: [180, 0, 0]}\n"
    )
    with pytest.raises(
        ScenarioError,
        match=re.escape(
            "s: controller.gain: must be a number in (0, 1000], got 1e+308"
        ),
    ):
        load_scenario(str(path), "s")


def test_the_reported_crashes_exit_2_on_the_command_line(cli_results):
    results = {args[5]: (out, result) for _, out, args, result in cli_results}
    for controller in REPORTED:
        out, result = results[f"controller={controller} {{gain: 1e308}}"]
        assert result["code"] == 2, result
        assert result["stderr"].strip().splitlines() == [_reported_line(controller)]
        assert not out.exists()


# What the fuzz found beyond the reported three, each refused now (it was
# accepted, then crashed or misled).
@pytest.mark.parametrize(
    "name, path, value, message",
    [
        # int(inf) in ADP's substep count: OverflowError.
        (
            "regulation/adp",
            "controller.substep_fraction",
            5e-324,
            "controller.substep_fraction: must be a number in [0.001, 1], got 5e-324",
        ),
        # numpy's normal(scale=-0.0) in the IK retries: "ValueError: scale < 0".
        (
            "regulation/stomp",
            "controller.ik_perturbation",
            -0.0,
            "controller.ik_perturbation: must be a number in [0, 3.2], got -0.0",
        ),
        # Below what the IK reaches: an exact target called unreachable.
        (
            "tracking_circle",
            "reachability_tolerance",
            1e-10,
            "reachability_tolerance: must be a number in [1e-08, 1], got 1e-10",
        ),
        # Unchecked with the kinematic plant.
        (
            "regulation",
            "plant.multibody_plant.time_step",
            math.nan,
            "plant.multibody_plant.time_step: must be a number in [1e-05, 0.008]",
        ),
    ],
)
def test_what_the_fuzz_found_is_refused(name, path, value, message):
    scenario = base(name)
    set_field(scenario, path, value)
    with pytest.raises(ScenarioError, match=re.escape(message)):
        validate(scenario)


@pytest.mark.parametrize(
    "name, path, entry",
    [
        ("regulation", "obstacles", SphereObstacle(center=[5.0, 5.0, 5.0])),
        ("table_pick", "table.items", None),
        ("conveyor_pick", "camera.blackouts", Blackout(start=1.0, end=2.0)),
        ("table_pick", "rendered_camera.blackouts", Blackout(start=1.0, end=2.0)),
        ("table_pick", "supervisor.box_slots", [0.0, 0.0]),
    ],
)
def test_the_lists_of_entries_are_bounded(name, path, entry):
    scenario = base(name)
    entries = get_field(scenario, path)
    set_field(scenario, path, [entry or entries[0]] * 1000)
    validate(scenario)
    set_field(scenario, path, [entry or entries[0]] * 1001)
    with pytest.raises(ScenarioError, match=re.escape(f"{path}: at most 1000 entries")):
        validate(scenario)


def test_drakes_plant_names_are_checked_before_building():
    """A name Drake's AddMultibodyPlant refuses (a RuntimeError and a
    traceback after loading, before) is refused naming the field; every
    name allowed builds."""
    for name, choices in MULTIBODY_PLANT_CHOICES.items():
        scenario = base("regulation/dynamic")
        setattr(scenario.plant.multibody_plant, name, "foo")
        with pytest.raises(ScenarioError, match=f"plant.multibody_plant.{name}: "):
            validate(scenario)
        for choice in choices:
            config = MultibodyPlantConfig(time_step=0.001)
            setattr(config, name, choice)
            AddMultibodyPlant(config, DiagramBuilder())


def test_the_diffik_abort_exits_2_from_the_console_script(tmp_path):
    """The one that killed the process: through ``python -m hjb_drake``,
    as a user runs it."""
    out = tmp_path / "out"
    done = _subprocess(
        ["-m", "hjb_drake", *_reported_command("!DrakeDiffIkConfig", out)],
        cwd=tmp_path,
    )
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip().splitlines() == [_reported_line("!DrakeDiffIkConfig")]
    assert not out.exists()


if __name__ == "__main__":
    if sys.argv[1] == "--run-batch":
        run_batch(sys.argv[2])
    elif sys.argv[1] == "--run-cli-batch":
        run_cli_batch(sys.argv[2])
