"""The pick-and-place state machine, as pure functions of plain data.

The ``PickPlaceSupervisor`` LeafSystem (``hjb_drake/apps/warehouse/supervisor.py``)
holds a ``PickPlaceState`` as abstract state and, every control period,
replaces it by ``step(state, observation, plan)``; its outputs come from
``reference(state, observation, plan)``. Nothing here knows about Drake.

Phases, for each item in turn (items are worked on in index order; every
index up to ``done_through`` is placed or skipped):

    wait      go to (and hold) the home position until the next item is in
              reach and seen;
    approach  a smooth blend from where the tool is to the approach pose,
              ``approach_height`` above the item's (estimated) grasp point,
              which moves with the item: the reference's twist carries the
              item's velocity, the tracking law's feed-forward;
    descend   lower the approach offset at ``descend_speed`` to zero while
              tracking; grasp once the tool is within the grasp tolerances
              (position, orientation, relative speed) of the estimate. The
              suction holds only if the *true* grasp point is within
              ``capture_radius`` of the cup: else the grasp is missed and the
              approach restarts (``max_grasp_attempts`` in all);
    reacquire the camera's estimate went stale (no frame for a while) during
              approach or descent: back to the approach pose on the filter's
              coasting prediction, no grasp, until the estimate is fresh
              (then approach again) or stale for ``max_stale_time`` (skip);
    lift      straight up to ``carry_height``;
    carry     straight across at carry height to above the box place, with
              the obstacles' collision cost on (eq. 16's C_o);
    place     straight down until the item is ``release_gap`` above its
              resting place; release;
    retreat   straight up to carry height, then wait for the next item;
    done      every item placed or skipped: hold home.

An item is skipped, with a reason recorded, when it is out of the arm's
reach, when it leaves the reachable window (the source moves on to the next
item; also when the arm was waiting for it, never having seen it in reach),
when it is in reach but not seen for ``max_item_time`` (the camera
cannot see it: hidden behind clutter, or the camera looks elsewhere), when
it is not grasped within ``max_item_time`` of being first worked on, after
``max_grasp_attempts`` missed grasps, or when the camera loses it for
``max_stale_time``.

The reference moves are minimum-jerk blends from a fixed start to a goal
that may move (``Blend``): position and velocity are continuous, so the
tracking law never sees a step in its target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from hjb_drake.apps.warehouse.config import SupervisorConfig

UP = np.array([0.0, 0.0, 1.0])

PHASES = (
    "wait",
    "approach",
    "descend",
    "reacquire",
    "lift",
    "carry",
    "place",
    "retreat",
    "done",
)
# The phases in which the tool works on an item still on its source.
PICKING_PHASES = ("approach", "descend", "reacquire")
# A move is finished once its blend is over and the tool is this close to the
# goal, or this long after the blend ended.
MOVE_SETTLE_DISTANCE = 0.02
MOVE_SETTLE_TIMEOUT = 1.0
# The shortest blend, s.
MIN_BLEND_DURATION = 0.3


def phase_code(phase: str) -> int:
    """The phase's index in PHASES (for a vector output and logs)."""
    return PHASES.index(phase)


@dataclass(frozen=True)
class Blend:
    """A minimum-jerk blend from ``start`` (fixed) to a goal that may move:
    p(t) = start + σ(τ) (g(t) − start), τ = (t − t0) / duration clipped to
    [0, 1], σ = 10τ³ − 15τ⁴ + 6τ⁵; at τ = 1 it is the goal itself."""

    start: np.ndarray
    t0: float
    duration: float

    def fraction(self, t: float) -> float:
        return min(max((t - self.t0) / self.duration, 0.0), 1.0)

    def finished(self, t: float) -> bool:
        return t >= self.t0 + self.duration

    def at(self, t: float, goal, goal_velocity) -> tuple[np.ndarray, np.ndarray]:
        """Returns the reference (position, velocity) at t."""
        tau = self.fraction(t)
        sigma = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        rate = 30.0 * tau**2 * (1.0 - tau) ** 2 / self.duration
        goal = np.asarray(goal, dtype=float)
        delta = goal - self.start
        return self.start + sigma * delta, rate * delta + sigma * np.asarray(
            goal_velocity, dtype=float
        )


def blend_to(start, goal, t0: float, speed: float) -> Blend:
    """A blend whose peak speed (1.875 · distance / duration for a fixed
    goal) is `speed`."""
    start = np.asarray(start, dtype=float).copy()
    distance = float(np.linalg.norm(np.asarray(goal, dtype=float) - start))
    return Blend(start, t0, max(1.875 * distance / speed, MIN_BLEND_DURATION))


@dataclass(frozen=True)
class ItemRecord:
    """What happened to one item."""

    index: int
    # "placed" or "skipped".
    outcome: str
    # Why it was skipped ("" when placed).
    reason: str = ""
    # When the supervisor started on it (nan if skipped before), s.
    started: float = math.nan
    grasped: float = math.nan
    placed: float = math.nan
    # When the outcome was decided, s.
    ended: float = math.nan
    grasp_attempts: int = 0

    @property
    def cycle_time(self) -> float:
        """From starting on the item to placing it, s (nan if skipped)."""
        return self.placed - self.started


@dataclass(frozen=True)
class PickPlaceState:
    phase: str = "wait"
    phase_start: float = 0.0
    # The item being worked on (-1: none).
    item: int = -1
    # Every item up to this index is placed or skipped.
    done_through: int = -1
    # The current reference move (None: hold the goal).
    blend: Blend | None = None
    # The fixed goal of lift, carry, place, retreat, wait (W, m).
    goal: np.ndarray | None = None
    # The item held by the suction cup (-1: none) and its grasp point
    # relative to the tool centre point, in W (the tool's orientation is
    # fixed while carrying).
    carried: int = -1
    grasp_offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    attempts: int = 0
    started: float = math.nan
    grasped: float = math.nan
    stale_since: float | None = None
    # Where each placed item rests: ((index, grasp point), ...).
    placed: tuple = ()
    records: tuple = ()


@dataclass(frozen=True)
class Observation:
    """What the supervisor reads at one update."""

    t: float
    # The tool centre point: position, rotation matrix (3×3) and velocity.
    tool_position: np.ndarray
    tool_rotation: np.ndarray
    tool_velocity: np.ndarray
    # The item's grasp point and velocity as perceived (the camera's filter,
    # or the truth without a camera), and whether that estimate is stale.
    item_position: np.ndarray
    item_velocity: np.ndarray
    stale: bool
    # The source's next item (-1: none left) and whether it is in the
    # reachable window.
    target_index: int
    in_reach: bool
    # The true grasp point of the source's next item (for the suction).
    true_item_position: np.ndarray


@dataclass(frozen=True)
class Plan:
    """The fixed facts the state machine works with."""

    config: SupervisorConfig
    # The tool's grasp orientation as a rotation matrix (3×3).
    grasp_rotation: np.ndarray
    home: np.ndarray
    # The arm's shoulder (joint 2's axis at the base), for the reach test.
    shoulder: np.ndarray
    item_height: float
    num_items: int
    # The storage box's floor centre (top face) in W.
    box_floor: np.ndarray
    # The reference never takes the tool centre point below this height
    # (W z, m): the items' known grasp height less a margin, so a noisy
    # perceived height cannot drive the cup into the belt or the table.
    min_tool_height: float = -math.inf

    def rest_position(self, slot: int) -> np.ndarray:
        """Where the grasp point of the `slot`-th placed item rests."""
        slots = self.config.box_slots
        layer = slot // len(slots)
        x, y = slots[slot % len(slots)]
        return self.box_floor + np.array([x, y, (layer + 1) * self.item_height])


def approach_goal(observation: Observation, config: SupervisorConfig) -> np.ndarray:
    return observation.item_position + config.approach_height * UP


def orientation_error_deg(rotation, grasp_rotation) -> float:
    """The angle between two orientations, degrees."""
    relative = np.asarray(grasp_rotation).T @ np.asarray(rotation)
    cosine = (np.trace(relative) - 1.0) / 2.0
    return math.degrees(math.acos(min(max(cosine, -1.0), 1.0)))


def grasp_ready(observation: Observation, plan: Plan) -> bool:
    """The issue's grasp test on the perceived item: tool within
    ``position_tolerance`` and ``orientation_tolerance_deg`` of the grasp
    pose, moving with it within ``relative_speed_tolerance``."""
    config = plan.config
    offset = observation.tool_position - observation.item_position
    relative_velocity = observation.tool_velocity - observation.item_velocity
    return bool(
        np.linalg.norm(offset) <= config.position_tolerance
        and orientation_error_deg(observation.tool_rotation, plan.grasp_rotation)
        <= config.orientation_tolerance_deg
        and np.linalg.norm(relative_velocity) <= config.relative_speed_tolerance
    )


def _descent_height(state: PickPlaceState, t: float, config: SupervisorConfig):
    return max(
        config.approach_height - config.descend_speed * (t - state.phase_start), 0.0
    )


def reference(
    state: PickPlaceState, observation: Observation, plan: Plan
) -> tuple[np.ndarray, np.ndarray]:
    """The tool centre point's reference (position, velocity) in W, never
    below ``plan.min_tool_height``."""
    position, velocity = _unclamped_reference(state, observation, plan)
    if position[2] < plan.min_tool_height:
        position = np.array([position[0], position[1], plan.min_tool_height])
        velocity = np.array([velocity[0], velocity[1], max(velocity[2], 0.0)])
    return position, velocity


def _unclamped_reference(
    state: PickPlaceState, observation: Observation, plan: Plan
) -> tuple[np.ndarray, np.ndarray]:
    t = observation.t
    config = plan.config
    if state.phase in ("approach", "reacquire"):
        goal = approach_goal(observation, config)
        if state.blend is None:
            return goal, observation.item_velocity
        return state.blend.at(t, goal, observation.item_velocity)
    if state.phase == "descend":
        height = _descent_height(state, t, config)
        velocity = observation.item_velocity.copy()
        if height > 0.0:
            velocity = velocity - config.descend_speed * UP
        return observation.item_position + height * UP, velocity
    goal = state.goal if state.goal is not None else observation.tool_position
    if state.blend is None:
        return goal, np.zeros(3)
    return state.blend.at(t, goal, np.zeros(3))


def _blend(
    state: PickPlaceState,
    phase: str,
    goal,
    obs: Observation,
    plan: Plan,
    *,
    fixed: bool,
):
    """Starts `phase` with a blend from the tool's position to `goal`: a
    fixed goal (held as ``state.goal``) or the approach pose, which moves
    with the item (``state.goal`` None)."""
    goal = np.asarray(goal, dtype=float)
    return replace(
        state,
        phase=phase,
        phase_start=obs.t,
        goal=goal if fixed else None,
        blend=blend_to(obs.tool_position, goal, obs.t, plan.config.move_speed),
    )


def _move(state: PickPlaceState, phase: str, goal, obs: Observation, plan: Plan):
    """Starts a straight-line move of the tool to a fixed goal."""
    return _blend(state, phase, goal, obs, plan, fixed=True)


def _move_finished(state: PickPlaceState, obs: Observation) -> bool:
    if state.blend is None or not state.blend.finished(obs.t):
        return False
    close = np.linalg.norm(obs.tool_position - state.goal) <= MOVE_SETTLE_DISTANCE
    late = obs.t >= state.blend.t0 + state.blend.duration + MOVE_SETTLE_TIMEOUT
    return bool(close or late)


def _above(position, height: float) -> np.ndarray:
    return np.array([position[0], position[1], height])


def _start_approach(
    state: PickPlaceState, obs: Observation, plan: Plan, phase="approach"
):
    """Starts `phase` with a blend onto the (moving) approach pose."""
    goal = approach_goal(obs, plan.config)
    return _blend(state, phase, goal, obs, plan, fixed=False)


def skip(state: PickPlaceState, obs: Observation, plan: Plan, index: int, reason: str):
    """Marks `index` skipped for `reason` and sends the tool up and home."""
    record = ItemRecord(
        index=index,
        outcome="skipped",
        reason=reason,
        started=state.started if state.item == index else math.nan,
        ended=obs.t,
        grasp_attempts=state.attempts if state.item == index else 0,
    )
    state = replace(
        state,
        item=-1,
        done_through=max(state.done_through, index),
        attempts=0,
        started=math.nan,
        stale_since=None,
        records=state.records + (record,),
    )
    low = obs.tool_position[2] < plan.config.carry_height - MOVE_SETTLE_DISTANCE
    if low:
        return _move(
            state,
            "retreat",
            _above(obs.tool_position, plan.config.carry_height),
            obs,
            plan,
        )
    return _move(state, "wait", plan.home, obs, plan)


def _step_wait(state: PickPlaceState, obs: Observation, plan: Plan):
    config = plan.config
    if state.blend is None:
        state = _move(state, "wait", plan.home, obs, plan)
    index = obs.target_index
    passed = plan.num_items if index < 0 else index
    if passed > state.done_through + 1:
        state = _record_passed(state, obs, passed)
    if index < 0 or state.done_through >= plan.num_items - 1:
        if _move_finished(state, obs):
            return replace(state, phase="done", phase_start=obs.t)
        return state
    if index <= state.done_through or not obs.in_reach:
        return state if state.stale_since is None else replace(state, stale_since=None)
    if obs.stale:
        # In reach and not seen: waited for, but not for ever.
        state, stale_for = _stale(state, obs)
        if stale_for >= config.max_item_time:
            return skip(
                state,
                obs,
                plan,
                index,
                f"not seen by the camera for {config.max_item_time:g} s in reach",
            )
        return state
    distance = float(np.linalg.norm(obs.item_position - plan.shoulder))
    if distance > config.reach_radius:
        return skip(
            state,
            obs,
            plan,
            index,
            f"out of reach: {distance:.2f} m from the shoulder "
            f"(reach {config.reach_radius:.2f} m)",
        )
    state = replace(state, item=index, started=obs.t, attempts=0, stale_since=None)
    return _start_approach(state, obs, plan)


def _stale(state: PickPlaceState, obs: Observation):
    """The state with the time the estimate went stale (now, when it was
    fresh until now), and for how long it has been stale, s."""
    since = state.stale_since if state.stale_since is not None else obs.t
    if state.stale_since is None:
        state = replace(state, stale_since=since)
    return state, obs.t - since


def _record_passed(state: PickPlaceState, obs: Observation, passed: int):
    """Items done_through + 1 .. passed - 1, which the source moved past
    while the arm waited (never seen in reach, or never in reach), skipped
    with that reason."""
    records = tuple(
        ItemRecord(
            index=i,
            outcome="skipped",
            reason="left the reachable window while the arm waited (never "
            "seen in reach)",
            started=math.nan,
            ended=obs.t,
            grasp_attempts=0,
        )
        for i in range(state.done_through + 1, passed)
    )
    return replace(
        state,
        done_through=passed - 1,
        stale_since=None,
        records=state.records + records,
    )


def _step_picking(state: PickPlaceState, obs: Observation, plan: Plan):
    config = plan.config
    if obs.target_index != state.item:
        return skip(
            state,
            obs,
            plan,
            state.item,
            "left the reachable window before it was grasped",
        )
    if obs.t - state.started > config.max_item_time:
        return skip(
            state,
            obs,
            plan,
            state.item,
            f"not grasped within {config.max_item_time:g} s",
        )
    if obs.stale:
        state, stale_for = _stale(state, obs)
        if stale_for >= config.max_stale_time:
            return skip(
                state,
                obs,
                plan,
                state.item,
                f"camera lost the item for {config.max_stale_time:g} s",
            )
        if state.phase != "reacquire":
            return _start_approach(state, obs, plan, phase="reacquire")
        return state
    state = replace(state, stale_since=None)
    if state.phase == "reacquire":
        return _start_approach(state, obs, plan)
    if state.phase == "approach":
        if state.blend is not None and not state.blend.finished(obs.t):
            return state
        error = np.linalg.norm(obs.tool_position - approach_goal(obs, config))
        if error <= config.approach_tolerance:
            return replace(state, phase="descend", phase_start=obs.t, blend=None)
        return state
    # descend
    if _descent_height(state, obs.t, config) > 0.0 or not grasp_ready(obs, plan):
        return state
    miss = float(np.linalg.norm(obs.tool_position - obs.true_item_position))
    attempts = state.attempts + 1
    if miss <= config.capture_radius:
        state = replace(
            state,
            carried=state.item,
            grasp_offset=obs.true_item_position - obs.tool_position,
            grasped=obs.t,
            attempts=attempts,
        )
        return _move(
            state, "lift", _above(obs.tool_position, config.carry_height), obs, plan
        )
    state = replace(state, attempts=attempts)
    if attempts >= config.max_grasp_attempts:
        return skip(
            state,
            obs,
            plan,
            state.item,
            f"missed {attempts} grasps (last: the cup {100 * miss:.1f} cm "
            "from the item)",
        )
    return _start_approach(state, obs, plan)


def step(state: PickPlaceState, obs: Observation, plan: Plan) -> PickPlaceState:
    """Returns the state after one update with observation `obs`."""
    config = plan.config
    phase = state.phase
    if phase == "done":
        return state
    if phase == "wait":
        return _step_wait(state, obs, plan)
    if phase in PICKING_PHASES:
        return _step_picking(state, obs, plan)
    if not _move_finished(state, obs):
        return state
    slot = len(state.placed)
    rest = plan.rest_position(slot)
    if phase == "lift":
        return _move(state, "carry", _above(rest, config.carry_height), obs, plan)
    if phase == "carry":
        return _move(state, "place", rest + config.release_gap * UP, obs, plan)
    if phase == "place":
        record = ItemRecord(
            index=state.carried,
            outcome="placed",
            started=state.started,
            grasped=state.grasped,
            placed=obs.t,
            ended=obs.t,
            grasp_attempts=state.attempts,
        )
        state = replace(
            state,
            placed=state.placed + ((state.carried, rest),),
            records=state.records + (record,),
            done_through=max(state.done_through, state.carried),
            carried=-1,
            item=-1,
            attempts=0,
            started=math.nan,
            grasped=math.nan,
        )
        return _move(
            state, "retreat", _above(obs.tool_position, config.carry_height), obs, plan
        )
    # retreat
    return _move(state, "wait", plan.home, obs, plan)


def item_positions(
    state: PickPlaceState, source_positions: np.ndarray, tool_position
) -> np.ndarray:
    """Every item's grasp point (N, 3): on its source, in the cup, or at
    rest in the box."""
    positions = np.array(source_positions, dtype=float, copy=True)
    for index, rest in state.placed:
        positions[index] = rest
    if state.carried >= 0:
        positions[state.carried] = np.asarray(tool_position) + state.grasp_offset
    return positions
