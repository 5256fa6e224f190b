"""Checks a scenario can run before simulating it: solves the start
configuration and checks that every target pose is reachable."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from hjb_drake.diagram import make_target_source
from hjb_drake.ik import (
    IkSolution,
    UnreachableTargetError,
    default_seeds,
    describe_residual,
    solve_pose_ik,
)
from hjb_drake.kinematics import ArmKinematics
from hjb_drake.scenario import FixedTarget, Scenario, pose_vector
from hjb_drake.station import make_kinematics_plant

# Points of a circular target checked for reachability.
CIRCLE_SAMPLES = 16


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


def target_samples(scenario: Scenario) -> np.ndarray:
    """Returns the target poses to check (1 for a fixed target, several
    around a circle), as rows of 7-vectors."""
    source = make_target_source(scenario.target)
    if isinstance(scenario.target, FixedTarget):
        return source.pose.reshape(1, 7)
    omega = scenario.target.angular_speed
    period = 2.0 * np.pi / abs(omega) if omega != 0.0 else 0.0
    times = np.linspace(0.0, period, CIRCLE_SAMPLES, endpoint=False)
    return np.array([source.pose(t) for t in times])


def run_preflight(
    scenario: Scenario, kinematics: ArmKinematics | None = None
) -> Preflight:
    """Solves the start and checks reachability.

    Raises:
        UnreachableTargetError: when the start pose, or (unless the scenario
            sets ``allow_unreachable_target``) a target pose, is farther than
            ``reachability_tolerance`` from anything the arm can reach.
    """
    if kinematics is None:
        kinematics = ArmKinematics(make_kinematics_plant(), p_TE=scenario.tool_offset)
    tolerance = scenario.reachability_tolerance
    seed = scenario.random_seed
    start_ik = None
    if scenario.start.joint_positions is not None:
        q0 = np.asarray(scenario.start.joint_positions, dtype=float)
        lower, upper = kinematics.position_limits()
        if np.any(q0 < lower) or np.any(q0 > upper):
            raise UnreachableTargetError(
                f"{scenario.name}: start.joint_positions {q0.tolist()} are outside "
                "the joint limits"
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
                f"{scenario.name}: start pose {X_start.tolist()} is not reachable: "
                f"{describe_residual(start_ik)} > tolerance {tolerance:g}"
            )
        q0 = start_ik.q

    worst = None
    previous = q0
    for X_r in target_samples(scenario):
        solution = solve_pose_ik(
            kinematics,
            X_r,
            [previous, *default_seeds(kinematics, q0, seed=seed)],
            p_TE=scenario.tool_offset,
            tolerance=tolerance * 1e-2,
        )
        if solution.residual <= tolerance:
            previous = solution.q
        if worst is None or solution.residual > worst.residual:
            worst = solution
    reachable = worst.residual <= tolerance
    messages = []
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
    )
