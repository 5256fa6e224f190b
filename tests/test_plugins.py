"""A controller of one's own, as a researcher brings it: the example
plug-in (examples/dls_controller) installed as a package, found through its
entry point, run by its tag in a scenario file and ``--set``, and compared
in Table I's smoke run; the registry's rules and errors; module:attribute
without packaging."""

from __future__ import annotations

import dataclasses
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hjb_drake.apps.episode.metrics import after_start_contact
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import (
    Scenario,
    dump_scenario,
    load_scenario,
    load_scenario_text,
    validate_scenario,
)
from hjb_drake.benchmark.calibration import calibration_tasks
from hjb_drake.benchmark.methods import make_method, method_error
from hjb_drake.control.configs import HjbConfig, HjbReachConfig
from hjb_drake.control.ours import make_hjb_controller
from hjb_drake.control.registry import (
    ControllerSpec,
    controller_names,
    controllers,
    register_controller,
    resolve_controller,
    spec_for,
)
from hjb_drake.loading import ScenarioError

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples" / "dls_controller"


def _env(*paths) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([*map(str, paths), str(REPO)])
    return env


def _hjb_drake(args, env, cwd, check=True):
    done = subprocess.run(
        [sys.executable, "-m", "hjb_drake", *args],
        env=env,
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    if check:
        assert done.returncode == 0, done.stderr
    return done


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The example plug-in installed (pip, no dependencies) into a target
    directory of its own: a package like any other, found on sys.path."""
    target = tmp_path_factory.mktemp("site")
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--target",
            str(target),
            str(EXAMPLE),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    if done.returncode != 0 and "flit_core" in done.stderr:
        pytest.skip("pip could not get the example's build backend (flit_core)")
    assert done.returncode == 0, done.stderr
    return target


# The commands the installed plug-in goes through, in one process (each
# ``python -m hjb_drake`` would import Drake again: 4-5 s each).
_COMMANDS = """
from hjb_drake.cli import main
for argv in {argvs!r}:
    print("=== " + argv[0], flush=True)
    print("=== exit", main(argv), flush=True)
"""


def test_an_installed_plugin_runs_by_its_tag_and_in_table1(installed, tmp_path):
    out, table = tmp_path / "run", tmp_path / "table1"
    argvs = [
        ["list-controllers"],
        # Its tag through --set, on a scenario with an obstacle it ignores.
        [
            "run",
            "regulation_obstacle",
            "--set",
            "controller=!DlsConfig {damping: 0.02}",
            "--duration",
            "0.3",
            "--output-dir",
            str(out),
        ],
        # Table I's smoke run, under the same calibration as ours.
        [
            "benchmark",
            "table1",
            "--smoke",
            "--methods",
            "dls",
            "--max-tasks",
            "1",
            "--trials",
            "1",
            "--calibration-tasks",
            "1",
            "--target-time",
            "1.5",
            "--workers",
            "1",
            "--output-dir",
            str(table),
        ],
    ]
    done = subprocess.run(
        [sys.executable, "-c", _COMMANDS.format(argvs=argvs)],
        env=_env(installed),
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    sections = done.stdout.split("=== ")[1:]
    assert [s.strip() for s in sections[1::2]] == ["exit 0"] * 3, done.stderr
    listed, ran = sections[0].splitlines(), sections[2]
    (row,) = [line for line in listed if line.startswith("dls ")]
    assert "!DlsConfig" in row and "damped least squares" in row
    assert row.endswith("hjb-dls 0.1.0")  # the entry point's package
    assert listed[2].startswith("hjb_reach ")  # ours first, after the header

    assert "controller: damped least squares (!DlsConfig)" in ran
    # It ignores obstacles, and the result says so once.
    assert ran.count("does not handle a !SphereObstacle") == 1
    resolved = (out / "regulation_obstacle.scenario.yaml").read_text()
    assert "!DlsConfig" in resolved and "damping: 0.02" in resolved

    page = (table / "table1.md").read_text()
    assert "Methods: dls (!DlsConfig, hjb-dls 0.1.0)." in page
    assert "--methods dls" in page and "--target-time 1.5" in page
    assert "| dls |" in page


# Registers the example by module:attribute, loads a scenario by its tag,
# dumps and reloads it, and has its own validation name a field.
_MODULE_ATTRIBUTE = '''
from hjb_drake.apps.episode.scenario import dump_scenario, load_scenario_text
from hjb_drake.benchmark.methods import make_method
from hjb_drake.loading import ScenarioError

m = make_method("hjb_dls:SPEC")
print(m.name, type(m.config).__name__, m.spec.origin)
text = """
controller: !DlsConfig {damping: 0.1}
start: {joint_positions: [0, -1.5, 1.5, -1.5, -1.5, 0]}
target: {pose: {position: [-0.5, 0.5, 0.2], rpy_deg: [180, 0, 0]}}
"""
s = load_scenario_text(text)
print(type(s.controller).__name__, s.controller.damping)
again = load_scenario_text(dump_scenario(s))
print(type(again.controller).__name__, again.controller.damping)
try:
    load_scenario_text(text.replace("0.1", "-1"))
except ScenarioError as error:
    print(error)
'''


def test_module_attribute_names_a_controller_without_packaging(tmp_path):
    # (In a process of its own: registering adds to this process's unions.)
    done = subprocess.run(
        [sys.executable, "-c", _MODULE_ATTRIBUTE],
        env=_env(EXAMPLE),
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [
        "dls DlsConfig module hjb_dls",
        "DlsConfig 0.1",
        "DlsConfig 0.1",
        "controller.damping: must be >= 0, got -1.0",
    ]


@pytest.mark.parametrize(
    "name, words",
    [
        ("dlss", "unknown dlss (known: hjb_reach"),
        ("no_such_module:SPEC", "module 'no_such_module' does not import"),
        ("hjb_drake.controllers:NOPE", "has no attribute 'NOPE'"),
        ("hjb_drake.controllers:Handles", "a type, not a ControllerSpec"),
    ],
)
def test_a_bad_method_name_is_one_line_naming_it(name, words):
    error = method_error([name])
    assert error.startswith("--methods: ") and words in error
    assert "\n" not in error
    with pytest.raises(ValueError, match="NOPE|dlss|no_such|ControllerSpec"):
        resolve_controller(name)


def test_a_bad_methods_flag_exits_2_with_one_line(tmp_path):
    done = _hjb_drake(
        ["benchmark", "table1", "--smoke", "--methods", "hjb,nope:SPEC"],
        _env(),
        tmp_path,
        check=False,
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        (
            "error: --methods: nope:SPEC: module 'nope' does not import: "
            "No module named 'nope'"
        )
    ]


def test_ours_are_registered_through_the_same_api():
    names = controller_names()
    assert names[0] == "hjb_reach"
    assert {"hjb", "hjb_avoid", "rrt_kdl", "drake_diffik_collision"} <= set(names)
    # The untagged controller entry is the union's first type.
    union = Scenario.__dataclass_fields__["controller"].type
    assert union.__args__[0] is HjbReachConfig
    assert set(union.__args__) == {s.config_type for s in controllers()}
    assert isinstance(load_scenario_text(_SCENARIO).controller, HjbReachConfig)
    for spec in controllers():
        assert spec.origin.startswith("hjb-drake ")
        assert spec_for(spec.config_type()) is spec
        assert make_method(spec.name).config.__class__ is spec.config_type


_SCENARIO = """
start: {joint_positions: [0, -1.5, 1.5, -1.5, -1.5, 0]}
target: {pose: {position: [-0.5, 0.5, 0.2], rpy_deg: [180, 0, 0]}}
"""


def test_registration_refuses_what_would_break_the_schema():
    base = spec_for(HjbReachConfig())

    @dataclasses.dataclass
    class NoGain:
        speed: float = 1.0

    @dataclasses.dataclass
    class Child(HjbReachConfig):
        extra: float = 0.0

    cases = [
        (dataclasses.replace(base, name="a,b"), "a method name is letters"),
        (dataclasses.replace(base, name="hjb"), "the name is taken"),
        (dataclasses.replace(base, name="other"), "the tag !HjbReachConfig is taken"),
        (ControllerSpec("nogain", NoGain, base.factory), "has no `gain` field"),
        (ControllerSpec("child", Child, base.factory), "subclass and base"),
    ]
    for spec, words in cases:
        with pytest.raises(ValueError, match=words):
            register_controller(spec)
    # The same spec again is no error.
    assert register_controller(base) is base
    assert "child" not in controller_names()


def test_an_unregistered_config_is_refused_naming_the_field():
    @dataclasses.dataclass
    class Stranger:
        gain: float = 1.0

    scenario = load_scenario_text(_SCENARIO)
    scenario.controller = Stranger()
    with pytest.raises(ScenarioError, match="^controller: "):
        validate_scenario(scenario)


def test_dump_keeps_a_registered_subclass_free_tag():
    # Ours dump with their own tag (no registered type is another's
    # subclass, so the dumper's first isinstance match is the type itself).
    for spec in controllers():
        scenario = load_scenario_text(_SCENARIO)
        scenario.controller = spec.config_type()
        text = dump_scenario(scenario)
        tagged = f"!{spec.tag}" in text
        assert tagged or spec.config_type is HjbReachConfig
        assert type(load_scenario_text(text).controller) is spec.config_type


def test_the_calibration_set_is_the_documented_spread():
    @dataclasses.dataclass
    class Tasks:
        regulation: list = dataclasses.field(default_factory=lambda: list(range(25)))

    assert calibration_tasks(Tasks(), 8) == [0, 3, 6, 9, 12, 15, 18, 21]
    assert calibration_tasks(Tasks(), 2) == [0, 12]


def test_the_example_law_is_damped_least_squares():
    spec = importlib.util.spec_from_file_location(
        "example_dls_law", EXAMPLE / "hjb_dls" / "__init__.py"
    )
    # (Only its pure law, loaded without registering it.)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)

    rng = np.random.default_rng(0)
    J = rng.normal(size=(6, 6))
    e, twist = rng.normal(size=6), rng.normal(size=6)
    u = module.dls_velocity(J, e, twist, 2.0, 0.0)
    np.testing.assert_allclose(J @ u, twist - 2.0 * e, atol=1e-9)
    damped = module.dls_velocity(J, e, twist, 2.0, 0.5)
    assert np.linalg.norm(damped) < np.linalg.norm(u)


# ---------------------------------------------------------------------------
# Honest results: what ran, at which period, with which shapes.


def _kinematic(name, duration):

    scenario = load_scenario("scenarios.yaml", name)
    scenario.plant.mode = "kinematic"
    scenario.duration = duration
    return scenario


def test_controller_factory_gets_the_control_period_and_must_keep_it():

    scenario = _kinematic("regulation", 0.1)
    scenario.control_period = 0.004
    periods = []

    def factory(context):
        periods.append(context.period)
        return make_hjb_controller(HjbConfig(), context.kinematics, context.period)

    result = run_scenario(scenario, controller_factory=factory)
    assert periods == [0.004]
    assert result.times.shape == (25,)
    assert result.controller == "HjbController (from controller_factory)"
    # A controller built at another period is refused, naming both.
    with pytest.raises(ValueError, match=r"period 0\.008 s.*control_period is 0\.004"):
        run_scenario(
            scenario,
            controller_factory=lambda context: make_hjb_controller(
                HjbConfig(), context.kinematics
            ),
        )


def test_every_per_step_series_has_a_row_per_step_and_flags_are_booleans():

    scenario = _kinematic("regulation", 0.2)
    scenario.controller = HjbConfig()
    result = run_scenario(scenario)
    n = result.times.size
    assert result.controller == "hjb, the paper's law (!HjbConfig)"
    for name in (
        "saturated",
        "fault",
        "target_stale",
        "command_dropped",
        "command_limited",
        "protective_stop",
    ):
        series = getattr(result, name)
        assert series.shape == (n,) and series.dtype == bool, name
    for name in ("collision_cost", "clearance", "value", "compute_time"):
        assert getattr(result, name).shape == (n,), name
    assert result.u.shape == (n, 6) and result.desired_pose.shape == (n, 7)


def test_a_contact_present_at_the_start_and_left_is_no_collision_after_it():

    assert after_start_contact([-0.001, -0.0005, 0.01, 0.02]) == (2, 0.01)
    assert after_start_contact([-0.001, 0.01, -0.002])[1] == -0.002
    assert after_start_contact([-0.1, -0.1]) == (None, -0.1)
    assert after_start_contact([0.05, -0.01, float("nan")]) == (1, -0.01)

    # regulation_obstacle starts 0.09 cm inside its sphere; hjb_reach
    # leaves and keeps clear.
    result = run_scenario(_kinematic("regulation_obstacle", 1.0))
    assert result.collided and not result.collided_after_start


def test_a_broken_entry_point_is_named_and_the_others_still_load(tmp_path):
    # A package whose entry point names a module that does not import.
    dist = tmp_path / "site" / "broken_plugin-1.0.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: broken-plugin\nVersion: 1.0\n"
    )
    (dist / "entry_points.txt").write_text(
        "[hjb_drake.controllers]\nbroken = no_such_plugin_module:SPEC\n"
    )
    done = _hjb_drake(
        ["list-controllers"], _env(tmp_path / "site"), tmp_path, check=False
    )
    assert done.returncode == 2
    assert "hjb_reach " in done.stdout  # ours are listed
    (line,) = [x for x in done.stdout.splitlines() if x.startswith("broken ")]
    assert "broken-plugin 1.0" in line and "no_such_plugin_module" in line
    assert "Traceback" not in done.stderr
