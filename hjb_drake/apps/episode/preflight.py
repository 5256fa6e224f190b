"""Checks a scenario can run before simulating it: solves the start
configuration, checks it is inside the joint limits, clear of the obstacles
and not singular, and checks that every target pose is reachable and its IK
configuration clear of the obstacles.

What is refused (an exception, before anything is simulated) and what only
warns:

- start outside the joint limits: ``StartConfigurationError``, always;
- start in collision (the end effector, or any sphere of the arm's
  collision-sphere cover, inside a static obstacle): ``StartConfigurationError``
  unless ``allow_start_in_collision``, then a note (the scenario says it
  knows: no Python warning; the run's summary prints it). The depth is the
  sphere cover's, which the controllers use; the summary's start clearance
  is SceneGraph's exact geometry, so the two differ by a fraction of a
  millimetre;
- start at a singularity (σ_min(J_WE) < ``singularity_threshold``): a warning
  only. The controllers are guarded there (no 0/0 where ‖Jᵀe‖ → 0, a damped
  J⁺ for the feed-forward), and Jᵀe generally moves the arm out of it; a
  refusal would block scenarios that test exactly that;
- a target pose out of reach: ``UnreachableTargetError`` unless
  ``allow_unreachable_target``;
- a target whose IK configuration puts the end effector or the arm inside a
  static obstacle: ``TargetInCollisionError`` unless
  ``allow_target_in_collision``, then a note, as for the start. (IK picks one configuration; another branch
  might be clear. Moving obstacles are not checked: where they are when the
  arm arrives is not known here.)

All three exception types are ValueErrors; ``hjb-drake run`` turns each
into a one-line message and exit code 2."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from hjb_drake.apps.episode.scenario import Scenario, pose_vector
from hjb_drake.apps.episode.targets import target_path
from hjb_drake.geometry.arm_spheres import ArmSpheres, make_arm_spheres
from hjb_drake.geometry.obstacles import is_moving, law_obstacle
from hjb_drake.geometry.shapes import signed_distance_to_obstacle
from hjb_drake.model.arm import make_kinematics_plant
from hjb_drake.model.ik import (
    IkSolution,
    UnreachableTargetError,
    default_seeds,
    describe_residual,
    solve_pose_ik,
)
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.task_space import pose_text

# Points of a moving target checked for reachability (a circle's or an
# ellipse's turn; a trajectory adds its waypoints).
CIRCLE_SAMPLES = 16


class PreflightError(ValueError):
    """A scenario preflight refuses to simulate (see the module docstring)."""


class StartConfigurationError(PreflightError):
    """A start configuration outside the joint limits or in collision."""


class TargetInCollisionError(PreflightError):
    """A target pose whose IK configuration is inside an obstacle."""


@dataclass(frozen=True)
class Penetration:
    """The deepest point of the arm inside a static obstacle at one q."""

    # What is inside: "end effector" or the body of an arm sphere.
    part: str
    # The obstacle's name.
    obstacle: str
    # Signed clearance, m (< 0).
    clearance: float

    def describe(self) -> str:
        cover = "" if self.part == "end effector" else " (its collision-sphere cover)"
        return (
            f"the {self.part}{cover} is {-self.clearance * 1e3:.1f} mm inside "
            f"obstacle {self.obstacle!r}"
        )


def deepest_penetration(
    q, kinematics: ArmKinematics, spheres: ArmSpheres, obstacles
) -> Penetration | None:
    """Returns the deepest penetration of the end effector (the controlled
    point) or the arm's collision spheres into a static obstacle at q, or
    None when all are clear (clearance >= 0). Moving obstacles are skipped."""
    static = [o for o in obstacles if not is_moving(o)]
    if not static:
        return None
    p_WE = kinematics.pose(q)[:3]
    at = spheres.at(q)
    bodies = spheres.body_names()
    worst = None
    for obstacle in static:
        law = law_obstacle(obstacle)
        d_ee = float(signed_distance_to_obstacle(p_WE, law)[0][0])
        d_arm = signed_distance_to_obstacle(at.centers, law)[0] - at.radii
        i = int(np.argmin(d_arm))
        for part, clearance in (("end effector", d_ee), (bodies[i], float(d_arm[i]))):
            if clearance < 0.0 and (worst is None or clearance < worst.clearance):
                worst = Penetration(part, obstacle.name, clearance)
    return worst


def smallest_singular_value(J) -> float:
    """σ_min of a Jacobian."""
    return float(np.linalg.svd(np.asarray(J, dtype=float), compute_uv=False)[-1])


@dataclass
class Preflight:
    # Start joint positions (n,).
    q0: np.ndarray
    # The start IK solution, when the start was given as a pose.
    start_ik: IkSolution | None
    # The worst IK solution over the target's sampled poses.
    target_ik: IkSolution
    # Whether every sampled target pose is within the scenario's tolerance.
    reachable: bool
    messages: list[str] = field(default_factory=list)
    # σ_min(J_WE) at the start.
    start_singular_value: float = float("nan")


def _sample_times(scenario: Scenario) -> np.ndarray:
    return target_path(scenario.target).check_times(scenario.duration, CIRCLE_SAMPLES)


def target_samples(scenario: Scenario) -> np.ndarray:
    """Returns the target poses to check (1 for a fixed target, several
    around a circle or an ellipse, the waypoints and points between them
    for a trajectory), as rows of 7-vectors."""
    path = target_path(scenario.target)
    return np.array([path.pose(t) for t in _sample_times(scenario)]).reshape(-1, 7)


def target_twists(scenario: Scenario) -> np.ndarray:
    """The target's twists [v ; ω] at the `target_samples` (rows of 6)."""
    path = target_path(scenario.target)
    return np.array([path.twist(t) for t in _sample_times(scenario)]).reshape(-1, 6)


def _refuse_or_note(error_type, message, allowed, flag, messages) -> None:
    """Refuses what the scenario does not allow; notes what it allows (the
    scenario said it knows, so no Python warning: the summary prints it)."""
    if not allowed:
        raise error_type(f"{message} (set {flag}: true to run it anyway)")
    messages.append(f"{message} ({flag})")


def run_preflight(
    scenario: Scenario,
    kinematics: ArmKinematics | None = None,
    spheres: ArmSpheres | None = None,
) -> Preflight:
    """Solves the start and checks it and the target (see the module
    docstring for what is refused and what warns).

    Args:
        scenario: a validated scenario.
        kinematics: the end-effector kinematics (built when None).
        spheres: the arm's collision spheres (built when None and the
            scenario has obstacles).

    Raises:
        StartConfigurationError: the start is outside the joint limits, or
            in collision (unless ``allow_start_in_collision``).
        UnreachableTargetError: when the start pose, or (unless the scenario
            sets ``allow_unreachable_target``) a target pose, is farther than
            ``reachability_tolerance`` from anything the arm can reach.
        TargetInCollisionError: a target's IK configuration is in collision
            (unless ``allow_target_in_collision``).
    """
    if kinematics is None:
        kinematics = ArmKinematics(make_kinematics_plant(), p_TE=scenario.tool_offset)
    if spheres is None and scenario.obstacles:
        spheres = make_arm_spheres()
    messages = []
    tolerance = scenario.reachability_tolerance
    seed = scenario.random_seed
    start_ik = None
    if scenario.start.joint_positions is not None:
        q0 = np.asarray(scenario.start.joint_positions, dtype=float)
        lower, upper = kinematics.position_limits()
        if np.any(q0 < lower) or np.any(q0 > upper):
            outside = [
                f"joint {i + 1}: {q0[i]:.4g} not in [{lower[i]:.4g}, {upper[i]:.4g}]"
                for i in range(q0.size)
                if not lower[i] <= q0[i] <= upper[i]
            ]
            raise StartConfigurationError(
                f"{scenario.name}: start.joint_positions are outside the joint "
                f"limits ({'; '.join(outside)}; rad)"
            )
    else:
        X_start = pose_vector(scenario.start.pose, "start.pose")
        start_ik = solve_pose_ik(
            kinematics,
            X_start,
            default_seeds(kinematics, scenario.start.ik_seed, seed=seed),
            p_TE=scenario.tool_offset,
            tolerance=tolerance * 1e-2,
        )
        if start_ik.residual > tolerance:
            raise UnreachableTargetError(
                f"{scenario.name}: start pose {pose_text(X_start)} is not reachable: "
                f"{describe_residual(start_ik)} > tolerance {tolerance:g}"
            )
        q0 = start_ik.q

    if spheres is not None:
        penetration = deepest_penetration(q0, kinematics, spheres, scenario.obstacles)
        if penetration is not None:
            _refuse_or_note(
                StartConfigurationError,
                f"{scenario.name}: the start configuration is in collision: "
                f"{penetration.describe()}",
                scenario.allow_start_in_collision,
                "allow_start_in_collision",
                messages,
            )
    sigma = smallest_singular_value(kinematics.jacobian(q0))
    if sigma < scenario.singularity_threshold:
        message = (
            f"{scenario.name}: the start configuration is near a singularity: "
            f"smallest singular value of J {sigma:.3g} < singularity_threshold "
            f"{scenario.singularity_threshold:g}"
        )
        warnings.warn(message, stacklevel=2)
        messages.append(message)

    worst = None
    in_collision = None
    previous = q0
    # The joint speed following the target takes, as a fraction of the
    # limits (the largest over the samples), and where.
    following = 0.0
    limits = kinematics.velocity_limits()
    for X_r, twist in zip(target_samples(scenario), target_twists(scenario)):
        solution = solve_pose_ik(
            kinematics,
            X_r,
            [previous, *default_seeds(kinematics, q0, seed=seed)],
            p_TE=scenario.tool_offset,
            tolerance=tolerance * 1e-2,
        )
        if solution.residual <= tolerance:
            previous = solution.q
            if np.any(twist):
                J = kinematics.jacobian(solution.q)
                q_dot = np.linalg.lstsq(J, twist, rcond=None)[0]
                following = max(following, float(np.max(np.abs(q_dot) / limits)))
            if spheres is not None and in_collision is None:
                penetration = deepest_penetration(
                    solution.q, kinematics, spheres, scenario.obstacles
                )
                if penetration is not None:
                    in_collision = (X_r, penetration)
        if worst is None or solution.residual > worst.residual:
            worst = solution
    reachable = worst.residual <= tolerance
    if in_collision is not None:
        X_r, penetration = in_collision
        _refuse_or_note(
            TargetInCollisionError,
            f"{scenario.name}: at the target pose {pose_text(X_r)} "
            f"(its IK configuration) {penetration.describe()}",
            scenario.allow_target_in_collision,
            "allow_target_in_collision",
            messages,
        )
    if following > 1.0:
        message = (
            f"{scenario.name}: the target moves faster than the arm can follow: "
            f"following it takes {following:.1f}x the joint-velocity limits "
            "(the arm will lag behind it)"
        )
        warnings.warn(message, stacklevel=2)
        messages.append(message)
    if not reachable:
        message = (
            f"{scenario.name}: target is not reachable: {describe_residual(worst)} "
            f"> tolerance {tolerance:g}"
        )
        if not scenario.allow_unreachable_target:
            raise UnreachableTargetError(
                message + " (set allow_unreachable_target: true to run it anyway)"
            )
        warnings.warn(message, stacklevel=2)
        messages.append(message)
    return Preflight(
        q0=q0,
        start_ik=start_ik,
        target_ik=worst,
        reachable=reachable,
        messages=messages,
        start_singular_value=sigma,
    )
