"""The command stage (hjb_drake.control.command_stage) and its place in the
loop: its guarantees property-tested on the pure function, over the paper's
law, hjb_avoid and hjb_reach (10 000 cases each); in every controller's path; smooth
stops (stale target, fault, Ctrl-C) as ramps on the dynamic plant; the
position-limit braking on both plants; the latency predictor."""

import json
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import (
    kinematic_scenario,
    plus_rounding,
    read_until_progress,
    start_interruptible,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hjb_drake.apps.episode.diagram import build_diagram
from hjb_drake.apps.episode.preflight import Preflight, run_preflight
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import load_scenario, validate_scenario
from hjb_drake.benchmark.episodes import Protocol, episode_scenario
from hjb_drake.benchmark.tasks import TaskSet
from hjb_drake.control import laws
from hjb_drake.control.avoid import AvoidanceConfig, hjb_avoid_velocity
from hjb_drake.control.command_stage import (
    DEFAULT_ACCELERATION,
    MAX_PREDICTED_PERIODS,
    brake_speed,
    command_limits,
    limit_command,
)
from hjb_drake.control.configs import HjbAvoidConfig, HjbConfig, HjbReachConfig
from hjb_drake.control.latency import update_latency_estimate
from hjb_drake.control.reach import GoalMemory, reach_velocity
from hjb_drake.control.registry import controllers
from hjb_drake.sim.configs import CommandStageConfig, PlantConfig
from hjb_drake.sim.logs import StepLogs
from hjb_drake.sim.run import is_interrupt, simulate
from hjb_drake.systems import HjbController

ROOT = Path(__file__).resolve().parents[1]
T = 0.008
# Cases per law of the guarantees (the issue asks for >= 10 000 per law);
# the stage alone on arbitrary commands gets fewer (it is the cheap part).
CASES = 10_000
GUARANTEE = settings(
    max_examples=CASES,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
)
ARBITRARY = settings(GUARANTEE, max_examples=3_000)
FEW = settings(GUARANTEE, max_examples=200)
TICKS = 12

velocities = arrays(np.float64, 6, elements=st.floats(-4.0, 4.0))
positive = arrays(np.float64, 6, elements=st.floats(0.05, 4.0))
accelerations = arrays(np.float64, 6, elements=st.floats(0.05, 20.0))
joint_angles = arrays(np.float64, 6, elements=st.floats(-2 * np.pi, 2 * np.pi))
errors = arrays(np.float64, 6, elements=st.floats(-2.0, 2.0))
weights = arrays(np.float64, 6, elements=st.floats(1e-3, 1e6))


def _limits(kinematics, velocity, acceleration, jerk=None):
    return command_limits(
        velocity, acceleration, kinematics.position_limits(), T, jerk=jerk
    )


def _within_bounds(sent, u_prev, limits) -> None:
    u = sent.velocity
    assert np.all(np.isfinite(u))
    assert np.all(np.abs(u) <= plus_rounding(limits.velocity))
    assert np.all(np.abs(u - u_prev) <= plus_rounding(limits.acceleration * T))


def _start_on_the_braking_curve(q, u_prev, limits):
    """`u_prev` clipped to the braking bounds of `q` (a command the stage
    could have sent from there)."""
    a = limits.acceleration
    upper = np.minimum(limits.velocity, brake_speed(limits.upper - q, a, T))
    lower = -np.minimum(limits.velocity, brake_speed(q - limits.lower, a, T))
    return np.clip(u_prev, lower, upper)


def _drive(law, q, u_prev, limits, ticks=TICKS, lag=None):
    """`ticks` ticks of `law(q)` through the stage on a kinematic joint
    (q += T u), checking the bounds at each; returns the last command. With
    a `lag` (in commands), q is a servo's reference, given to the stage as
    the commanded positions, and the stage measures a joint that far
    behind it."""
    u_prev = _start_on_the_braking_curve(q, u_prev, limits)
    for _ in range(ticks):
        if lag is None:
            sent = limit_command(law(q), u_prev, limits, q=q)
        else:
            measured = q - lag * T * u_prev
            sent = limit_command(law(q), u_prev, limits, q=measured, reference=q)
        _within_bounds(sent, u_prev, limits)
        q = q + T * sent.velocity
        assert np.all(q >= limits.lower - 1e-9)
        assert np.all(q <= limits.upper + 1e-9)
        u_prev = sent.velocity
    return u_prev


def test_brake_speed_is_the_sampled_stopping_speed():
    # From u = m a T, decelerating by a T a tick travels a T² m (m + 1) / 2.
    a, m = 1.4, 7
    distance = a * T * T * m * (m + 1) / 2
    assert brake_speed(distance, a, T) == pytest.approx(m * a * T)
    # Between the whole multiples of a T: the stop of the speed returned
    # (never reversing) ends exactly at the distance.
    for d in (1e-5, 3.19e-4, 0.0123, 0.7):
        u, travelled = float(brake_speed(d, a, T)), 0.0
        while u > 0.0:
            travelled += T * u
            u -= a * T
        assert travelled == pytest.approx(d, rel=1e-9)
    # About sqrt(2 a d) for a short period.
    assert brake_speed(0.3, a, 1e-5) == pytest.approx(np.sqrt(2 * a * 0.3), rel=1e-4)
    assert brake_speed(-0.1, a, T) == 0.0


def test_an_unconstrained_command_passes_unchanged(kinematics):
    limits = _limits(kinematics, kinematics.velocity_limits(), 1.4)
    u_prev = np.array([0.1, -0.2, 0.3, 0.0, 0.05, -0.05])
    u = u_prev + 0.004
    sent = limit_command(u, u_prev, limits, q=np.zeros(6))
    assert np.array_equal(sent.velocity, u) and not sent.limited


def test_the_acceleration_limit_keeps_the_direction_of_the_change(kinematics):
    # speedj's a is the leading axis's: the other joints follow in proportion.
    limits = _limits(kinematics, kinematics.velocity_limits(), 1.4)
    u = np.array([1.0, -0.5, 0.25, 0.0, 0.1, 0.0])
    sent = limit_command(u, np.zeros(6), limits, q=np.zeros(6))
    assert sent.limited
    assert sent.velocity[0] == pytest.approx(1.4 * T)
    assert np.allclose(sent.velocity / sent.velocity[0], u / u[0])


@ARBITRARY
@given(
    u=velocities,
    u_prev=velocities,
    q=joint_angles,
    v=positive,
    a=accelerations,
    stop=st.booleans(),
)
def test_the_stage_bounds_velocity_and_acceleration(
    kinematics, u, u_prev, q, v, a, stop
):
    limits = _limits(kinematics, v, a)
    # From any previous command within the velocity limits.
    u_prev = np.clip(u_prev, -v, v)
    q = np.clip(q, *kinematics.position_limits())
    sent = limit_command(u, u_prev, limits, q=q, stop=stop)
    _within_bounds(sent, u_prev, limits)
    assert sent.limited == (not np.array_equal(sent.velocity, u))


near_a_limit = st.tuples(st.integers(0, 5), st.floats(0.0, 0.3), st.booleans())


def _started_near_a_limit(q, limits, near):
    """`q` inside the limits, with joint `near[0]` `near[1]` rad inside its
    upper (`near[2]`) or lower limit."""
    q = np.clip(q, limits.lower, limits.upper)
    joint, distance, upper = near
    q[joint] = (
        limits.upper[joint] - distance if upper else limits.lower[joint] + distance
    )
    return q


@ARBITRARY
@given(
    u=velocities, u_prev=velocities, q=joint_angles, a=accelerations, near=near_a_limit
)
def test_no_joint_passes_its_limit_whatever_is_commanded(
    kinematics, u, u_prev, q, a, near
):
    # The worst case: the same arbitrary command every tick, a joint
    # started near a limit.
    limits = _limits(kinematics, kinematics.velocity_limits(), a)
    q = _started_near_a_limit(q, limits, near)
    _drive(lambda _: u, q, np.clip(u_prev, -4, 4), limits)


@ARBITRARY
@given(
    u=velocities,
    u_prev=velocities,
    q=joint_angles,
    a=accelerations,
    near=near_a_limit,
    lag=st.floats(0.0, 1.0),
)
def test_neither_a_servos_reference_nor_its_lagging_joint_passes_a_limit(
    kinematics, u, u_prev, q, a, near, lag
):
    # A servo tracking the commanded positions r (r += T u) with a lag of up
    # to `lag` commands: the measured joint is behind r, so braking on the
    # measurement alone would let r reach the limit at speed (cut off there
    # by the servo, which the joint then overshoots). With r given as the
    # reference, r stays inside, and with it the joint.
    limits = _limits(kinematics, kinematics.velocity_limits(), a)
    r = _started_near_a_limit(q, limits, near)
    _drive(lambda _: u, r, np.clip(u_prev, -4, 4), limits, lag=lag)


def test_the_protective_stop_ramps_the_arm_to_rest_while_it_is_off_track(
    kinematics,
):
    limits = command_limits(
        kinematics.velocity_limits(),
        1.4,
        kinematics.position_limits(),
        T,
        following_error=0.05,
    )
    u_prev = np.array([1.0, -0.5, 0.2, 0.0, 0.3, 0.0])
    reference = np.array([0.1, -1.5, 1.5, -1.5, -1.5, 0.2])
    # Within the limit (a servo's lag): the command goes through.
    lagging = reference - 0.04 * np.sign(u_prev)
    sent = limit_command(u_prev, u_prev, limits, q=lagging, reference=reference)
    assert not sent.off_track and np.array_equal(sent.velocity, u_prev)
    # A joint held 6 cm off its commanded position (a contact): a ramp to
    # rest at the acceleration limit, whatever the law asks for, reported.
    held = reference.copy()
    held[2] -= 0.06
    u = u_prev
    for _ in range(200):
        sent = limit_command(2.0 * u_prev, u, limits, q=held, reference=reference)
        assert sent.off_track and sent.limited
        _within_bounds(sent, u, limits)
        assert np.all(np.abs(sent.velocity) <= np.abs(u) + 1e-15)
        u = sent.velocity
    assert np.array_equal(u, np.zeros(6))
    # Without a limit, or without a reference, no protective stop.
    plain = _limits(kinematics, kinematics.velocity_limits(), 1.4)
    assert not limit_command(
        u_prev, u_prev, plain, q=held, reference=reference
    ).off_track
    assert not limit_command(u_prev, u_prev, limits, q=held).off_track


@pytest.mark.slow
@GUARANTEE
@given(q=joint_angles, e=errors, Q=weights, R=weights, u_prev=velocities)
def test_the_paper_law_through_the_stage_keeps_every_bound(
    kinematics, q, e, Q, R, u_prev
):
    limits = _limits(kinematics, kinematics.velocity_limits(), DEFAULT_ACCELERATION)
    q = np.clip(q, limits.lower, limits.upper)

    def law(q):
        command = laws.hjb_command(
            kinematics.jacobian(q), e, Q, R, limits.velocity, period=T
        )
        return command.velocity

    _drive(law, q, u_prev, limits, ticks=4)


@pytest.mark.slow
@GUARANTEE
@given(
    q=joint_angles,
    e=errors,
    Q=weights,
    R=weights,
    u_prev=velocities,
    joint=st.integers(0, 5),
    distance=st.floats(0.0, 0.2),
)
def test_hjb_avoid_through_the_stage_keeps_every_bound(
    kinematics, spheres, q, e, Q, R, u_prev, joint, distance
):
    # hjb_avoid alone pushes a joint into its limit margin when the goal
    # pulls (test_guarantees.py); through the stage it never passes it.
    limits = _limits(kinematics, kinematics.velocity_limits(), DEFAULT_ACCELERATION)
    q = np.clip(q, limits.lower, limits.upper)
    q[joint] = limits.upper[joint] - distance

    def law(q):
        command = hjb_avoid_velocity(
            kinematics.jacobian(q),
            e,
            Q,
            R,
            q=q,
            spheres=spheres.at(q),
            obstacles=[],
            position_limits=kinematics.position_limits(),
            config=AvoidanceConfig(),
            period=T,
        )
        return laws.saturate_velocity(command.velocity, limits.velocity)[0]

    _drive(law, q, u_prev, limits, ticks=2)


@pytest.mark.slow
@GUARANTEE
@given(
    q=joint_angles,
    goal=joint_angles,
    e=errors,
    Q=weights,
    R=weights,
    u_prev=velocities,
    joint=st.integers(0, 5),
    distance=st.floats(0.0, 0.2),
)
def test_hjb_reach_through_the_stage_keeps_every_bound(
    kinematics, spheres, q, goal, e, Q, R, u_prev, joint, distance
):
    # hjb_reach's joint goal may lie at or past a limit (the IK gives any
    # angle; the supervisor wraps it into the limits, but an arbitrary goal
    # is the worst case): the stage still stops every joint inside.
    limits = _limits(kinematics, kinematics.velocity_limits(), DEFAULT_ACCELERATION)
    q = np.clip(q, limits.lower, limits.upper)
    q[joint] = limits.upper[joint] - distance
    memory = GoalMemory(q=goal)

    def law(q):
        command = reach_velocity(
            kinematics.jacobian(q),
            e,
            Q,
            R,
            q=q,
            spheres=spheres.at(q),
            obstacles=[],
            joint_weights=np.full(6, 10.0),
            goal=memory,
            pose_weight=0.0,
            proximity_floor=0.3,
            braking_acceleration=DEFAULT_ACCELERATION,
            position_limits=kinematics.position_limits(),
            config=AvoidanceConfig(escape=False),
            period=T,
        )
        return command.velocity(limits.velocity)[0]

    _drive(law, q, u_prev, limits, ticks=2)


@FEW
@given(target=velocities, jerk=arrays(np.float64, 6, elements=st.floats(1.0, 200.0)))
def test_the_jerk_limit_holds_in_free_motion(kinematics, target, jerk):
    # Far from the position limits and within the velocity limits, the
    # acceleration changes by at most j T a tick and the speed settles on
    # the target without overshoot.
    v = kinematics.velocity_limits()
    target = np.clip(target, -0.5 * v, 0.5 * v)
    limits = _limits(kinematics, v, 1.4, jerk=jerk)
    u, a = np.zeros(6), np.zeros(6)
    for _ in range(600):
        sent = limit_command(target, u, limits, q=np.zeros(6), previous_acceleration=a)
        assert np.all(np.abs(sent.acceleration - a) <= plus_rounding(limits.jerk * T))
        assert np.all(np.abs(sent.velocity) <= np.abs(target) + 1e-12)
        u, a = sent.velocity, sent.acceleration
    assert np.allclose(u, target, atol=1e-6)


# ---------------------------------------------------------------------------
# In the loop.


def _stage_scenario(scenarios_file, name, duration, plant="dynamic", **stage):
    scenario = load_scenario(scenarios_file, name)
    scenario.plant.mode = plant
    if duration is not None:
        scenario.duration = duration
    for key, value in stage.items():
        setattr(scenario.command_stage, key, value)
    validate_scenario(scenario)
    return scenario


def _steps(result) -> np.ndarray:
    """|u_k - u_{k-1}| / T of the commands sent (from u = 0 at rest)."""
    u = np.vstack([np.zeros((1, result.u.shape[1])), result.u])
    return np.abs(np.diff(u, axis=0)) / T


def test_the_stage_is_on_with_the_dynamic_plant_only_by_default():
    config = CommandStageConfig()
    assert config.is_on(PlantConfig())
    kinematic = PlantConfig()
    kinematic.mode = "kinematic"
    assert not config.is_on(kinematic)
    config.enabled = True
    assert config.is_on(kinematic)


def test_off_the_stage_leaves_the_command_alone(scenarios_file):
    scenario = kinematic_scenario(scenarios_file, "regulation", 0.3)
    result = run_scenario(scenario)
    assert not result.command_limited.any()
    # The paper's law starts at the velocity limits: a step from rest.
    assert result.peak_velocity_ratio == pytest.approx(1.0)


@pytest.mark.parametrize(
    "config_type", [s.config_type for s in controllers()], ids=lambda t: t.__name__
)
def test_the_stage_is_in_every_controllers_path(
    scenarios_file, kinematics, config_type
):
    # Every controller's command reaches the arm acceleration-limited and
    # says so (command_limited) while the stage holds it back.
    scenario = kinematic_scenario(scenarios_file, "regulation", 0.4)
    scenario.controller = config_type()
    scenario.command_stage.enabled = True
    # (Low enough that any controller moving at all is held back by it.)
    scenario.command_stage.acceleration_limits = [0.05] * 6
    validate_scenario(scenario)
    result = run_scenario(scenario)
    a = np.asarray(scenario.command_stage.acceleration_limits)
    assert np.all(_steps(result) <= plus_rounding(a))
    assert np.all(np.abs(result.u) <= plus_rounding(kinematics.velocity_limits()))
    assert result.command_limited.size == result.u.shape[0]
    assert np.abs(result.u).max() > 0.0, "the controller never moved"
    assert result.command_limited.any()


@pytest.mark.parametrize("name", ["regulation", "tracking_circle"])
def test_on_the_dynamic_plant_the_command_ramps(scenarios_file, name):
    # (The packaged durations: the last second of the circle then holds no
    # natural zero crossing of a joint velocity.)
    result = run_scenario(_stage_scenario(scenarios_file, name, None))
    assert np.all(_steps(result) <= plus_rounding(DEFAULT_ACCELERATION))
    assert result.command_limited[:5].all()
    assert result.converged
    assert result.final_sign_flips == 0


def _ramps_to_rest(u, a, rows) -> None:
    """Over `rows`, the command falls to zero at no more than `a` (a ramp)
    and stays there."""
    u = u[rows]
    steps = np.abs(np.diff(u, axis=0)) / T
    assert np.all(steps <= plus_rounding(a))
    assert np.allclose(u[-1], 0.0)


def test_a_stale_target_ramps_the_arm_to_rest_and_back(scenarios_file):
    scenario = _stage_scenario(scenarios_file, "tracking_circle", 2.5)
    scenario.faults.target_freeze_time = 0.8
    scenario.faults.target_freeze_duration = 0.8
    scenario.faults.target_timeout = 0.1
    hjb = build_diagram(scenario)
    # The stage stops the arm itself: no separate guard stepping to zero.
    assert not hjb.diagram.HasSubsystemNamed("stale_target_guard")
    result = run_scenario(scenario)
    stale = result.target_stale.astype(bool)
    t = result.times
    assert stale[(t > 0.91) & (t < 1.6 - T)].all()
    assert not stale[t > 1.6 + T].any()
    speed = np.abs(result.u).max(axis=1)
    assert speed[np.searchsorted(t, 0.9)] > 0.05  # moving when it goes stale
    # Ramped down (never a step), at rest before the stream resumes ...
    _ramps_to_rest(result.u, DEFAULT_ACCELERATION, stale)
    # ... and ramped back up.
    assert np.all(_steps(result) <= plus_rounding(DEFAULT_ACCELERATION))
    assert speed[-1] > 0.05
    # The arm itself (the servo) follows without a jump either.
    v = result_velocity(result)
    assert np.abs(np.diff(v, axis=0)).max() / T < 3 * DEFAULT_ACCELERATION


def result_velocity(result) -> np.ndarray:
    return np.diff(result.q, axis=0) / T


class _FailingController(HjbController):
    """The paper's law whose command goes non-finite from `fail_at` on (the
    fault path of a law)."""

    def __init__(self, *args, fail_at: float, **kwargs):
        super().__init__(*args, **kwargs)
        self._fail_at = fail_at

    def compute(self, step, memory):
        output = super().compute(step, memory)
        if step.t >= self._fail_at:
            return output._replace(velocity=np.full_like(output.velocity, np.nan))
        return output


def _failing_factory(fail_at):
    def make(context):
        return _FailingController(
            context.kinematics, np.full(6, 1e3), np.ones(6), period=T, fail_at=fail_at
        )

    return make


def test_a_fault_ramps_the_arm_to_rest(scenarios_file):
    scenario = _stage_scenario(scenarios_file, "tracking_circle", 2.0)
    result = run_scenario(scenario, controller_factory=_failing_factory(1.0))
    t = result.times
    fault = result.fault.astype(bool)
    assert fault[t >= 1.0 - 1e-9].all() and not fault[t < 1.0 - 1e-9].any()
    assert np.abs(result.u[np.searchsorted(t, 1.0) - 1]).max() > 0.05
    _ramps_to_rest(result.u, DEFAULT_ACCELERATION, t >= 1.0 - T - 1e-9)
    assert np.abs(result_velocity(result)[-10:]).max() < 1e-2


def test_without_a_stage_a_fault_is_a_step_to_zero(scenarios_file):
    scenario = _stage_scenario(scenarios_file, "tracking_circle", 1.5, enabled=False)
    result = run_scenario(scenario, controller_factory=_failing_factory(1.0))
    k = int(np.searchsorted(result.times, 1.0 - 1e-9))
    assert np.abs(result.u[k - 1]).max() > 0.05 and not result.u[k].any()


class _Interrupt:
    """A monitor raising KeyboardInterrupt at `at` (Ctrl-C, deterministic)."""

    def __init__(self, at):
        self._at = at
        self._done = False

    def __call__(self, root_context):
        from pydrake.systems.framework import EventStatus

        if not self._done and root_context.get_time() >= self._at:
            self._done = True
            raise KeyboardInterrupt
        return EventStatus.Succeeded()


def test_ctrl_c_ramps_the_arm_to_rest(scenarios_file):
    scenario = _stage_scenario(scenarios_file, "tracking_circle", 5.0)
    hjb = build_diagram(scenario)
    run = simulate(
        hjb.diagram,
        hjb.station,
        run_preflight(scenario).q0,
        duration=scenario.duration,
        period=T,
        monitor=_Interrupt(1.0),
        controller=hjb.controller,
    )
    assert run.interrupted_at == pytest.approx(1.0, abs=T)
    assert run.stopped_at is not None and run.stopped_at < 2.5
    logs = StepLogs(hjb.loggers, run.simulator.get_context())
    u, t = logs.computed("velocity_command"), logs.times
    assert np.all(np.diff(t) == pytest.approx(T))
    assert np.abs(u[np.searchsorted(t, 1.0)]).max() > 0.05
    steps = np.abs(np.diff(u, axis=0)) / T
    assert np.all(steps <= plus_rounding(DEFAULT_ACCELERATION))
    assert np.allclose(u[-1], 0.0)
    assert np.abs(logs.at("estimated_state")[-1, 6:]).max() < 1e-2
    # The stage's commanded positions: the measured start plus T times every
    # command sent (none before the first tick).
    controller = hjb.controller
    assert controller.commanded_positions(controller.CreateDefaultContext()) is None
    commanded = controller.commanded_positions(
        controller.GetMyContextFromRoot(run.simulator.get_context())
    )
    q = logs.at("estimated_state")[:, :6]
    assert np.allclose(commanded, q[0] + T * u.sum(axis=0), rtol=0.0, atol=1e-9)
    assert np.abs(commanded - q[-1]).max() < 0.01  # the servo followed


def test_a_ctrl_c_inside_a_compiled_kernel_is_a_ctrl_c():
    # A compiled kernel calls back into Python to box the arrays it returns
    # (numba's _numba_unpickle); a SIGINT landing there comes out of the
    # kernel as a SystemError caused by the KeyboardInterrupt (seen in CI:
    # `hjb-drake run` printed a traceback and exited 1). numba's C helper
    # keeps the function it first calls, so the probe hooks it in a process
    # of its own, before any kernel runs.
    probe = Path(__file__).with_name("kernel_interrupt_probe.py")
    done = subprocess.run(
        [sys.executable, str(probe)],
        check=False,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    cases = json.loads(done.stdout.splitlines()[-1])
    for plant in ("kinematic", "dynamic"):
        case = cases[plant]
        assert case["raised"], case
        assert 0.0 < case["interrupted_at"] < case["duration"], case
        assert case["last_logged"] >= case["interrupted_at"] - T, case
    # The dynamic plant's stage ramped the arm to rest after it, through the
    # same compiled law.
    assert cases["dynamic"]["notes_say_ramped"], cases["dynamic"]
    # An error of the kernel's that no Ctrl-C caused propagates as it is.
    assert cases["not_an_interrupt"] == {"raised": "SystemError", "is_interrupt": False}
    assert not is_interrupt(SystemError("boxing"))
    assert is_interrupt(KeyboardInterrupt())


class _PushingController(HjbController):
    """Drives joint `joint` outward at full speed (the worst a law can do)."""

    carries_memory = False

    def __init__(self, *args, joint: int, **kwargs):
        super().__init__(*args, **kwargs)
        self._joint = joint

    def compute(self, step, memory):
        output = super().compute(step, memory)
        u = np.zeros_like(output.velocity)
        u[self._joint] = self.velocity_limits[self._joint]
        return output._replace(velocity=u)


@pytest.mark.parametrize("plant", ["dynamic", "kinematic"])
def test_the_braking_stops_a_joint_at_its_limit(scenarios_file, kinematics, plant):
    # (The base: the elbow folds the forearm onto the upper arm, a contact
    # in the dynamic plant, before its ±π limit.)
    joint = 0
    upper = kinematics.position_limits()[1][joint]
    scenario = _stage_scenario(
        scenarios_file, "regulation", 3.0, plant=plant, enabled=True
    )
    q0 = np.array([upper - 0.6, -1.57, 1.57, -1.57, -1.57, 0.0])
    scenario.start.joint_positions = q0.tolist()
    scenario.start.pose = None

    def make(context):
        return _PushingController(
            context.kinematics, np.full(6, 1e3), np.ones(6), period=T, joint=joint
        )

    result = run_scenario(scenario, controller_factory=make)
    q = result.q[:, joint]
    # The commanded positions (the servo's reference on the dynamic plant)
    # come to rest by the limit: braking on the lagging measurement alone,
    # they reached it at speed and were cut off 1.5 mrad on.
    commanded = result.q[0, joint] + T * np.cumsum(result.u[:, joint])
    assert commanded.max() <= upper + 1e-12
    # Exactly on the kinematic plant; on the dynamic one the servo tracks
    # the braked reference to within 1e-8 rad (measured: 1e-9).
    assert q.max() <= upper + (0.0 if plant == "kinematic" else 1e-8)
    assert q[-1] > upper - 0.02  # it got there, and stopped
    assert np.all(_steps(result) <= plus_rounding(DEFAULT_ACCELERATION))
    # (On the dynamic plant the servo settles the last micro-radians.)
    assert np.abs(result.u[-1, joint]) < 1e-6


def test_the_protective_stop_brings_an_arm_held_by_a_contact_to_rest():
    # Table I's task t07s4 starts with the wrist inside the forearm's
    # collision geometry: on the dynamic plant the self-contact holds the
    # arm while hjb_reach commands it on (the servo's reference runs away).
    # With a following-error limit the stage ramps the arm to rest once a
    # joint is 5 cm off its commanded position, and holds it there.
    tasks = TaskSet.load(ROOT / "docs" / "results" / "tasks.json").case("regulation")
    index = [task.task_id for task in tasks].index("t07s4")

    def run(limit):
        scenario = episode_scenario(
            "regulation",
            tasks[index],
            index,
            0,
            Protocol(num_trials=1, command_stage=True, plant="dynamic"),
            HjbReachConfig(),
        )
        scenario.duration = 3.0
        scenario.command_stage.following_error_limit = limit
        return run_scenario(scenario)

    pressed = run(None)
    assert not pressed.protective_stop.any()  # no stop configured
    assert pressed.peak_following_error > 1.0  # measured: 3.4 rad
    assert np.abs(pressed.u[-1]).max() > 0.5  # still driving into the contact
    stopped = run(0.05)
    flagged = stopped.protective_stop > 0.5
    assert flagged.any()
    first = int(np.argmax(flagged))
    assert flagged[first:].all()  # held: the arm stays off its reference
    # A ramp at the acceleration limit from there, to rest.
    assert np.all(_steps(stopped) <= plus_rounding(DEFAULT_ACCELERATION))
    speed = np.abs(stopped.u[first - 1 :]).max(axis=1)
    assert np.all(np.diff(speed) <= 1e-12)
    assert np.allclose(stopped.u[-1], 0.0)
    assert stopped.peak_following_error < 0.5  # measured: 0.23 rad
    assert "protective stop" in stopped.summary()


def test_the_predictor_undoes_a_known_latency(scenarios_file):
    # On the kinematic plant, predicting across exactly the injected latency
    # gives the same commands as no latency at all; the arm (and the error
    # logged, the measured one) follows them that much later.
    base = kinematic_scenario(scenarios_file, "regulation", 4.0)
    base.command_stage.enabled = True
    base.command_stage.latency_periods = 0
    delayed = kinematic_scenario(scenarios_file, "regulation", 4.0)
    delayed.command_stage.enabled = True
    delayed.command_stage.latency_periods = 2
    delayed.faults.command_latency_steps = 2
    clean = run_scenario(base)
    late = run_scenario(delayed)
    # (To rounding: the prediction sums the commands in another order.)
    assert np.allclose(late.u, clean.u, rtol=0, atol=1e-9)
    assert np.allclose(late.e[2:], clean.e[:-2], rtol=0, atol=1e-9)
    assert late.converged and late.final_sign_flips == 0
    assert late.convergence_time == pytest.approx(clean.convergence_time + 2 * T)


def test_the_latency_estimate_finds_a_whole_latency():
    rng = np.random.default_rng(3)
    commands = np.cumsum(rng.normal(size=(60, 6)), axis=0) * 0.01
    for latency in range(MAX_PREDICTED_PERIODS - 1):
        mismatch, periods = np.zeros(MAX_PREDICTED_PERIODS), 0
        for k in range(MAX_PREDICTED_PERIODS + latency, commands.shape[0]):
            sent = commands[k - MAX_PREDICTED_PERIODS : k]  # u_{k-8} .. u_{k-1}
            moved = commands[k - 1 - latency]
            periods, mismatch, fractional = update_latency_estimate(
                sent, moved, mismatch, periods
            )
        assert periods == latency
        assert fractional == pytest.approx(latency, abs=0.5)
        assert mismatch[latency] == pytest.approx(0.0, abs=1e-15)


def _run_with_latency(scenarios_file, name, duration, plant, latency):
    """A packaged scenario behind the stage (latency estimated) with
    `latency` periods of injected command latency."""
    scenario = _stage_scenario(
        scenarios_file, name, duration, plant=plant, enabled=True
    )
    scenario.faults.command_latency_steps = latency
    return run_scenario(scenario)


@pytest.mark.parametrize("plant", ["kinematic", "dynamic"])
def test_the_estimated_latency_keeps_the_loop_as_without_latency(scenarios_file, plant):
    # The default (latency estimated): 1 to 3 periods of command latency
    # change neither convergence nor the command's smoothness (no sign
    # flips at the end) nor ANTC by more than 10 % (docs/results/faults.md
    # has the sweep).
    def run(latency):
        return _run_with_latency(scenarios_file, "regulation", 4.0, plant, latency)

    clean = run(0)
    for latency in (1, 2, 3):
        late = run(latency)
        assert late.converged and late.final_sign_flips == 0, latency
        assert late.antc == pytest.approx(clean.antc, rel=0.1), latency


@pytest.mark.parametrize("plant", ["kinematic", "dynamic"])
def test_the_predictor_follows_a_turning_target(scenarios_file, plant):
    # The circle turns: predicting it along its tangent alone left an error
    # growing by one period of the target's motion per period of latency
    # (0.32 mm at none, 1.3 mm at 2 periods, kinematic). With the twist's
    # change predicted too, 2 and 3 periods track as well as none.
    def run(latency):
        result = _run_with_latency(
            scenarios_file, "tracking_circle", 6.0, plant, latency
        )
        steady = result.times >= 3.0
        return result, np.max(np.linalg.norm(result.e[steady, :3], axis=1))

    clean, clean_error = run(0)
    for latency in (2, 3):
        late, error = run(latency)
        assert late.converged, latency
        assert error <= 1.1 * clean_error, (latency, error, clean_error)
        assert late.antc <= 1.1 * clean.antc, latency


def test_a_real_ctrl_c_ramps_the_arm_to_rest_and_keeps_the_run(tmp_path):
    # SIGINT to `hjb-drake run` on the dynamic plant (the stage on): the run
    # goes on until the arm is at rest, then writes what it has.
    out = tmp_path / "out"
    command = [
        str(Path(sys.executable).with_name("hjb-drake")),
        *("run", "tracking_circle", "--duration", "3000"),
        *("--output-dir", str(out)),
    ]
    process = start_interruptible(command)
    # The progress line comes once the run has taken a few seconds.
    read_until_progress(process)
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr
    match = re.search(
        r"interrupted \(Ctrl-C\) at t = ([\d.]+) s .* ramped to rest by "
        r"t = ([\d.]+) s",
        stdout,
    )
    assert match, stdout
    interrupted, stopped = (float(g) for g in match.groups())
    # Within the stopping time from the circle's speeds at 1.4 rad/s², plus
    # the margin the run allows for the commands on their way.
    assert interrupted < stopped < interrupted + 3.14 / DEFAULT_ACCELERATION + 0.2
    assert (out / "tracking_circle.scenario.yaml").exists()


@pytest.mark.parametrize("plant", ["kinematic", "dynamic"])
@pytest.mark.parametrize(
    "case, config_type",
    [
        ("regulation", HjbConfig),
        ("regulation_obstacle", HjbConfig),
        ("tracking_slow", HjbConfig),
        ("tracking_fast", HjbConfig),
        ("regulation_obstacle_moving", HjbAvoidConfig),
    ],
)
def test_benchmark_episodes_through_the_stage_keep_every_bound(
    kinematics, plant, case, config_type
):
    # The first task of each Table I case (and of the moving-obstacle
    # avoidance case, with hjb_avoid), protocol noise and perturbation, the
    # stage on, 3 s: every command within the velocity and acceleration
    # limits, every joint within its position limits.
    tasks = TaskSet.load(ROOT / "docs" / "results" / "tasks.json")
    protocol = Protocol(num_trials=1, command_stage=True)
    task = tasks.case(case)[0]
    scenario = episode_scenario(case, task, 0, 0, protocol, config_type())
    scenario.plant.mode = plant
    scenario.duration = 3.0
    preflight = Preflight(
        q0=np.asarray(scenario.start.joint_positions),
        start_ik=None,
        target_ik=None,
        reachable=True,
    )
    result = run_scenario(scenario, preflight=preflight)
    assert np.all(np.abs(result.u) <= plus_rounding(kinematics.velocity_limits()))
    assert np.all(_steps(result) <= plus_rounding(DEFAULT_ACCELERATION))
    lower, upper = kinematics.position_limits()
    slack = 0.0 if plant == "kinematic" else 1e-8
    assert np.all(result.q >= lower - slack) and np.all(result.q <= upper + slack)
