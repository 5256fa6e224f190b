"""Helpers the test files share (imported as `helpers`: pytest puts tests/
on the path)."""

import dataclasses
import signal
import subprocess

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from hjb_drake.apps.episode.scenario import Scenario, load_scenario
from hjb_drake.control.registry import make_controller
from hjb_drake.model.arm import add_ur10_model
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.sim.station import add_obstacle_geometry
from hjb_drake.systems import CollisionCostObserver

# Relative tolerance for floating-point rounding: a few ulps (2.2e-16 each)
# of rounding accumulated over a computation, with a wide safety factor, and
# still far below any physical or solver tolerance the tests check. It is
# for comparisons whose value can sit exactly at its bound (a saturated
# command at its limit, a scale clamped at 1, a norm at its bound, a joint
# held at its limit, one quantity computed two ways): there the last bit
# would otherwise decide the outcome.
ROUNDING = 1e-9


def is_half_turn(e, tol=1e-9) -> bool:
    """Whether a pose error's rotation (e[3:], angle-axis) is within `tol`
    of a half turn. There r and -r are the same rotation, and which one a
    computation gives is the sign of its quaternion's w, which is rounding
    (±0): two computations of the same pose can give either."""
    return abs(float(np.linalg.norm(np.asarray(e, dtype=float)[3:6])) - np.pi) < tol


def plus_rounding(bound, rel=ROUNDING):
    """`bound` raised by `rel` of its magnitude: ``x <= plus_rounding(b)``
    is ``x <= b`` up to rounding (element-wise for arrays)."""
    bound = np.asarray(bound, dtype=float)
    return bound + rel * np.abs(bound)


def minus_rounding(bound, rel=ROUNDING):
    """`bound` lowered by `rel` of its magnitude: ``x >= minus_rounding(b)``
    is ``x >= b`` up to rounding (element-wise for arrays)."""
    bound = np.asarray(bound, dtype=float)
    return bound - rel * np.abs(bound)


def assert_equal_to_rounding(actual, expected, scale=None, rel=ROUNDING):
    """Asserts ``actual == expected`` up to rounding: element-wise within
    `rel` of `scale` (by default the largest |expected|), so entries that
    should be exactly zero get the same absolute tolerance as the rest."""
    expected = np.asarray(expected, dtype=float)
    if scale is None:
        scale = float(np.max(np.abs(expected), initial=0.0))
    np.testing.assert_allclose(actual, expected, rtol=rel, atol=rel * scale)


def kinematic_scenario(
    scenarios_file, name, duration=None, *, angular_speed=None, **fields
) -> Scenario:
    """A scenario of the file on the kinematic plant (the fast one), with its
    duration, its circle's angular speed and any top-level field replaced."""
    scenario = load_scenario(scenarios_file, name)
    scenario.plant.mode = "kinematic"
    if duration is not None:
        scenario.duration = duration
    if angular_speed is not None:
        scenario.target.angular_speed = angular_speed
    for key, value in fields.items():
        setattr(scenario, key, value)
    return scenario


def baseline_factory(config):
    """A `controller_factory` building the baseline a config names (through
    the registry, as a scenario naming it would)."""

    return lambda context: make_controller(config, context)


def positional_factory(make, **options):
    """A `controller_factory` from ``make(kinematics, obstacles, spheres,
    period=..., **options)`` (a system module's own builder), given the
    context's control period."""
    return lambda context: make(
        context.kinematics,
        context.obstacles,
        context.spheres,
        period=context.period,
        **options,
    )


def observer_diagram(obstacles):
    """A UR10 plant, the obstacles' SceneGraph source and a
    CollisionCostObserver (w = 5, k = 50) wired to both; returns (diagram,
    plant, observer, kinematics)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    add_ur10_model(plant)
    plant.Finalize()
    kinematics = ArmKinematics(plant)
    geometry = add_obstacle_geometry(builder, scene_graph, obstacles)
    observer = builder.AddSystem(
        CollisionCostObserver(
            kinematics,
            obstacles,
            w=5.0,
            k=50.0,
            obstacle_geometry_ids=geometry.geometry_ids,
        )
    )
    builder.Connect(
        plant.get_state_output_port(), observer.GetInputPort("estimated_state")
    )
    builder.Connect(
        scene_graph.get_query_output_port(), observer.GetInputPort("query_object")
    )
    return builder.Build(), plant, observer, kinematics


# Wall-clock figures of a benchmark episode: the only fields allowed to
# differ between two runs of it.
TIMING_FIELDS = {"mean_compute_time", "first_compute_time"}


def comparable(summary) -> dict:
    """An episode summary without its timings, each value as its repr:
    exact for floats, and NaN (a run that never converged) equals itself."""
    return {
        name: repr(value)
        for name, value in dataclasses.asdict(summary).items()
        if name not in TIMING_FIELDS
    }


def start_interruptible(command) -> subprocess.Popen:
    """Starts `command` (text pipes for stdout and stderr) with SIGINT
    caught, as a terminal starts it, whatever this process inherited: a
    shell's background job starts with SIGINT ignored, a child inherits an
    ignored signal, and Python then leaves Ctrl-C ignored. (A caught signal
    is reset to its default in the child.)"""
    ignored = signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    if ignored:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        return subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
    finally:
        if ignored:
            signal.signal(signal.SIGINT, signal.SIG_IGN)


def read_until_progress(process: subprocess.Popen) -> list[str]:
    """Reads `process`'s stderr up to and including the run's first progress
    line ("simulated ..."), and returns the lines before it. Those can only
    be other libraries' notices (matplotlib says "building the font cache"
    when a cold machine takes over 5 s to scan its fonts); a traceback or
    the end of the output before the progress line fails the test."""
    before = []
    for line in process.stderr:
        if line.startswith("simulated "):
            assert not any("Traceback" in b for b in before), before
            return before
        before.append(line)
    raise AssertionError(f"no progress line; stderr: {''.join(before)!r}")
