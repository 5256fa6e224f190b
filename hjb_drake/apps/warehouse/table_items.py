"""The table's items as a target source: the next item to pick."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from hjb_drake.apps.warehouse.items import TableLayout
from hjb_drake.systems.callbacks import weak_method
from hjb_drake.task_space import normalized_quaternion


class TableItemSource(LeafSystem):
    """Items resting on the table (the paper's warehouse case I): the grasp
    pose of the next one, in index order. Item i is the target once items
    0..i-1 are done (the supervisor's ``done_through`` mark); with none
    left the index is -1 and the pose is the last item's.

    .. pydrake_system::

        name: TableItemSource
        input_ports:
        - done_through (optional)
        output_ports:
        - item_pose
        - item_twist
        - target_index
        - in_reach
        - in_view

    Ports:
        done_through (1): items with index ≤ this are placed or skipped; -1
            when not connected.
        item_pose (7): the target item's grasp pose [p ; q_wxyz] in W (the
            centre of its top face, the tool's grasp orientation).
        item_twist (6): zero (the items rest).
        target_index (1): the target's index, -1 when no item is left.
        in_reach (1): 1 while an item is left (the table is the reachable
            window; the supervisor tests the arm's reach).
        in_view (1): the same (the camera sees the whole table).

    Args:
        layout: the items' grasp points.
        grasp_quaternion_wxyz: the tool's orientation at the grasp.
    """

    __slots__ = ()

    def __init__(self, layout: TableLayout, grasp_quaternion_wxyz):
        super().__init__()
        if layout.num_items == 0:
            raise ValueError("TableItemSource needs at least one item")
        self._layout = layout
        self._quaternion = normalized_quaternion(
            grasp_quaternion_wxyz, name="grasp orientation"
        )
        self._done_port = self.DeclareVectorInputPort("done_through", 1)
        depends = {self._done_port.ticket()}
        self.DeclareVectorOutputPort(
            "item_pose", BasicVector(7), weak_method(self._calc_item_pose), depends
        )
        self.DeclareVectorOutputPort(
            "item_twist",
            BasicVector(6),
            weak_method(self._calc_item_twist),
            {self.nothing_ticket()},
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
            "in_view", BasicVector(1), weak_method(self._calc_in_reach), depends
        )

    @property
    def layout(self) -> TableLayout:
        return self._layout

    def target_index(self, context) -> int:
        done = -1
        if self._done_port.HasValue(context):
            done = round(float(self._done_port.Eval(context)[0]))
        index = max(done + 1, 0)
        return index if index < self._layout.num_items else -1

    def _calc_item_pose(self, context, output) -> None:
        index = self.target_index(context)
        point = self._layout.positions[index]  # (-1: the last item)
        output.SetFromVector(np.concatenate([point, self._quaternion]))

    def _calc_item_twist(self, context, output) -> None:
        output.SetFromVector(np.zeros(6))

    def _calc_target_index(self, context, output) -> None:
        output.SetFromVector([float(self.target_index(context))])

    def _calc_in_reach(self, context, output) -> None:
        output.SetFromVector([1.0 if self.target_index(context) >= 0 else 0.0])
