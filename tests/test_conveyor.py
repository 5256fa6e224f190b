"""Tests of the conveyor: the pure core and ConveyorTargetSource."""

import numpy as np
import pytest

from hjb_drake.apps.warehouse.config import ConveyorConfig
from hjb_drake.apps.warehouse.conveyor import (
    Belt,
    ConveyorTargetSource,
    conveyor_items,
    select_target,
)

# The default belt: from [-0.8, -1, 0] along +y, 2 m, 0.2 m/s, an item every
# 2 s (0.4 m apart), window 0.5..1.5 m, items 5 cm high.
BELT = Belt.from_config(ConveyorConfig())


def test_items_spawn_at_the_rate_and_advance_at_the_belt_speed():
    assert BELT.spacing == pytest.approx(0.4)
    assert BELT.capacity == 6
    indices, points = conveyor_items(BELT, 0.0)
    assert indices.tolist() == [0]
    assert np.allclose(points[0], [-0.8, -1.0, 0.05])
    indices, points = conveyor_items(BELT, 5.0)
    assert indices.tolist() == [0, 1, 2]
    # s_i = 0.2 (5 - 2 i).
    assert np.allclose(points[:, 1], -1.0 + 0.2 * (5.0 - 2.0 * indices))
    assert np.allclose(points[:, [0, 2]], [-0.8, 0.05])
    # Consecutive items 0.4 m apart.
    assert np.allclose(np.diff(points[:, 1]), -0.4)


def test_items_leave_at_the_end():
    # Item 0 reaches s = 2 m at t = 10 s and is gone just after.
    assert 0 in conveyor_items(BELT, 10.0)[0]
    indices, points = conveyor_items(BELT, 10.01)
    assert 0 not in indices and indices[0] == 1
    assert np.all(points[:, 1] <= 1.0 + 1e-12)
    # In steady state the belt holds length / spacing items.
    assert len(conveyor_items(BELT, 101.0)[0]) == 5


def test_max_items_and_lateral_offsets():
    belt = Belt.from_config(ConveyorConfig(max_items=2, lateral_offsets=[0.05, -0.05]))
    indices, points = conveyor_items(belt, 9.0)
    assert indices.tolist() == [0, 1]
    # up × (+y) = -x: offset +0.05 moves item 0 to x = -0.85.
    assert np.allclose(points[:, 0], [-0.85, -0.75])
    assert select_target(belt, 9.0, done_through=1).index == -1


def test_next_item_is_the_first_not_done_and_not_past_the_window():
    # t = 0: item 0 just spawned, upstream of the window.
    target = select_target(BELT, 0.0)
    assert (target.index, target.in_reach) == (0, False)
    assert np.allclose(target.velocity, [0.0, 0.2, 0.0])
    # t = 3: item 0 at s = 0.6, in the window.
    target = select_target(BELT, 3.0)
    assert (target.index, target.in_reach) == (0, True)
    assert np.allclose(target.grasp_point, [-0.8, -0.4, 0.05])
    # Marked done: item 1 (s = 0.2) is next, not yet in reach.
    target = select_target(BELT, 3.0, done_through=0)
    assert (target.index, target.in_reach) == (1, False)
    # t = 8: item 0 at s = 1.6 is past the window; item 1 (1.2) is next.
    assert select_target(BELT, 8.0).index == 1
    # An upcoming item (not on the belt yet) waits at the start, at rest.
    target = select_target(BELT, 1.0, done_through=0)
    assert target.index == 1 and not target.in_reach
    assert np.allclose(target.grasp_point, [-0.8, -1.0, 0.05])
    assert np.allclose(target.velocity, 0.0)


def test_invalid_config_is_rejected():
    with pytest.raises(ValueError, match="reach_window"):
        Belt.from_config(ConveyorConfig(reach_window=[1.0, 3.0]))
    with pytest.raises(ValueError, match="speed"):
        Belt.from_config(ConveyorConfig(speed=0.0))


def _outputs(system, context, t, done=None, approach=None):
    context.SetTime(t)
    if done is not None:
        system.GetInputPort("done_through").FixValue(context, [done])
    if approach is not None:
        system.GetInputPort("approach_height").FixValue(context, [approach])
    return {
        name: system.GetOutputPort(name).Eval(context)
        for name in [
            "desired_pose",
            "desired_twist",
            "item_pose",
            "target_index",
            "in_reach",
            "item_poses",
            "item_indices",
        ]
    }


def test_source_twist_is_the_belt_velocity_and_pose_advances():
    system = ConveyorTargetSource()
    context = system.CreateDefaultContext()
    a = _outputs(system, context, 3.0)
    b = _outputs(system, context, 3.5)
    assert np.allclose(a["desired_twist"], [0, 0.2, 0, 0, 0, 0])
    assert np.allclose(b["desired_pose"][:3] - a["desired_pose"][:3], [0, 0.1, 0])
    # The approach offset: 10 cm above the grasp point, tool pointing down.
    assert np.allclose(a["desired_pose"], [-0.8, -0.4, 0.15, 0, 1, 0, 0])
    assert np.allclose(a["item_pose"], [-0.8, -0.4, 0.05, 0, 1, 0, 0])
    assert a["target_index"][0] == 0 and a["in_reach"][0] == 1.0
    # The supervisor lowers the approach and marks the pick.
    c = _outputs(system, context, 3.0, done=0, approach=0.0)
    assert c["target_index"][0] == 1 and c["in_reach"][0] == 0.0
    assert np.allclose(c["desired_pose"][:3], c["item_pose"][:3])


def test_source_lists_every_item_on_the_belt_in_its_slot():
    system = ConveyorTargetSource()
    context = system.CreateDefaultContext()
    out = _outputs(system, context, 10.5)
    capacity = system.capacity
    indices = out["item_indices"]
    poses = out["item_poses"].reshape(capacity, 7)
    # Item 0 left at t = 10; items 1..5 ride, item i in slot i mod 6.
    assert sorted(indices[indices >= 0].tolist()) == [1, 2, 3, 4, 5]
    assert indices[0] == -1
    assert np.allclose(poses[0], [0, 0, 0, 1, 0, 0, 0])
    for slot in range(1, 6):
        s = 0.2 * (10.5 - 2.0 * slot)
        assert np.allclose(poses[slot][:3], [-0.8, -1.0 + s, 0.05])
