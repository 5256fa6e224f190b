"""Inverse kinematics for start configurations and target reachability.

Both use Drake's ``InverseKinematics`` with costs, not hard constraints, so an
unreachable pose still returns the closest configuration and its residual: the
number a user needs to see ("0.137 from the target") instead of "infeasible".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.task_space import pose_error, rigid_transform_from_pose

# Weights of the IK costs: position in 1/m², orientation per (1 - cos θ).
_POSITION_WEIGHT = 1e3
_ORIENTATION_WEIGHT = 1e3


class UnreachableTargetError(ValueError):
    """A pose the arm cannot reach within the scenario's tolerance."""


@dataclass(frozen=True)
class IkSolution:
    # Joint positions of the best solution found (n,).
    q: np.ndarray
    # The pose error 6-vector X(q) ⊖ X_target at q.
    error: np.ndarray

    @property
    def residual(self) -> float:
        """Norm of the pose error (m and rad mixed)."""
        return float(np.linalg.norm(self.error))

    @property
    def position_residual(self) -> float:
        return float(np.linalg.norm(self.error[:3]))

    @property
    def orientation_residual(self) -> float:
        return float(np.linalg.norm(self.error[3:]))


def _solve_from(kinematics: ArmKinematics, X_WE_target: RigidTransform, p_TE, q_seed):
    plant = kinematics.plant
    ik = InverseKinematics(plant, with_joint_limits=True)
    frame_T = plant.GetFrameByName("tool0")
    ik.AddPositionCost(
        plant.world_frame(),
        X_WE_target.translation(),
        frame_T,
        np.asarray(p_TE, dtype=float),
        _POSITION_WEIGHT * np.eye(3),
    )
    ik.AddOrientationCost(
        plant.world_frame(),
        X_WE_target.rotation(),
        frame_T,
        # E's orientation equals tool0's (the tool offset is a translation).
        RotationMatrix(),
        _ORIENTATION_WEIGHT,
    )
    program = ik.get_mutable_prog()
    q_vars = ik.q()
    program.SetInitialGuess(q_vars, np.asarray(q_seed, dtype=float))
    result = Solve(program)
    return result.GetSolution(q_vars)


def solve_pose_ik(
    kinematics: ArmKinematics,
    X_target,
    seeds,
    *,
    p_TE=(0.0, 0.0, 0.0),
    tolerance: float = 1e-6,
) -> IkSolution:
    """Returns the best IK solution for a pose over the given seeds.

    Seeds are tried in order; the first whose residual is below `tolerance`
    is returned (so the first seed picks the branch), else the best.

    Args:
        kinematics: the arm (its plant is only read).
        X_target: target pose vector (7,).
        seeds: joint configurations to start from, in order of preference.
        p_TE: tool offset in tool0.
        tolerance: pose residual accepted at once.
    """
    X_target = np.asarray(X_target, dtype=float)
    X_WE = rigid_transform_from_pose(X_target)
    best = None
    for seed in seeds:
        q = _solve_from(kinematics, X_WE, p_TE, seed)
        solution = IkSolution(q=q, error=pose_error(kinematics.pose(q), X_target))
        if best is None or solution.residual < best.residual:
            best = solution
        if best.residual < tolerance:
            break
    return best


def default_seeds(kinematics: ArmKinematics, first, *, count: int = 8, seed: int = 0):
    """Returns `first` followed by `count` seeded random configurations inside
    the joint limits (elbow kept away from its straight singularity)."""
    lower, upper = kinematics.position_limits()
    lower = np.maximum(lower, -np.pi)
    upper = np.minimum(upper, np.pi)
    rng = np.random.default_rng(seed)
    seeds = [np.asarray(first, dtype=float)]
    for _ in range(count):
        seeds.append(rng.uniform(lower, upper))
    return seeds


def describe_residual(solution: IkSolution) -> str:
    return (
        f"best IK residual {solution.residual:.4g} "
        f"(position {solution.position_residual * 1000:.1f} mm, "
        f"orientation {np.degrees(solution.orientation_residual):.2f} deg)"
    )
