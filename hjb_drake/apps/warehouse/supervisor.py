"""The pick-and-place supervisor: the warehouse state machine as a Drake
system (the machine itself is ``hjb_drake/apps/warehouse/pick_place.py``)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from hjb_drake.apps.warehouse import pick_place
from hjb_drake.apps.warehouse.config import SupervisorConfig
from hjb_drake.apps.warehouse.pick_place import (
    Observation,
    PickPlaceState,
    Plan,
    item_positions,
    phase_code,
)
from hjb_drake.control import laws
from hjb_drake.control.laws import collision_cost
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.systems.callbacks import weak_method
from hjb_drake.task_space import normalized_quaternion


class PickPlaceSupervisor(LeafSystem):
    """Sequences the picks: for each item, where the tool should be (the
    HJB tracking law's target pose and twist), when the suction grasps and
    releases, and what is skipped and why.

    Every ``period`` it reads the arm's state and the perceived item and
    replaces its abstract state (a ``PickPlaceState``) by
    ``pick_place.step``; the outputs are computed from that state, the time
    and the perceived item (``pick_place.reference``). ``done_through``
    depends on the state only, so the loop supervisor → item source →
    supervisor has no algebraic loop.

    .. pydrake_system::

        name: PickPlaceSupervisor
        input_ports:
        - estimated_state
        - item_pose
        - item_twist
        - item_stale (optional)
        - target_index
        - in_reach
        - true_item_pose
        output_ports:
        - desired_pose
        - desired_twist
        - collision_cost
        - done_through
        - phase
        - carried
        - item_poses

    Ports:
        estimated_state (2n): [q ; v] of the arm.
        item_pose (7), item_twist (6): the next item's grasp pose and twist
            as perceived (the camera's filter, or the source itself).
        item_stale (1): 1 when the perception is stale; 0 when unconnected.
        target_index (1), in_reach (1): the source's next item and whether
            it is in the reachable window.
        true_item_pose (7): the next item's true grasp pose (the suction
            holds only if it is within the capture radius).
        desired_pose (7), desired_twist (6): the tool centre point's target,
            for the controller.
        collision_cost (1): the paper's C_o of the tool centre point and the
            obstacles' centres while carrying, zero otherwise.
        done_through (1): every item up to this index is placed or skipped.
        phase (1): the phase's index in ``pick_place.PHASES``.
        carried (1): the item in the cup, -1 for none.
        item_poses (7N): every item's pose (on its source, in the cup or in
            the box), for drawing.

    Args:
        kinematics: the tool centre point's pose and Jacobian.
        config: tolerances, heights, speeds and the box.
        grasp_quaternion_wxyz: the tool's orientation at the grasp (kept
            throughout).
        home: where the tool waits (W, m).
        box_floor: the storage box's floor centre (top face) in W, m.
        num_items: how many items in all.
        source_positions: every item's grasp point on its source at time t,
            (N, 3) (``hjb_drake.apps.warehouse.items``).
        item_height: the items' height, m.
        min_tool_height: the lowest the reference may take the tool centre
            point (W z, m); no limit by default.
        obstacle_centers: the collision cost's points p_j (O, 3).
        w, k: the collision cost's weight and fall-off.
        period: the update period, s (the controller's).
    """

    __slots__ = ()

    def __init__(
        self,
        kinematics: ArmKinematics,
        config: SupervisorConfig,
        *,
        grasp_quaternion_wxyz,
        home,
        box_floor,
        num_items: int,
        source_positions: Callable[[float], np.ndarray],
        item_height: float,
        min_tool_height: float = -np.inf,
        obstacle_centers: Sequence = (),
        w: float = 5.0,
        k: float = 50.0,
        period: float = laws.DEFAULT_CONTROL_PERIOD,
    ):
        super().__init__()
        self._kinematics = kinematics
        self._quaternion = normalized_quaternion(
            grasp_quaternion_wxyz, name="grasp orientation"
        )
        self._plan = Plan(
            config=config,
            grasp_rotation=RotationMatrix(_quaternion(self._quaternion)).matrix(),
            home=np.asarray(home, dtype=float).reshape(3),
            shoulder=_shoulder_position(kinematics),
            item_height=float(item_height),
            num_items=int(num_items),
            box_floor=np.asarray(box_floor, dtype=float).reshape(3),
            min_tool_height=float(min_tool_height),
        )
        self._source_positions = source_positions
        self._centers = np.asarray(obstacle_centers, dtype=float).reshape(-1, 3)
        self._w = float(w)
        self._k = float(k)
        self._period = float(period)
        n = kinematics.num_positions
        self._n = n
        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._item_pose_port = self.DeclareVectorInputPort("item_pose", 7)
        self._item_twist_port = self.DeclareVectorInputPort("item_twist", 6)
        self._stale_port = self.DeclareVectorInputPort("item_stale", 1)
        self._index_port = self.DeclareVectorInputPort("target_index", 1)
        self._reach_port = self.DeclareVectorInputPort("in_reach", 1)
        self._true_pose_port = self.DeclareVectorInputPort("true_item_pose", 7)
        self._state_index = self.DeclareAbstractState(
            AbstractValue.Make(PickPlaceState())
        )
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period_sec=self._period, offset_sec=0.0, update=weak_method(self._update)
        )
        state_only = {self.abstract_state_ticket(self._state_index)}
        # The tool's kinematics (one pose and Jacobian per arm state) and the
        # reference (one per evaluation of the inputs), shared by the outputs.
        # (Their indices are kept, not the entries: a held CacheEntry keeps
        # the system, and its diagram, alive; see hjb_drake.systems.callbacks.)
        self._tool_cache_index = self.DeclareCacheEntry(
            "tool",
            ValueProducer(
                allocate=AbstractValue.Make(
                    _Tool(np.zeros(3), np.eye(3), np.zeros(3))
                ).Clone,
                calc=weak_method(self._calc_tool),
            ),
            {self._state_port.ticket()},
        ).cache_index()
        self._reference_cache_index = self.DeclareCacheEntry(
            "reference",
            ValueProducer(
                allocate=AbstractValue.Make((np.zeros(3), np.zeros(3))).Clone,
                calc=weak_method(self._calc_reference),
            ),
            {self.all_sources_ticket()},
        ).cache_index()
        self.DeclareVectorOutputPort(
            "desired_pose", BasicVector(7), weak_method(self._calc_desired_pose)
        )
        self.DeclareVectorOutputPort(
            "desired_twist", BasicVector(6), weak_method(self._calc_desired_twist)
        )
        self.DeclareVectorOutputPort(
            "collision_cost",
            BasicVector(1),
            weak_method(self._calc_collision_cost),
            {self._state_port.ticket(), *state_only},
        )
        self.DeclareVectorOutputPort(
            "done_through",
            BasicVector(1),
            weak_method(self._calc_done_through),
            state_only,
        )
        self.DeclareVectorOutputPort(
            "phase", BasicVector(1), weak_method(self._calc_phase), state_only
        )
        self.DeclareVectorOutputPort(
            "carried", BasicVector(1), weak_method(self._calc_carried), state_only
        )
        self.DeclareVectorOutputPort(
            "item_poses",
            BasicVector(7 * self._plan.num_items),
            weak_method(self._calc_item_poses),
            {self.time_ticket(), self._state_port.ticket(), *state_only},
        )

    @property
    def plan(self) -> Plan:
        return self._plan

    @property
    def period(self) -> float:
        return self._period

    def state(self, context) -> PickPlaceState:
        """The supervisor's state in its context."""
        return context.get_abstract_state(self._state_index).get_value()

    def _calc_tool(self, context, value) -> None:
        x = np.asarray(self._state_port.Eval(context), dtype=float)
        q, v = x[: self._n], x[self._n :]
        X, J = self._kinematics.pose_and_jacobian(q)
        value.set_value(
            _Tool(X[:3], RotationMatrix(_quaternion(X[3:])).matrix(), (J @ v)[:3])
        )

    def _tool(self, context) -> _Tool:
        return self.get_cache_entry(self._tool_cache_index).Eval(context)

    def observe(self, context) -> Observation:
        """What the supervisor reads from its inputs at the context's time."""
        tool = self._tool(context)
        item_pose = np.asarray(self._item_pose_port.Eval(context), dtype=float)
        item_twist = np.asarray(self._item_twist_port.Eval(context), dtype=float)
        stale = self._stale_port.HasValue(context) and (
            self._stale_port.Eval(context)[0] > 0.5
        )
        finite = np.isfinite(item_pose).all() and np.isfinite(item_twist).all()
        return Observation(
            t=context.get_time(),
            tool_position=tool.position,
            tool_rotation=tool.rotation,
            tool_velocity=tool.velocity,
            item_position=item_pose[:3] if finite else tool.position,
            item_velocity=item_twist[:3] if finite else np.zeros(3),
            # A non-finite perception is treated as a stale one.
            stale=bool(stale or not finite),
            target_index=round(float(self._index_port.Eval(context)[0])),
            in_reach=bool(self._reach_port.Eval(context)[0] > 0.5),
            true_item_position=np.asarray(
                self._true_pose_port.Eval(context), dtype=float
            )[:3],
        )

    def _update(self, context, state) -> None:
        new = pick_place.step(self.state(context), self.observe(context), self._plan)
        state.get_mutable_abstract_state(self._state_index).set_value(new)

    def _calc_reference(self, context, value) -> None:
        value.set_value(
            pick_place.reference(self.state(context), self.observe(context), self._plan)
        )

    def _calc_desired_pose(self, context, output) -> None:
        position, _ = self.get_cache_entry(self._reference_cache_index).Eval(context)
        output.SetFromVector(np.concatenate([position, self._quaternion]))

    def _calc_desired_twist(self, context, output) -> None:
        _, velocity = self.get_cache_entry(self._reference_cache_index).Eval(context)
        output.SetFromVector(np.concatenate([velocity, np.zeros(3)]))

    def _calc_collision_cost(self, context, output) -> None:
        if self.state(context).phase != "carry" or not len(self._centers):
            output.SetAtIndex(0, 0.0)
            return
        cost = collision_cost(
            self._tool(context).position, self._centers, self._w, self._k
        )
        output.SetAtIndex(0, cost)

    def _calc_done_through(self, context, output) -> None:
        output.SetAtIndex(0, float(self.state(context).done_through))

    def _calc_phase(self, context, output) -> None:
        output.SetAtIndex(0, float(phase_code(self.state(context).phase)))

    def _calc_carried(self, context, output) -> None:
        output.SetAtIndex(0, float(self.state(context).carried))

    def _calc_item_poses(self, context, output) -> None:
        positions = item_positions(
            self.state(context),
            self._source_positions(context.get_time()),
            self._tool(context).position,
        )
        poses = np.hstack([positions, np.tile(self._quaternion, (len(positions), 1))])
        output.SetFromVector(poses.reshape(-1))


@dataclass(frozen=True)
class _Tool:
    """The tool centre point at one arm state: position, rotation matrix
    and velocity, in W."""

    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray


def _quaternion(wxyz) -> Quaternion:
    return Quaternion(np.asarray(wxyz, dtype=float) / np.linalg.norm(wxyz))


def _shoulder_position(kinematics: ArmKinematics) -> np.ndarray:
    """The shoulder (the origin of the ``shoulder_link`` frame at q = 0) in
    W: the centre of the arm's reach sphere."""
    plant = kinematics.plant
    context = plant.CreateDefaultContext()
    frame = plant.GetFrameByName("shoulder_link")
    return plant.CalcRelativeTransform(
        context, plant.world_frame(), frame
    ).translation()
