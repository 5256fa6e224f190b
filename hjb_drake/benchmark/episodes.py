"""One benchmark episode: a task, a method and a trial, as a scenario run."""

from __future__ import annotations

import copy
import functools
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from hjb_drake.apps.episode.preflight import Preflight
from hjb_drake.apps.episode.run import EpisodeResult, run_scenario
from hjb_drake.apps.episode.scenario import (
    CircularTarget,
    FixedTarget,
    PoseConfig,
    Scenario,
    StartConfig,
)
from hjb_drake.benchmark.tasks import ALL_CASES, RegulationTask, TrackingTask
from hjb_drake.control.registry import spec_for
from hjb_drake.geometry.arm_spheres import ArmSpheres, make_arm_spheres
from hjb_drake.sim.configs import BoxObstacle, CylinderObstacle, SphereObstacle


@dataclass(frozen=True)
class Method:
    """A controller under test: a name (its row on the pages) and its
    scenario `controller` entry (any registered controller's config), whose
    `gain` the calibration scales. `spec` is its registry entry (looked up
    from the config's type when not given); a worker process registers it
    again where it is not registered (a process that did not inherit the
    registry)."""

    name: str
    config: Any
    spec: Any = None

    def __post_init__(self):
        if self.spec is None:
            object.__setattr__(self, "spec", spec_for(self.config))

    def with_gain(self, gain: float) -> Method:
        config = copy.deepcopy(self.config)
        config.gain = float(gain)
        return Method(self.name, config, self.spec)


@dataclass(frozen=True)
class Protocol:
    # Simulated time of a regulation episode (it stops early once settled).
    regulation_duration: float = 10.0
    # A regulation run ends once the RMS error stayed below 1e-3 this long.
    settle_time: float = 0.5
    # Simulated time of a tracking episode.
    tracking_duration: float = 6.0
    # Trials per task, differing by their seed.
    num_trials: int = 10
    # Joint-position measurement noise (rad) and start perturbation (rad).
    measurement_noise_std: float = 1e-4
    start_perturbation_std: float = 0.02
    # Seed of the trials.
    seed: int = 7
    # regulation_obstacle_moving: the sphere crosses the start-goal line at
    # its midpoint at this time, moving horizontally across it at this speed,
    # from a side where it starts at least `crossing_start_clearance` (m)
    # from the arm and does not pass through the robot's base.
    crossing_time: float = 1.5
    crossing_speed: float = 0.2
    crossing_start_clearance: float = 0.02
    # The command stage (hjb_drake.control.command_stage, its defaults) on
    # every method's command alike; off in the paper's protocol.
    command_stage: bool = False
    # The plant: "kinematic" (the paper's protocol) or "dynamic" (the
    # servo-driven MultibodyPlant, on which the stage is on by default).
    plant: str = "kinematic"
    # The command stage's protective stop on every method alike, rad
    # (command_stage.following_error_limit; None: none, the default).
    following_error_limit: float | None = None


def _trial_rng(protocol: Protocol, case: str, task_index: int, trial: int):
    return np.random.default_rng(
        [protocol.seed, ALL_CASES.index(case), task_index, trial]
    )


@functools.cache
def _task_arm_spheres() -> ArmSpheres:
    # The arm spheres the task sampler checks clearances with (one per
    # process).
    return make_arm_spheres()


# Arm spheres whose centres move less than this per radian of any joint
# (m/rad) at the start are the ones no motion can take out of the way: the
# base and the spheres on the shoulder's axis.
_IMMOVABLE_JACOBIAN_NORM = 0.05


def _crossing_is_clear(task, center, velocity, radius, protocol: Protocol) -> bool:
    """Whether a sphere crossing at `velocity` starts at least
    ``protocol.crossing_start_clearance`` from the arm at its start and
    keeps that clearance, over the whole episode, from the arm spheres that
    cannot move out of its way."""
    q = np.asarray(task.start_q)
    start = center - velocity * protocol.crossing_time
    margin = protocol.crossing_start_clearance
    if np.min(_task_arm_spheres().clearances(q, [start], [radius])) < margin:
        return False
    spheres = _task_arm_spheres().at(q)
    immovable = (
        np.linalg.norm(spheres.jacobians, axis=(1, 2)) < _IMMOVABLE_JACOBIAN_NORM
    )
    path = velocity * protocol.regulation_duration
    for p, r_b in zip(spheres.centers[immovable], spheres.radii[immovable]):
        s = np.clip((p - start) @ path / (path @ path), 0.0, 1.0)
        if np.linalg.norm(start + s * path - p) - r_b - radius < margin:
            return False
    return True


def midway_obstacle(case: str, task: RegulationTask, protocol: Protocol):
    """The obstacle of a regulation_obstacle task in `case`: the task's
    midway sphere; the cube or the upright cylinder inscribed in it; or the
    sphere moving across the start-goal line, through the midpoint at
    ``protocol.crossing_time`` (horizontal, perpendicular to the line).

    The moving sphere comes from the side of ``cross(line, z)`` unless that
    side is not clear (``_crossing_is_clear``); then from the other side,
    then from above or below (perpendicular to the line). On the
    benchmark's 125 tasks (seed 2024) the first side is not clear for 9: 8
    would start with the sphere within 2 cm of the arm (6 of them inside
    it) and 1 would drive it through the robot's base; the other side is
    clear for each of them. (Seed 2025 has a task where both horizontal
    sides are not: one starts inside the arm, the other drives through the
    shoulder; it crosses vertically.)"""
    center = np.asarray(task.obstacle_center, dtype=float)
    r = float(task.obstacle_radius)
    if case == "regulation_obstacle_box":
        side = 2.0 * r / np.sqrt(3.0)
        return BoxObstacle(name="midway", center=center.tolist(), size=[side] * 3)
    if case == "regulation_obstacle_cylinder":
        return CylinderObstacle(
            name="midway",
            center=center.tolist(),
            radius=r / np.sqrt(2.0),
            length=r * np.sqrt(2.0),
        )
    if case == "regulation_obstacle_moving":
        line = center - np.asarray(_start_position(task), dtype=float)
        across = np.cross(line, [0.0, 0.0, 1.0])
        norm = np.linalg.norm(across)
        across = np.array([1.0, 0.0, 0.0]) if norm < 1e-9 else across / norm
        # The horizontal sides first, then the vertical ones: the first
        # along which the crossing is clear (else the first, reported by
        # ``crossing_is_clear`` to the caller that asks).
        vertical = np.cross(across, line)
        vertical_norm = np.linalg.norm(vertical)
        sides = [across, -across]
        if vertical_norm > 1e-9:
            sides += [vertical / vertical_norm, -vertical / vertical_norm]
        velocity = protocol.crossing_speed * sides[0]
        for side in sides:
            candidate = protocol.crossing_speed * side
            if _crossing_is_clear(task, center, candidate, r, protocol):
                velocity = candidate
                break
        return SphereObstacle(
            name="crossing",
            center=(center - velocity * protocol.crossing_time).tolist(),
            radius=r,
            velocity=velocity.tolist(),
        )
    return SphereObstacle(name="midway", center=center.tolist(), radius=r)


def _start_position(task: RegulationTask) -> np.ndarray:
    # The midway point is halfway from the start to the target position.
    center = np.asarray(task.obstacle_center, dtype=float)
    return 2.0 * center - np.asarray(task.target_pose[:3], dtype=float)


def episode_scenario(
    case: str, task, task_index: int, trial: int, protocol: Protocol, config
) -> Scenario:
    """The scenario of one episode (the protocol's plant, kinematic unless
    it says; noise and perturbation from the trial's seed; the command stage
    when the protocol says, and by default on the dynamic plant)."""
    rng = _trial_rng(protocol, case, task_index, trial)
    q0 = np.asarray(task.start_q) + rng.normal(0.0, protocol.start_perturbation_std, 6)
    scenario = Scenario(name=f"{case}/{task.task_id}/trial{trial}")
    scenario.plant.mode = protocol.plant
    scenario.plant.measurement_noise_std = protocol.measurement_noise_std
    if protocol.command_stage:
        scenario.command_stage.enabled = True
    scenario.command_stage.following_error_limit = protocol.following_error_limit
    scenario.random_seed = int(rng.integers(2**31 - 1))
    scenario.start = StartConfig(joint_positions=q0.tolist())
    scenario.controller = copy.deepcopy(config)
    if isinstance(task, RegulationTask):
        X = np.asarray(task.target_pose)
        xyzw = [X[4], X[5], X[6], X[3]]
        scenario.target = FixedTarget(
            pose=PoseConfig(position=X[:3].tolist(), quaternion_xyzw=xyzw)
        )
        if task.obstacle_center:
            scenario.obstacles = [midway_obstacle(case, task, protocol)]
        scenario.duration = protocol.regulation_duration
    else:
        w, x, y, z = task.quaternion_wxyz
        scenario.target = CircularTarget(
            center=task.center,
            radius=task.radius,
            angular_speed=task.angular_speed,
            normal=task.normal,
            quaternion_xyzw=[x, y, z, w],
        )
        scenario.duration = protocol.tracking_duration
    return scenario


@dataclass
class EpisodeSummary:
    method: str
    case: str
    task_id: str
    trial: int
    converged: bool
    convergence_time: float
    antc: float
    min_clearance: float
    collided: bool
    end_effector_collided: bool
    peak_velocity_ratio: float
    mean_compute_time: float
    first_compute_time: float
    final_rms_error: float
    # Max position error after 3 s (tracking), m.
    tracking_error: float
    # The command stage's guarantees, checked on the episode (see
    # EpisodeResult; nan in files written before they were recorded).
    peak_acceleration_ratio: float = float("nan")
    position_limit_excess: float = float("nan")
    # How far the arm was from the integral of its commands, rad (a contact
    # holding or pushing the arm on the dynamic plant; nan in older files).
    peak_following_error: float = float("nan")


def summarize(
    method: str, case: str, task, trial: int, result: EpisodeResult
) -> EpisodeSummary:
    steady = result.times >= 3.0
    tracking_error = (
        float(np.max(np.linalg.norm(result.e[steady, :3], axis=1)))
        if case.startswith("tracking") and np.any(steady)
        else float("nan")
    )
    ee = result.end_effector_clearance
    compute = result.compute_time
    return EpisodeSummary(
        method=method,
        case=case,
        task_id=task.task_id,
        trial=trial,
        converged=result.converged,
        convergence_time=result.convergence_time,
        antc=result.antc,
        min_clearance=result.min_clearance,
        collided=result.collided or bool(ee.size and np.min(ee) < 0.0),
        end_effector_collided=bool(ee.size and np.min(ee) < 0.0),
        peak_velocity_ratio=result.peak_velocity_ratio,
        mean_compute_time=float(np.mean(compute[1:]))
        if compute.size > 1
        else float("nan"),
        first_compute_time=float(compute[0]) if compute.size else float("nan"),
        final_rms_error=result.final_rms_error,
        tracking_error=tracking_error,
        peak_acceleration_ratio=result.peak_acceleration_ratio,
        position_limit_excess=result.position_limit_excess,
        peak_following_error=result.peak_following_error,
    )


def run_episode_scenario(
    method: Method,
    case: str,
    task,
    task_index: int,
    trial: int,
    protocol: Protocol,
    *,
    stop_when_settled: float | None = None,
    clearance_series: bool = True,
) -> EpisodeResult:
    """Runs one episode's scenario (its start taken as given: no preflight
    IK) and returns the whole result (`clearance_series`: as
    ``run_scenario``'s)."""
    scenario = episode_scenario(case, task, task_index, trial, protocol, method.config)
    preflight = Preflight(
        q0=np.asarray(scenario.start.joint_positions),
        start_ik=None,
        target_ik=None,
        reachable=True,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return run_scenario(
            scenario,
            preflight=preflight,
            stop_when_settled=stop_when_settled,
            clearance_series=clearance_series,
        )


def run_episode(
    method: Method, case: str, task, task_index: int, trial: int, protocol: Protocol
) -> EpisodeSummary:
    """Runs one episode and summarizes it."""
    result = run_episode_scenario(
        method,
        case,
        task,
        task_index,
        trial,
        protocol,
        stop_when_settled=protocol.settle_time
        if isinstance(task, RegulationTask)
        else None,
        # (The summary keeps the minimum clearance alone.)
        clearance_series=False,
    )
    return summarize(method.name, case, task, trial, result)


__all__ = [
    "EpisodeSummary",
    "Method",
    "Protocol",
    "TrackingTask",
    "episode_scenario",
    "run_episode",
    "run_episode_scenario",
    "summarize",
]
