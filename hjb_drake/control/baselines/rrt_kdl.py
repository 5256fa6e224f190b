"""Baseline "RRT + KDL": Newton-Raphson IK goal, RRT-Connect path, followed.

The paper's Table I row "numerical, local, Newton method" (see
BASELINES.md): the goal configuration from a KDL-style Newton-Raphson IK,
a collision-free joint path from OMPL's RRT-Connect (the ``ompl`` PyPI
package, real OMPL), simplified by OMPL's path simplifier, timed within
velocity and acceleration limits and followed at the control rate.
"""

import contextlib
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from hjb_drake.control.baselines.configs import RrtKdlConfig
from hjb_drake.control.baselines.planning import (
    ClearanceCheck,
    PlannedMotionController,
)
from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.geometry.arm_spheres import ArmSpheres
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.sim.configs import SphereObstacle


@contextlib.contextmanager
def _ompl_log_level(level):
    previous = ou.getLogLevel()
    ou.setLogLevel(level)
    try:
        yield
    finally:
        ou.setLogLevel(previous)


def seed_ompl(seed: int) -> None:
    """Seeds OMPL's global seed generator with ``seed + 1`` (OMPL takes no 0).

    OMPL objects draw their RNG seeds from it when created, so a planner and
    simplifier created after this call sample the same way each time. OMPL
    logs an error when it was seeded before; the reseeding works all the
    same (checked by the tests), so the message is silenced.
    """
    with _ompl_log_level(ou.LOG_NONE):
        ou.RNG.setSeed(int(seed) + 1)


def clearance_floor(
    q, q_start, start_clearance, q_goal, goal_clearance, margin, slope
) -> float:
    """The clearance a state q must keep: ``margin``, lowered near a start or
    goal that is itself closer than the margin to
    ``c_e + slope·‖q - q_e‖`` (so the endpoint is valid, and the path gets no
    deeper than it while leaving or reaching it)."""
    floor = float(margin)
    q = np.asarray(q, dtype=float)
    for q_e, c_e in ((q_start, start_clearance), (q_goal, goal_clearance)):
        if c_e < margin:
            distance = float(np.linalg.norm(q - np.asarray(q_e, dtype=float)))
            floor = min(floor, c_e + slope * distance - 1e-9)
    return floor


def sampling_bounds(
    q_start, q_goal, lower, upper, margin
) -> tuple[np.ndarray, np.ndarray]:
    """The box RRT-Connect samples in: start and goal's bounding box grown by
    ``margin`` rad and clipped to the joint limits."""
    q_start = np.asarray(q_start, dtype=float)
    q_goal = np.asarray(q_goal, dtype=float)
    low = np.maximum(np.minimum(q_start, q_goal) - margin, lower)
    high = np.minimum(np.maximum(q_start, q_goal) + margin, upper)
    return low, high


# The OMPL geometric planners a joint path may be planned with, by name.
# (Not PRM: its roadmap grows in a thread of its own, which calls the
# Python validity check while solve holds the interpreter: a run of it
# here never returned.)
OMPL_PLANNERS = {
    "rrt_connect": og.RRTConnect,
    "bit_star": og.BITstar,
    "lbkpiece": og.LBKPIECE1,
}


class RrtResult(NamedTuple):
    """What ``rrt_connect_path`` found."""

    # The joint waypoints (M, n) from start to goal; None without an exact
    # solution.
    waypoints: np.ndarray | None
    # OMPL's planner status ("Exact solution", "Timeout", ...).
    status: str
    # The search's state validity checks (the simplifier's not counted).
    checks: int


def rrt_connect_path(
    q_start,
    q_goal,
    is_valid: Callable[[np.ndarray], bool],
    lower,
    upper,
    *,
    resolution: float,
    time_limit: float,
    seed: int,
    planner_range: float = 0.0,
    max_checks: int = 0,
    algorithm: str = "rrt_connect",
) -> RrtResult:
    """Plans a joint path with OMPL's RRT-Connect (or another of
    ``OMPL_PLANNERS``, `algorithm`) and simplifies it.

    The state space is OMPL's ``RealVectorStateSpace`` bounded by [lower,
    upper]; OMPL's discrete motion validator checks states every
    ``resolution`` rad along each edge with ``is_valid``. The path is then
    shortcut and smoothed by ``PathSimplifier.simplifyMax`` (which runs until
    it stops improving, so it is deterministic) and kept only if
    ``PathGeometric.check`` still passes (every state and edge valid), else
    the unsimplified path is returned.

    Args:
        q_start, q_goal: (n,) configurations.
        is_valid: q (n,) -> whether the configuration is allowed.
        lower, upper: (n,) sampling bounds.
        resolution: edge checking step, rad.
        time_limit: planning budget, s.
        seed: seeds OMPL (``seed_ompl``) before any OMPL object is made.
        planner_range: RRT-Connect's range, rad; 0 keeps OMPL's default.
        max_checks: planning budget in calls of `is_valid` (the states along
            the edges included); the search stops at whichever budget runs
            out first. Counted, not timed, it plans the same on every
            machine; 0: no such budget.

    Returns:
        An ``RrtResult``: the waypoints (M, n) from q_start to q_goal, or
        None when no exact solution was found; OMPL's status; and how many
        checks the search made.
    """
    q_start = np.asarray(q_start, dtype=float)
    q_goal = np.asarray(q_goal, dtype=float)
    n = q_start.size
    seed_ompl(seed)
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(lower[i]))
        bounds.setHigh(i, float(upper[i]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    checks = [0]

    def check(state) -> bool:
        checks[0] += 1
        return bool(is_valid(np.array([state[i] for i in range(n)])))

    setup.setStateValidityChecker(check)
    information = setup.getSpaceInformation()
    # (OMPL takes it as a fraction of the box's extent, which must be in
    # (0, 1): a box of no extent, start and goal equal with no sampling
    # margin, is checked at half its extent.)
    extent = space.getMaximumExtent()
    information.setStateValidityCheckingResolution(
        min(resolution / extent, 0.5) if extent > 0.0 else 0.5
    )
    start, goal = space.allocState(), space.allocState()
    for i in range(n):
        start[i] = float(q_start[i])
        goal[i] = float(q_goal[i])
    setup.setStartAndGoalStates(start, goal)
    planner = OMPL_PLANNERS[algorithm](information)
    if planner_range > 0.0:
        planner.setRange(planner_range)
    setup.setPlanner(planner)
    termination = ob.timedPlannerTerminationCondition(float(time_limit))
    if max_checks > 0:
        termination = ob.plannerOrTerminationCondition(
            termination,
            ob.PlannerTerminationCondition(lambda: checks[0] >= max_checks),
        )
    with _ompl_log_level(ou.LOG_WARN):
        status = setup.solve(termination)
        search_checks = checks[0]
        if not setup.haveExactSolutionPath():
            return RrtResult(
                None, _status_text(status, search_checks, max_checks), search_checks
            )
        path = setup.getSolutionPath()
        raw = _states(path, n)
        simplifier = og.PathSimplifier(information)
        simplifier.simplifyMax(path)
        simplifier.smoothBSpline(path, 7)
        simplified = _states(path, n)
        valid = path.check()
    return RrtResult(simplified if valid else raw, status.asString(), search_checks)


def _status_text(status, checks: int, max_checks: int) -> str:
    text = status.asString()
    if max_checks > 0 and checks >= max_checks:
        return f"{text}: its {max_checks} validity checks spent"
    return text


def _states(path, n: int) -> np.ndarray:
    return np.array(
        [[path.getState(k)[i] for i in range(n)] for k in range(path.getStateCount())]
    )


class RrtKdlController(PlannedMotionController):
    """RRT + KDL: plan a collision-free joint path before moving, then follow.

    Algorithm (BASELINES.md "RRT + KDL"), at the first tick (planning time
    shows in ``compute_time``):
        1. Goal configuration: Newton-Raphson IK as KDL's
           ``ChainIkSolverPos_NR`` (≤ 100 iterations, Δ = twist error,
           Δq = J⁺Δ with 1/σ = 0 below σ = 1e-5, stop when every |Δ_i| <
           1e-6), seeded from the current q, then from seeded perturbations
           if that fails; wrapped by whole turns into the joint limits.
        2. Path: OMPL RRT-Connect in joint space (sampling box around start
           and goal inside the joint limits). A state is valid when every
           arm sphere (``ArmSpheres``) keeps ``clearance_margin`` from every
           obstacle sphere (lowered near a start or goal that is itself
           closer, see ``clearance_floor``); edges are checked every
           ``edge_resolution`` rad. Then OMPL's ``simplifyMax`` (shortcuts,
           B-spline smoothing), re-checked.
        3. Time law within min(1, gain·velocity_fraction)·v_max and
           gain²·acceleration (``time_parameterize``): duration ∝ 1/gain.
        4. Per tick: u = (q_p(t+T) - q_p(t))/T + k (q_p(t) - q); after the
           path, u = -J⁺ k e to settle on the pose.
    With a nonzero target twist it tracks instead: u = J⁺(Ẋ_r - K e)
    (no obstacle avoidance while tracking). If RRT-Connect finds no path in
    its budget, it follows the straight joint line (status "fallback").

    Redundancy caveat (6 joints, 6-D pose task: no null space): this
    baseline makes room for avoidance by leaving the task space during the
    motion. The pose is imposed only at the goal configuration; on the way
    the planner is free in all 6 joints, so it can swing the whole arm
    around the obstacle. (It cannot help when the goal configuration itself
    touches an obstacle, as in ``regulation_obstacle``: then the path is
    kept no deeper than the goal near it.)

    Ports: those of ``JointVelocityController`` (estimated_state,
    desired_pose, desired_twist, collision_cost; velocity_command,
    pose_error, value = ½eᵀe, hjb_residual = NaN, saturated, fault,
    compute_time).

    Args:
        config: the RrtKdlConfig.
        kinematics: the end-effector kinematics.
        obstacles: sphere obstacles.
        spheres: the arm's collision spheres.
        period: the control period, s (keyword).
    """

    __slots__ = ()

    def validity_checker(self, q_start, q_goal) -> Callable[[np.ndarray], bool]:
        """The state validity the planner uses for a start and goal: inside
        the joint limits and clear of the obstacles by ``clearance_floor``."""
        lower, upper = self.kinematics.position_limits()
        chain = self.sphere_chain
        config = self._config
        if chain.num_obstacles == 0:
            return lambda q: bool(np.all(q >= lower) and np.all(q <= upper))
        start_clearance = chain.min_clearance_at(q_start)
        goal_clearance = chain.min_clearance_at(q_goal)
        clears = ClearanceCheck(chain, q_start)

        def is_valid(q: np.ndarray) -> bool:
            if (q < lower).any() or (q > upper).any():
                return False
            floor = clearance_floor(
                q,
                q_start,
                start_clearance,
                q_goal,
                goal_clearance,
                config.clearance_margin,
                config.endpoint_relaxation_slope,
            )
            return clears(q, floor)

        return is_valid

    def plan_path(self, q_start, q_goal) -> tuple[np.ndarray, str, dict]:
        config = self._config
        lower, upper = self.kinematics.position_limits()
        low, high = sampling_bounds(
            q_start, q_goal, lower, upper, config.sampling_margin
        )
        result = rrt_connect_path(
            q_start,
            q_goal,
            self.validity_checker(q_start, q_goal),
            low,
            high,
            resolution=config.edge_resolution,
            time_limit=config.planning_time,
            seed=config.seed,
            planner_range=config.planner_range,
            max_checks=config.planning_checks,
        )
        details = {"validity_checks": result.checks}
        if result.waypoints is None:
            return (
                np.array([q_start, q_goal]),
                f"fallback: straight line ({result.status})",
                details,
            )
        return result.waypoints, result.status, details


def make_controller(
    config: RrtKdlConfig,
    kinematics: ArmKinematics,
    obstacles: list[SphereObstacle],
    spheres: ArmSpheres,
    period: float = DEFAULT_CONTROL_PERIOD,
) -> RrtKdlController:
    """Returns the RRT + KDL controller (what its registry factory,
    `hjb_drake.control.ours`, calls with the context's fields)."""
    return RrtKdlController(config, kinematics, obstacles, spheres, period=period)
