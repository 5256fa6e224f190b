"""Runs a scenario: preflight, build, simulate, read the logs, score."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.lcm import DrakeLcmInterface
from pydrake.systems.framework import EventStatus

from hjb_drake.apps.episode import metrics
from hjb_drake.apps.episode.diagram import ControllerFactory, HjbDiagram, build_diagram
from hjb_drake.apps.episode.preflight import Preflight, run_preflight
from hjb_drake.apps.episode.scenario import (
    Scenario,
    unhandled_lines,
    validate_scenario,
)
from hjb_drake.apps.episode.targets import is_tracking
from hjb_drake.control.registry import controller_label
from hjb_drake.loading import check_positive
from hjb_drake.sim.logs import StepLogs
from hjb_drake.sim.loop import LOGGED_COLUMNS, random_seed
from hjb_drake.sim.run import simulate
from hjb_drake.task_space import rms


@dataclass
class EpisodeResult:
    """What happened in one simulated episode, one row per control step.

    The logs are sampled at the control instants t_k = k T (T the
    scenario's control_period, s); row k holds the command u_k the
    controller computed at t_k, the error e_k it computed it from, and the
    state q_k it read. N is the number of steps, n the arm's joints (6), O
    the obstacles. Lengths in m, angles in rad, times in s (the summary
    prints clearances in cm). Every per-step series is (N,) or (N, k), also
    when the signal was not in the run (all False, all zero); flags are
    booleans.
    """

    scenario: Scenario
    # Control instants (N,), s.
    times: np.ndarray
    # Joint positions (N, n), rad.
    q: np.ndarray
    # Joint-velocity commands (N, n), rad/s.
    u: np.ndarray
    # Pose errors (N, 6): [m ; rad].
    e: np.ndarray
    # The paper's collision cost C_o (N,), dimensionless (0 without
    # obstacles).
    collision_cost: np.ndarray
    # Whole-arm minimum signed distance to the obstacles (N,), m; inf if none
    # (NaN at the samples not evaluated when run without the series: see
    # run_scenario's clearance_series).
    clearance: np.ndarray
    # End-effector distance to each obstacle surface (N, O), m ((N, 0)
    # without obstacles).
    end_effector_clearance: np.ndarray
    # Target pose (N, 7): [m ; unit quaternion w, x, y, z].
    desired_pose: np.ndarray
    # Controller diagnostics (N,): its value ½eᵀQe + C_o and HJB residual
    # (NaN for a controller without them), and whether the command was
    # scaled to the velocity limits / zeroed for a non-finite input (bool).
    value: np.ndarray
    hjb_residual: np.ndarray
    saturated: np.ndarray
    fault: np.ndarray
    # Wall-clock seconds the controller's law took at each step (N,), s.
    compute_time: np.ndarray
    # Whether the RMS error ended below the threshold and stayed there.
    converged: bool
    # First time from which the RMS error stays below the threshold, s (nan
    # if it never does).
    convergence_time: float
    # This episode's normalized trajectory cost C_i (its ANTC alone; units
    # mixed as the metric is: see hjb_drake.apps.episode.metrics).
    antc: float
    # Minimum of `clearance` over the episode, m.
    min_clearance: float
    # Whether any link was ever inside an obstacle (clearance < 0), a
    # contact present at the start included.
    collided: bool
    # max |u_i| / limit_i over the episode.
    peak_velocity_ratio: float
    # max |Δu_i| / (T a_i) over the episode, from rest, a the command
    # stage's acceleration limits (whether the stage is on or not).
    peak_acceleration_ratio: float
    # How far any joint went outside its position limits, rad (0: never).
    position_limit_excess: float
    # How far the arm ever was from the integral of its commands, rad
    # (metrics.peak_following_error: a contact shows here).
    peak_following_error: float
    # Whether every target pose was reachable (see preflight).
    reachable: bool
    # Sign changes of the command over its last second (0 when settled).
    final_sign_flips: int
    notes: list[str] = field(default_factory=list)
    # Fault signals (N,) bool; row k is about the command of step k (held
    # over [t_k, t_k+1)): the stale-target guard stopped it, it was lost
    # (all False when the scenario injects no such fault).
    target_stale: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    command_dropped: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    # Where the command stage changed the command of step k (N,) bool (all
    # False without a stage).
    command_limited: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    # Where the stage's protective stop (command_stage.
    # following_error_limit) was stopping the arm at step k (N,) bool (all
    # False without one).
    protective_stop: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    # The controller's own word on how it ended (hjb_avoid: free, escaping
    # or stalled), when it has one.
    controller_status: str | None = None
    # Where Ctrl-C stopped the run, s (None: it ran to the end).
    interrupted_at: float | None = None
    # The controller that ran, as the summary names it: its display name
    # and tag (``hjb_reach (!HjbReachConfig)``, from the registry) or a
    # controller_factory's system class.
    controller: str = ""
    # Whether the arm was inside an obstacle after it had left any contact
    # present at the start (`collided` without the scenario's own start
    # contact; an arm that never leaves that contact counts).
    collided_after_start: bool = False

    @property
    def rms_error(self) -> np.ndarray:
        return metrics.rms_error(self.e)

    @property
    def final_rms_error(self) -> float:
        return float(self.rms_error[-1])

    def _clearance_lines(self) -> list[str]:
        """The start's clearance apart from the run's: a start already in
        contact is the scenario's doing; what counts for the controller is
        the clearance once it has left that contact."""
        clearance = self.clearance
        start = float(clearance[0])
        lines = [
            f"clearance at the start (whole arm, exact geometry): {start * 100:.2f} cm"
            + ("  IN COLLISION at the start" if start < 0.0 else "")
        ]
        first, minimum = metrics.after_start_contact(clearance)
        if first is None:
            lines.append("the arm never leaves the start's contact  COLLISION")
            return lines
        left = (
            f" (left the start's contact at t = {self.times[first]:.3f} s)"
            if start < 0.0
            else ""
        )
        lines.append(
            f"minimum clearance after the start (whole arm): {minimum * 100:.2f} cm"
            + left
            + ("  COLLISION" if minimum < 0.0 else "")
        )
        return lines

    def summary(self) -> str:
        """A few lines a person reads after a run."""
        stage = self.scenario.command_stage.is_on(self.scenario.plant)
        lines = [
            f"scenario: {self.scenario.name} ({self.scenario.plant.mode} plant"
            + (", command stage" if stage else "")
            + ")",
            f"controller: {self.controller}",
        ]
        if self.converged:
            lines.append(
                f"converged: yes, RMS error < {self.scenario.convergence_threshold:g} "
                f"from t = {self.convergence_time:.3f} s"
            )
        else:
            lines.append(
                f"converged: no (final RMS error {self.final_rms_error:.3g}, threshold "
                f"{self.scenario.convergence_threshold:g})"
            )
        lines.append(f"ANTC: {self.antc:.4g}")
        lines.append(f"final RMS error: {self.final_rms_error:.3g}")
        if np.isfinite(self.min_clearance):
            lines.extend(self._clearance_lines())
            ee = (
                np.min(self.end_effector_clearance)
                if self.end_effector_clearance.size
                else np.inf
            )
            lines.append(f"minimum clearance (end effector): {ee * 100:.2f} cm")
        else:
            lines.append("minimum clearance: no obstacles")
        lines.append(f"peak |u_i| / limit: {self.peak_velocity_ratio:.2f}")
        if stage and self.command_limited.size:
            lines.append(
                "command stage: changed the command on "
                f"{100 * float(np.mean(self.command_limited)):.0f} % of the steps"
            )
        if self.protective_stop.size and self.protective_stop.any():
            first = int(np.argmax(self.protective_stop > 0.5))
            lines.append(
                "protective stop: an arm joint was off its commanded position by "
                "more than command_stage.following_error_limit from t = "
                f"{self.times[first]:.2f} s (a contact); the arm was brought to rest"
            )
        if self.controller_status:
            lines.append(self.controller_status)
        lines.extend(f"warning: {note}" for note in self.notes)
        return "\n".join(lines)


def run_scenario(
    scenario: Scenario,
    *,
    meshcat: Meshcat | None = None,
    meldis: bool | str | DrakeLcmInterface = False,
    preflight: Preflight | None = None,
    controller_factory: ControllerFactory | None = None,
    stop_when_settled: float | None = None,
    realtime_rate: float | None = None,
    progress: bool = False,
    clearance_series: bool = True,
) -> EpisodeResult:
    """Simulates a scenario and scores it.

    Validates the scenario first, however it was built (raising
    ``ScenarioError`` naming the field, as loading does), then checks
    reachability (raising ``UnreachableTargetError`` unless the scenario
    allows it), then runs Drake's Simulator with no real-time
    pacing for ``scenario.duration`` seconds (`hjb_drake.sim.run.simulate`).
    With a `meshcat`, the run is recorded and published; keep it with
    ``hjb_drake.sim.viz.write_html_replay``. With a `realtime_rate` (for a
    person watching, never in tests or batch runs), the simulator is paced
    at that rate and the `meshcat` shows the run as it happens, not only the
    recording afterwards. With `clearance_series` False (a benchmark that
    keeps only the episode's minimum clearance), the whole arm's clearance
    is evaluated only at the samples that could hold its minimum
    (``HjbDiagram.arm_clearance_minimum``): ``min_clearance`` and
    ``collided`` are the same, and ``clearance`` is NaN at the samples not
    evaluated.

    Args:
        scenario: the episode (validated here).
        meshcat: where to draw and record the run (see `build_diagram`).
        meldis: publish the run to Meldis over LCM (see `build_diagram`).
        preflight: the scenario's preflight, when already run.
        controller_factory: runs a controller no scenario entry names:
            ``controller_factory(context) -> JointVelocityController``, with
            the `hjb_drake.control.registry.ControllerContext` the
            scenario's own controller would get (kinematics, obstacles,
            collision cost, spheres, ``period`` = the scenario's
            control_period, which the controller must run at: ValueError
            otherwise). The scenario's ``controller`` entry is then unused,
            and the result names the system's class. To run it from
            scenario files, the CLI and the benchmarks, register it instead
            (`hjb_drake.controllers`).
        stop_when_settled: end the run once the RMS error stayed below the
            convergence threshold this long, s.
        realtime_rate: pace the simulator at this rate (see above).
        progress: print a progress line while it runs.
        clearance_series: evaluate the whole arm's clearance at every
            sample (False: only where its minimum can be; see above).

    Returns:
        The EpisodeResult (its ``controller`` names what ran; its notes
        warn of obstacles or a moving target the controller does not
        handle).
    """
    # (The scenario may have been changed in Python since it was loaded.)
    validate_scenario(scenario)
    if stop_when_settled is not None:
        check_positive(stop_when_settled, "stop_when_settled")
    if preflight is None:
        preflight = run_preflight(scenario)
    hjb = build_diagram(
        scenario, meshcat=meshcat, meldis=meldis, controller_factory=controller_factory
    )
    run = simulate(
        hjb.diagram,
        hjb.station,
        preflight.q0,
        duration=scenario.duration,
        period=scenario.control_period,
        random_seed=random_seed(scenario.plant, scenario.faults, scenario.random_seed),
        monitor=(
            None
            if stop_when_settled is None
            else _settled_monitor(hjb, scenario, stop_when_settled)
        ),
        realtime_rate=realtime_rate,
        meshcat=meshcat,
        progress=progress,
        controller=hjb.controller,
    )
    result = _collect(
        hjb, run.simulator.get_context(), scenario, preflight, clearance_series
    )
    if controller_factory is None:
        result.controller = controller_label(scenario.controller)
        result.notes.extend(unhandled_lines(scenario))
    else:
        result.controller = f"{type(hjb.controller).__name__} (from controller_factory)"
    if run.interrupted_at is not None:
        result.interrupted_at = run.interrupted_at
        result.notes.append(
            f"interrupted (Ctrl-C) at t = {run.interrupted_at:.2f} s of "
            f"{scenario.duration:g} s: the results are of the part simulated"
            + (
                f" (the arm ramped to rest by t = {run.stopped_at:.2f} s)"
                if run.stopped_at is not None
                else ""
            )
        )
    return result


def _settled_monitor(hjb: HjbDiagram, scenario: Scenario, settle_time: float):
    """A Simulator monitor ending the run once the controller's RMS pose
    error has stayed below the convergence threshold for `settle_time`.

    It runs after every simulator step (every millisecond on the dynamic
    plant), so it sums the error in Python floats (``task_space.rms``: the
    same number as ``metrics.rms_error``) and returns prebuilt statuses."""
    port = hjb.controller.GetOutputPort("pose_error")
    threshold = scenario.convergence_threshold
    period = hjb.controller.period
    succeeded = EventStatus.Succeeded()
    settled = EventStatus.ReachedTermination(hjb.controller, "settled")
    below_since = None

    def monitor(root_context):
        nonlocal below_since
        t = root_context.get_time()
        if t < period:
            below_since = None
            return succeeded
        context = hjb.controller.GetMyContextFromRoot(root_context)
        if rms(port.Eval(context)) >= threshold:
            below_since = None
        elif below_since is None:
            below_since = t
        elif t - below_since >= settle_time:
            return settled
        return succeeded

    return monitor


def _collect(
    hjb: HjbDiagram,
    context,
    scenario: Scenario,
    preflight: Preflight,
    clearance_series: bool = True,
) -> EpisodeResult:
    period = scenario.control_period
    logs = StepLogs(hjb.loggers, context, LOGGED_COLUMNS)
    times = logs.times
    n = hjb.kinematics.num_positions
    u = logs.computed("velocity_command")
    e = logs.computed("pose_error")
    q = logs.at("estimated_state")[:, :n]
    if clearance_series:
        clearance, ee_clearance = hjb.clearances(times, q)
        min_clearance = float(np.min(clearance)) if clearance.size else math.inf
    else:
        min_clearance, clearance = hjb.arm_clearance_minimum(times, q)
        if clearance.size and clearance[0] < 0.0:
            # (A start in contact: whether the arm touches again after
            # leaving it needs every sample, not only those that could
            # hold the minimum.)
            clearance = hjb.clearances(times, q)[0]
        ee_clearance = (
            hjb.observer.end_effector_clearances(times, q)
            if hjb.observer.num_obstacles
            else np.zeros((times.size, 0))
        )
    collision_cost = (
        logs.at("collision_cost")[:, 0]
        if "collision_cost" in logs
        else np.zeros(logs.num_steps)
    )

    threshold = scenario.convergence_threshold
    index = metrics.convergence_index(e, threshold)
    converged = index is not None
    tracking = is_tracking(scenario.target)
    num_cost_steps = None if (tracking or not converged) else max(index, 1)
    limits = hjb.kinematics.velocity_limits()
    tail = min(logs.num_steps, round(1.0 / period))
    return EpisodeResult(
        scenario=scenario,
        times=times,
        q=q,
        u=u,
        e=e,
        collision_cost=collision_cost,
        clearance=clearance,
        end_effector_clearance=ee_clearance,
        desired_pose=logs.at("desired_pose"),
        value=logs.computed("value")[:, 0],
        hjb_residual=logs.computed("hjb_residual")[:, 0],
        saturated=logs.computed("saturated")[:, 0] > 0.5,
        fault=logs.computed("fault")[:, 0] > 0.5,
        compute_time=logs.computed("compute_time")[:, 0],
        converged=converged,
        convergence_time=float(times[index]) if converged else float("nan"),
        antc=metrics.trajectory_cost(e, u, period, num_cost_steps),
        min_clearance=min_clearance,
        collided=min_clearance < 0.0,
        collided_after_start=_collided_after_start(clearance),
        peak_velocity_ratio=metrics.peak_velocity_ratio(u, limits),
        peak_acceleration_ratio=metrics.peak_acceleration_ratio(
            u, period, scenario.command_stage.acceleration_limits
        ),
        position_limit_excess=metrics.position_limit_excess(
            q, *hjb.kinematics.position_limits()
        ),
        peak_following_error=metrics.peak_following_error(q, u, period),
        reachable=preflight.reachable,
        final_sign_flips=metrics.sign_flips(u, tail_steps=tail),
        notes=list(preflight.messages),
        target_stale=_flags(logs, "target_stale"),
        command_dropped=_flags(logs, "command_dropped"),
        command_limited=_flags(logs, "command_limited"),
        protective_stop=_flags(logs, "protective_stop"),
        controller_status=hjb.controller.status_text(
            hjb.controller.GetMyContextFromRoot(context)
        ),
    )


def _flags(logs: StepLogs, signal: str) -> np.ndarray:
    """A logged 0/1 signal as (N,) booleans (all False when not logged)."""
    values = logs.computed_or_empty(signal)
    if not values.size:
        return np.zeros(logs.num_steps, dtype=bool)
    return values > 0.5


def _collided_after_start(clearance: np.ndarray) -> bool:
    first, minimum = metrics.after_start_contact(clearance)
    return first is None or minimum < 0.0
