"""The conveyor: items riding a belt, and the grasp target of the next one.

Item i (i = 0, 1, ...; fewer than ``max_items`` if that is set) appears at
the belt's start at ``t_i = t0 + i / rate`` and is then at

    s_i(t) = speed · (t − t_i)        along the belt,
    p_i(t) = start + s_i(t) · d + o_i · l + item_height · up,

(d the direction of travel, l = up × d across the belt, o_i the lateral
offset of item i) until it leaves past ``s = length``. Its grasp point is the
centre of its top face; its velocity is speed · d.

The target is the lowest index i that the supervisor has not marked done
(``i > done_through``) and has not passed the far end of the reachable
window (``s_i(t) ≤ reach_window[1]``). Since items never overtake, every
item below the target is done or out of reach for good, so one number marks
picks and skips alike. The target is in reach once on the belt with
``s_i(t) ≥ reach_window[0]``. An upcoming target (not yet on the belt) is
reported where it will appear, at rest; with no items left the index is -1
and the target rests above the belt's start.

``conveyor_items`` and ``select_target`` are the pure core; the LeafSystem
``ConveyorTargetSource`` evaluates them at the context's time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from hjb_drake.apps.warehouse.config import ConveyorConfig
from hjb_drake.systems.callbacks import weak_method
from hjb_drake.task_space import normalized_quaternion

_UP = np.array([0.0, 0.0, 1.0])
_IDENTITY_POSE = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])


@dataclass(frozen=True)
class Belt:
    """A validated ``ConveyorConfig`` in the form the core computes with."""

    start: np.ndarray
    direction: np.ndarray
    across: np.ndarray
    config: ConveyorConfig

    @classmethod
    def from_config(cls, config: ConveyorConfig) -> Belt:
        d = np.asarray(config.direction, dtype=float).reshape(3)
        if not np.linalg.norm(d) > 0:
            raise ValueError("conveyor direction must be nonzero")
        d = d / np.linalg.norm(d)
        if config.speed <= 0 or config.item_rate <= 0 or config.length <= 0:
            raise ValueError("conveyor speed, item_rate and length must be > 0")
        low, high = config.reach_window
        if not 0 <= low <= high <= config.length:
            raise ValueError("reach_window must satisfy 0 <= from <= to <= length")
        if not config.lateral_offsets:
            raise ValueError("lateral_offsets must not be empty")
        across = np.cross(_UP, d)
        norm = np.linalg.norm(across)
        across = across / norm if norm > 1e-9 else np.array([0.0, 1.0, 0.0])
        start = np.asarray(config.start, dtype=float).reshape(3)
        return cls(start=start, direction=d, across=across, config=config)

    @property
    def velocity(self) -> np.ndarray:
        """The belt's velocity (3,), m/s in W."""
        return self.config.speed * self.direction

    @property
    def spacing(self) -> float:
        """Distance between consecutive items along the belt, m."""
        return self.config.speed / self.config.item_rate

    @property
    def capacity(self) -> int:
        """The most items the belt can hold at once."""
        return math.floor(self.config.length / self.spacing) + 1

    def spawn_time(self, index: int) -> float:
        return self.config.first_spawn_time + index / self.config.item_rate

    def arc_length(self, index: int, t: float) -> float:
        """s_i(t): how far item i is along the belt (negative: not there yet)."""
        return self.config.speed * (t - self.spawn_time(index))

    def exists(self, index: int) -> bool:
        return index >= 0 and (
            self.config.max_items <= 0 or index < self.config.max_items
        )

    def grasp_point(self, index: int, s: float) -> np.ndarray:
        """Centre of item i's top face when it is at s along the belt."""
        offsets = self.config.lateral_offsets
        return (
            self.start
            + s * self.direction
            + offsets[index % len(offsets)] * self.across
            + self.config.item_height * _UP
        )


def conveyor_items(belt: Belt, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Returns (indices, grasp points) of the items on the belt at time t.

    An item is on the belt from its spawn time (s = 0) until s > length.
    Indices ascend, so the first item is the furthest downstream.
    """
    config = belt.config
    elapsed = t - config.first_spawn_time
    newest = math.floor(elapsed * config.item_rate + 1e-9)
    oldest = math.ceil((elapsed - config.length / config.speed) * config.item_rate)
    oldest = max(oldest, 0)
    if config.max_items > 0:
        newest = min(newest, config.max_items - 1)
    indices = [
        i
        for i in range(oldest, newest + 1)
        if 0.0 <= belt.arc_length(i, t) <= config.length
    ]
    points = np.array(
        [belt.grasp_point(i, belt.arc_length(i, t)) for i in indices]
    ).reshape(-1, 3)
    return np.array(indices, dtype=int), points


@dataclass(frozen=True)
class ConveyorTarget:
    """The item to go for at one instant."""

    # Its index, -1 when no item is left.
    index: int
    # Its grasp point (3,) in W (where it will appear if not on the belt yet).
    grasp_point: np.ndarray
    # Its velocity (3,): the belt's once on the belt, else zero.
    velocity: np.ndarray
    # On the belt and inside the reachable window.
    in_reach: bool


def select_target(belt: Belt, t: float, done_through: int = -1) -> ConveyorTarget:
    """Returns the target at time t when items 0..done_through are done."""
    config = belt.config
    window_end = config.reach_window[1]
    # Lowest index not yet past the window's far end: s_i(t) <= window_end.
    elapsed = t - config.first_spawn_time - window_end / config.speed
    first_not_past = max(math.ceil(elapsed * config.item_rate - 1e-9), 0)
    index = max(int(done_through) + 1, first_not_past)
    if not belt.exists(index):
        return ConveyorTarget(-1, belt.grasp_point(0, 0.0), np.zeros(3), False)
    s = belt.arc_length(index, t)
    if s < 0.0:
        return ConveyorTarget(index, belt.grasp_point(index, 0.0), np.zeros(3), False)
    return ConveyorTarget(
        index,
        belt.grasp_point(index, s),
        belt.velocity,
        bool(s >= config.reach_window[0]),
    )


class ConveyorTargetSource(LeafSystem):
    """Items moving on a conveyor belt, and the grasp target of the next one
    (the paper's warehouse case II); see the module docstring for the items'
    motion and which one is next.

    .. pydrake_system::

        name: ConveyorTargetSource
        input_ports:
        - done_through (optional)
        - approach_height (optional)
        output_ports:
        - desired_pose
        - desired_twist
        - item_pose
        - item_twist
        - target_index
        - in_reach
        - in_view
        - item_poses
        - item_indices

    Ports:
        done_through (1): items with index ≤ this are picked or skipped (the
            supervisor's mark); -1 when not connected.
        approach_height (1): height of the target above the grasp point, m;
            ``config.approach_height`` when not connected (lower it to 0 to
            descend onto the item).
        desired_pose (7): the target, [p ; q_wxyz] in W: the grasp point
            raised by the approach height, with the grasp orientation.
        desired_twist (6): [belt velocity ; 0] once the target is on the belt
            (zero otherwise), the tracking law's feed-forward.
        item_pose (7): the target item's grasp pose (no approach offset): what
            a camera sees.
        item_twist (6): the target item's twist (the same as desired_twist).
        target_index (1): the target's index, -1 when no item is left.
        in_reach (1): 1 when the target is inside the reachable window.
        in_view (1): 1 once the target is on the belt (a camera sees it; an
            upcoming item is reported where it will appear, but is not there).
        item_poses (7·capacity): the grasp pose of every item on the belt,
            item i in slot i mod capacity (for drawing; picked items are
            still listed: whoever carries them draws them); empty slots hold
            the identity pose.
        item_indices (capacity): the item in each slot, -1 when empty.

    Args:
        config: the belt and its items (defaults: the conveyor scene's belt).
    """

    __slots__ = ()

    def __init__(self, config: ConveyorConfig | None = None):
        super().__init__()
        self._belt = Belt.from_config(config or ConveyorConfig())
        self._quaternion = normalized_quaternion(
            self._belt.config.grasp_quaternion_wxyz, name="grasp orientation"
        )
        capacity = self._belt.capacity
        self._done_port = self.DeclareVectorInputPort("done_through", 1)
        self._approach_port = self.DeclareVectorInputPort("approach_height", 1)
        depends = {
            self.time_ticket(),
            self._done_port.ticket(),
            self._approach_port.ticket(),
        }
        self.DeclareVectorOutputPort(
            "desired_pose",
            BasicVector(7),
            weak_method(self._calc_desired_pose),
            depends,
        )
        self.DeclareVectorOutputPort(
            "desired_twist",
            BasicVector(6),
            weak_method(self._calc_desired_twist),
            depends,
        )
        self.DeclareVectorOutputPort(
            "item_pose", BasicVector(7), weak_method(self._calc_item_pose), depends
        )
        self.DeclareVectorOutputPort(
            "item_twist", BasicVector(6), weak_method(self._calc_desired_twist), depends
        )
        self.DeclareVectorOutputPort(
            "target_index",
            BasicVector(1),
            weak_method(self._calc_target_index),
            depends,
        )
        self.DeclareVectorOutputPort(
            "in_reach", BasicVector(1), weak_method(self._calc_in_reach), depends
        )
        self.DeclareVectorOutputPort(
            "in_view", BasicVector(1), weak_method(self._calc_in_view), depends
        )
        self.DeclareVectorOutputPort(
            "item_poses",
            BasicVector(7 * capacity),
            weak_method(self._calc_item_poses),
            {self.time_ticket()},
        )
        self.DeclareVectorOutputPort(
            "item_indices",
            BasicVector(capacity),
            weak_method(self._calc_item_indices),
            {self.time_ticket()},
        )

    @property
    def belt(self) -> Belt:
        return self._belt

    @property
    def capacity(self) -> int:
        return self._belt.capacity

    def target(self, context) -> ConveyorTarget:
        """The target at the context's time, given the done_through input."""
        done = -1
        if self._done_port.HasValue(context):
            done = round(float(self._done_port.Eval(context)[0]))
        return select_target(self._belt, context.get_time(), done)

    def _approach_height(self, context) -> float:
        if self._approach_port.HasValue(context):
            return float(self._approach_port.Eval(context)[0])
        return self._belt.config.approach_height

    def _calc_desired_pose(self, context, output) -> None:
        point = self.target(context).grasp_point + self._approach_height(context) * _UP
        output.SetFromVector(np.concatenate([point, self._quaternion]))

    def _calc_desired_twist(self, context, output) -> None:
        output.SetFromVector(
            np.concatenate([self.target(context).velocity, np.zeros(3)])
        )

    def _calc_item_pose(self, context, output) -> None:
        output.SetFromVector(
            np.concatenate([self.target(context).grasp_point, self._quaternion])
        )

    def _calc_target_index(self, context, output) -> None:
        output.SetFromVector([float(self.target(context).index)])

    def _calc_in_reach(self, context, output) -> None:
        output.SetFromVector([1.0 if self.target(context).in_reach else 0.0])

    def _calc_in_view(self, context, output) -> None:
        target = self.target(context)
        on_belt = target.index >= 0 and (
            self._belt.arc_length(target.index, context.get_time()) >= 0.0
        )
        output.SetFromVector([1.0 if on_belt else 0.0])

    def _slots(self, context) -> tuple[np.ndarray, np.ndarray]:
        capacity = self.capacity
        indices = np.full(capacity, -1.0)
        poses = np.tile(_IDENTITY_POSE, (capacity, 1))
        for index, point in zip(*conveyor_items(self._belt, context.get_time())):
            slot = index % capacity
            indices[slot] = index
            poses[slot] = np.concatenate([point, self._quaternion])
        return indices, poses

    def _calc_item_poses(self, context, output) -> None:
        output.SetFromVector(self._slots(context)[1].reshape(-1))

    def _calc_item_indices(self, context, output) -> None:
        output.SetFromVector(self._slots(context)[0])
