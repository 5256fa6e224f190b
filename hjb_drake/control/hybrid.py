"""The hybrid reach supervisor's pure parts: a global joint-space planner
for when ``hjb_reach`` cannot make progress, and the moving joint goal it
hands the law.

MoveIt 2's Hybrid Planning in closed form: the law (``control.reach``) runs
every tick; when it stalls at a static obstacle (a local minimum of its
potential) the supervisor asks OMPL's RRT-Connect (simplified, as the RRT +
KDL baseline does: ``baselines.rrt_kdl.rrt_connect_path``) for a joint path
from the arm to the law's joint goal, times it within the command limits
(``control.timed_path``) and, once the planner's latency has passed, feeds
it to the law as its joint goal q*(t) with the feed-forward q̇*(t): the law
tracks a goal that leads it round the obstacle, its obstacle cost and
braking still on. It replans when a moving obstacle comes into the
remaining path, or the law stalls again; when the planner finds nothing it
leaves the law alone (the branch switch of hjb_reach), and says so.

The planner's validity check (``ValidityCheck``) takes every obstacle kind
the law takes (spheres, boxes, cylinders, moving ones at the planning time)
through the same signed distances (the law's compiled ones,
``avoid.cost_kernel.min_clearance``), on the same arm spheres, plus
the arm's own non-adjacent links (``ArmSpheres.self_pairs``).

Reproducible: the planner is seeded, its budget counted in validity checks
(not seconds), and its latency a configured bound (``latency``): the plan
takes effect that long after the call, whatever the call's wall time (which
is recorded).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hjb_drake.control.avoid.cost_kernel import min_clearance, min_pair_gap
from hjb_drake.control.timed_path import TimedPath, densify_path, time_parameterize
from hjb_drake.loading import ScenarioError, check_range

# OMPL's planners by name (``baselines.rrt_kdl.OMPL_PLANNERS``; a tuple
# here so that this module does not import OMPL until it plans).
PLANNERS = ("rrt_connect", "bit_star", "lbkpiece")


@dataclass
class GlobalPlannerConfig:
    """The hybrid's global planner (``HjbReachConfig.planner``)."""

    # OMPL planner: "rrt_connect", "bit_star" or "lbkpiece" (then OMPL's
    # simplifier).
    algorithm: str = "rrt_connect"
    # Modelled latency, s: a plan takes effect this long after the call (the
    # law commands meanwhile). A bound, so that runs are reproducible.
    # Range: [0, 60] s.
    latency: float = 0.2
    # The planning budget in state-validity checks (counted: the same plan
    # on every machine). Range: [1, 1e7].
    max_checks: int = 20000
    # A wall-clock cap on a call, s (a call that hits it is not
    # reproducible; its status says "Approximate solution" alone).
    # Range: (0, 600] s.
    time_limit: float = 20.0
    # Clearance every planned state keeps from the obstacles, m (lowered near
    # a start closer than that, as RRT + KDL does). Range: (0, 1] m.
    clearance_margin: float = 0.05
    # Clearance between non-adjacent links of the arm's sphere cover, m
    # (None: the arm's own body is not checked). Range: [0, 1] m.
    self_margin: float | None = 0.0
    # Edges are checked every this many rad. Range: [1e-4, 1] rad.
    edge_resolution: float = 0.03
    # RRT-Connect samples in the start-goal box grown by this, rad.
    # Range: [0, 4π] rad.
    sampling_margin: float = 3.0
    # Every arm sphere a joint moves keeps its centre above this height, m
    # (the floor the arm stands on; None: no floor). Range: [-10, 10] m.
    floor_height: float | None = 0.0
    # The path is timed within these fractions of the velocity limits and
    # this acceleration, rad/s² (the command stage's when lower).
    # Range: the fraction (0, 1], the acceleration (0, 100] rad/s².
    velocity_fraction: float = 0.8
    acceleration: float = 3.0
    # Once a path was found, the law's obstacle cost reaches only this far,
    # m (the path keeps clearance_margin; the law's own influence distance
    # would hold it off the path and off a goal near an obstacle); None:
    # the law's own. Range: (0, 1] m.
    path_influence_distance: float | None = 0.05
    # Calls per episode at most. Range: [1, 100].
    max_calls: int = 4
    # While a path leads, the law's stall logic is off (a goal moving ahead
    # keeps P from falling, which it reads as a stall); the path is replanned
    # when the arm lags its goal by more than lag_limit (rad, joint-space
    # distance) for stall_grace s. Range: lag_limit (0, 4π] rad,
    # stall_grace [0, 60] s.
    lag_limit: float = 0.4
    stall_grace: float = 0.5
    # With moving obstacles, the rest of the path is checked against their
    # positions this often, s (0: never), over this horizon, s.
    # Range: the period [0, 60] s, the horizon (0, 60] s.
    recheck_period: float = 0.1
    recheck_horizon: float = 1.0
    # OMPL's seed. Range: [0, 2³¹ − 2].
    seed: int = 0


def validate_planner(config: GlobalPlannerConfig | None, field: str) -> None:
    """Raises ScenarioError naming the first invalid field of a planner
    (each range stated above its field)."""
    if config is None:
        return
    if config.algorithm not in PLANNERS:
        raise ScenarioError(
            f"{field}.algorithm: unknown planner {config.algorithm!r} "
            f"(known: {', '.join(PLANNERS)})"
        )
    turn = 4.0 * math.pi
    ranges = {
        # name: (lo, hi, lo_open, unit)
        "latency": (0.0, 60.0, False, "s"),
        "time_limit": (0.0, 600.0, True, "s"),
        "clearance_margin": (0.0, 1.0, True, "m"),
        "edge_resolution": (1e-4, 1.0, False, "rad"),
        "sampling_margin": (0.0, turn, False, "rad"),
        "velocity_fraction": (0.0, 1.0, True, ""),
        "acceleration": (0.0, 100.0, True, "rad/s²"),
        "lag_limit": (0.0, turn, True, "rad"),
        "stall_grace": (0.0, 60.0, False, "s"),
        "recheck_period": (0.0, 60.0, False, "s"),
        "recheck_horizon": (0.0, 60.0, True, "s"),
    }
    for name, (lo, hi, lo_open, unit) in ranges.items():
        check_range(
            getattr(config, name), lo, hi, f"{field}.{name}", lo_open=lo_open, unit=unit
        )
    optional = {
        "self_margin": (0.0, 1.0, False, "m"),
        "floor_height": (-10.0, 10.0, False, "m"),
        "path_influence_distance": (0.0, 1.0, True, "m"),
    }
    for name, (lo, hi, lo_open, unit) in optional.items():
        if getattr(config, name) is not None:
            check_range(
                getattr(config, name),
                lo,
                hi,
                f"{field}.{name}",
                lo_open=lo_open,
                unit=unit,
            )
    check_range(config.max_checks, 1, 10**7, f"{field}.max_checks", integer=True)
    check_range(config.max_calls, 1, 100, f"{field}.max_calls", integer=True)
    check_range(config.seed, 0, 2**31 - 2, f"{field}.seed", integer=True)


class PlanCall(NamedTuple):
    """One call of the planner, as an episode records it."""

    # Simulated time of the call, s, and why ("stall", "invalidated").
    t: float
    reason: str
    # Whether a path was found, OMPL's status, the wall time of the call (s)
    # and its validity checks.
    found: bool
    status: str
    wall_time: float
    checks: int


class PlanMemory(NamedTuple):
    """The supervisor's memory: the calls made and the path followed."""

    calls: tuple[PlanCall, ...] = ()
    # The timed path and the simulated time it starts at (the call's time
    # plus the latency); None without one.
    path: TimedPath | None = None
    start_time: float = 0.0
    # Simulated time of the last check of the rest of the path, s.
    checked_at: float = -np.inf
    # Since when the arm lags the path's goal by more than the limit, s.
    lagging_since: float = np.inf

    def active(self, t: float) -> bool:
        """Whether the path leads the law at time t (started, not ended)."""
        return (
            self.path is not None
            and self.start_time <= t <= self.start_time + self.path.duration
        )

    def pending(self, t: float) -> bool:
        """Whether a path was found but has not taken effect yet."""
        return self.path is not None and t < self.start_time

    def following(self, t: float) -> bool:
        return self.pending(t) or self.active(t)

    def found(self) -> int:
        return sum(c.found for c in self.calls)

    def planning_time(self) -> float:
        return float(sum(c.wall_time for c in self.calls))

    def summary(self) -> str:
        """The calls in one line (the episode's status says it)."""
        text = (
            f"planner: {len(self.calls)} call(s), {self.found()} path(s) found, "
            f"{self.planning_time():.3f} s planning"
        )
        if self.calls:
            text += (
                " ("
                + ", ".join(
                    f"t = {c.t:.2f} s {c.reason}: {'found' if c.found else 'none'}"
                    f" in {c.wall_time:.2f} s, {c.checks} checks"
                    for c in self.calls
                )
                + ")"
            )
        failed = [c for c in self.calls if not c.found]
        if failed:
            text += "; no path at " + ", ".join(
                f"t = {c.t:.2f} s ({c.status}: the law alone)" for c in failed
            )
        return text


def goal_and_feedforward(
    memory: PlanMemory, t: float, period: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """The moving joint goal q*(t) and its feed-forward (q*(t + T) −
    q*(t))/T while the path leads the law; None otherwise."""
    if not memory.active(t):
        return None
    tau = t - memory.start_time
    q_now = memory.path.sample(tau)
    return q_now, (memory.path.sample(tau + period) - q_now) / period


class ValidityCheck:
    """Whether a configuration is allowed to a planned path: inside the
    joint limits, every arm sphere at least the floor from every obstacle
    (their signed distances at time `t`, any kind), and the sphere pairs of
    non-adjacent links at least `self_margin` apart.

    Args:
        spheres: the arm's ``ArmSpheres``.
        obstacles: ``ObstacleArrays`` (the law's).
        lower, upper: joint limits (n,).
        margin: obstacle clearance, m; near `q_start` and `q_goal`, lowered
            to the endpoint's own clearance plus ``slope`` times the joint
            distance from it (an endpoint closer than the margin stays
            valid, and the path gets no deeper than it near it).
        self_pairs: (P, 2) sphere index pairs, or None (not checked).
        floor: (mask (m,) of the spheres checked, height, m): those spheres'
            centres above the height; None: no floor.
    """

    def __init__(
        self,
        spheres,
        obstacles,
        lower,
        upper,
        *,
        t: float,
        margin: float,
        q_start,
        q_goal=None,
        self_pairs=None,
        self_margin: float = 0.0,
        slope: float = 0.2,
        floor=None,
    ):
        self._floor_mask = None if floor is None else np.asarray(floor[0], bool)
        self._floor_height = None if floor is None else float(floor[1])
        self._spheres = spheres
        self._obstacles = obstacles
        self._lower = np.asarray(lower, dtype=float)
        self._upper = np.asarray(upper, dtype=float)
        self._t = float(t)
        self._centers = np.ascontiguousarray(obstacles.centers_at(self._t))
        self._margin = float(margin)
        self._slope = float(slope)
        self._pairs = (
            None
            if self_pairs is None or len(self_pairs) == 0
            else (np.asarray(self_pairs, dtype=int))
        )
        self._self_margin = float(self_margin)
        self._ends = [np.asarray(q_start, dtype=float)]
        if q_goal is not None:
            self._ends.append(np.asarray(q_goal, dtype=float))
        self._end_clearances = [self.clearance(q) for q in self._ends]
        self._end_self = [self.self_clearance(q) for q in self._ends]

    def _floor(self, q, margin: float, end_values) -> float:
        floor = margin
        for q_e, c_e in zip(self._ends, end_values):
            if c_e < margin:
                distance = float(np.sqrt(np.sum((q - q_e) ** 2)))
                floor = min(floor, c_e + self._slope * distance - 1e-9)
        return floor

    def clearance(self, q, spheres=None) -> float:
        """The arm's clearance to the obstacles at q, m (+inf: none)."""
        if self._obstacles.count == 0:
            return np.inf
        s = self._spheres.at(q, compiled=True) if spheres is None else spheres
        o = self._obstacles
        return float(
            min_clearance(
                s.centers,
                s.radii,
                o.kinds,
                o.positions,
                self._centers,
                o.shape_arrays,
            )
        )

    def self_clearance(self, q, spheres=None) -> float:
        """The smallest gap between spheres of non-adjacent links, m."""
        if self._pairs is None:
            return np.inf
        s = self._spheres.at(q, compiled=True) if spheres is None else spheres
        return float(min_pair_gap(s.centers, s.radii, self._pairs))

    def __call__(self, q) -> bool:
        q = np.asarray(q, dtype=float)
        if (q < self._lower).any() or (q > self._upper).any():
            return False
        spheres = self._spheres.at(q, compiled=True)
        if self._floor_mask is not None and (
            spheres.centers[self._floor_mask, 2].min() < self._floor_height
        ):
            return False
        floor = self._floor(q, self._margin, self._end_clearances)
        if self.clearance(q, spheres) < floor:
            return False
        if self._pairs is None:
            return True
        self_floor = self._floor(q, self._self_margin, self._end_self)
        return self.self_clearance(q, spheres) >= self_floor


class PlanResult(NamedTuple):
    path: TimedPath | None
    call: PlanCall


def plan_to(
    q_start,
    q_goal,
    is_valid: ValidityCheck,
    lower,
    upper,
    *,
    config: GlobalPlannerConfig,
    velocity_limits,
    acceleration: float,
    period: float,
    t: float,
    reason: str,
) -> PlanResult:
    """Plans a path from `q_start` to `q_goal` with the configured planner
    and times it (``config.velocity_fraction`` of `velocity_limits`, at most
    `acceleration`); the call as recorded."""
    from hjb_drake.control.baselines.rrt_kdl import rrt_connect_path, sampling_bounds

    start = time.perf_counter()
    low, high = sampling_bounds(q_start, q_goal, lower, upper, config.sampling_margin)
    result = rrt_connect_path(
        q_start,
        q_goal,
        is_valid,
        low,
        high,
        resolution=config.edge_resolution,
        time_limit=config.time_limit,
        seed=config.seed + call_seed(t),
        max_checks=config.max_checks,
        algorithm=config.algorithm,
    )
    path = None
    if result.waypoints is not None:
        path = time_parameterize(
            result.waypoints,
            config.velocity_fraction * np.asarray(velocity_limits, dtype=float),
            np.full(len(q_start), acceleration),
            period=period,
        )
    wall = time.perf_counter() - start
    return PlanResult(
        path,
        PlanCall(t, reason, path is not None, result.status, wall, result.checks),
    )


def call_seed(t: float) -> int:
    """A seed offset from the call's simulated time (ticks), so that calls
    of one episode sample differently and a rerun samples the same."""
    return round(t * 1000.0)


def path_blocked(
    memory: PlanMemory, t: float, is_valid, horizon: float, step: float = 0.05
) -> bool:
    """Whether the rest of the path within `horizon` s of time `t` (sampled
    every `step` rad) has a state `is_valid` refuses."""
    path = memory.path
    tau = max(t - memory.start_time, 0.0)
    end = min(tau + horizon, path.duration)
    samples = path.sample(np.linspace(tau, end, max(2, int((end - tau) / 0.02) + 1)))
    return any(not is_valid(q) for q in densify_path(samples, step))
