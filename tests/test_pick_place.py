"""The pick-and-place state machine alone (hjb_drake/warehouse/pick_place.py),
driven with synthetic observations: no Drake diagram."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hjb_drake.apps.warehouse import pick_place
from hjb_drake.apps.warehouse.config import SupervisorConfig
from hjb_drake.apps.warehouse.pick_place import (
    Observation,
    PickPlaceState,
    Plan,
    blend_to,
    grasp_ready,
    reference,
    step,
)

DOWN = np.diag([1.0, -1.0, -1.0])  # a 180° roll: the tool pointing down
ITEM = np.array([-0.8, 0.0, 0.05])


def _plan(**config) -> Plan:
    return Plan(
        config=SupervisorConfig(**config),
        grasp_rotation=DOWN,
        home=np.array([-0.8, 0.0, 0.3]),
        shoulder=np.array([0.0, 0.0, 0.13]),
        item_height=0.05,
        num_items=2,
        box_floor=np.array([-0.15, 0.8, 0.01]),
    )


def _observe(
    t,
    tool,
    *,
    item=ITEM,
    item_velocity=(0, 0, 0),
    tool_velocity=None,
    stale=False,
    index=0,
    in_reach=True,
    true_item=None,
) -> Observation:
    item_velocity = np.asarray(item_velocity, dtype=float)
    return Observation(
        t=t,
        tool_position=np.asarray(tool, dtype=float),
        tool_rotation=DOWN,
        tool_velocity=item_velocity
        if tool_velocity is None
        else np.asarray(tool_velocity),
        item_position=np.asarray(item, dtype=float),
        item_velocity=item_velocity,
        stale=stale,
        target_index=index,
        in_reach=in_reach,
        true_item_position=np.asarray(item if true_item is None else true_item, float),
    )


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-1, 1), min_size=3, max_size=3),
    st.lists(st.floats(-1, 1), min_size=3, max_size=3),
    st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3),
)
def test_blend_is_continuous_and_ends_on_the_moving_goal(start, goal, velocity):
    start, goal, velocity = (np.array(v) for v in (start, goal, velocity))
    blend = blend_to(start, goal, 1.0, speed=0.5)
    moving_goal = lambda t: goal + velocity * (t - 1.0)
    p0, v0 = blend.at(1.0, moving_goal(1.0), velocity)
    assert np.allclose(p0, start) and np.allclose(v0, 0.0)
    t_end = 1.0 + blend.duration
    p1, v1 = blend.at(t_end, moving_goal(t_end), velocity)
    assert np.allclose(p1, moving_goal(t_end)) and np.allclose(v1, velocity)
    # The velocity is the derivative of the position (central differences).
    for t in np.linspace(1.0, t_end, 7)[1:-1]:
        h = 1e-6
        numeric = (
            blend.at(t + h, moving_goal(t + h), velocity)[0]
            - blend.at(t - h, moving_goal(t - h), velocity)[0]
        ) / (2 * h)
        assert np.allclose(numeric, blend.at(t, moving_goal(t), velocity)[1], atol=1e-5)


def test_blend_peak_speed_to_a_fixed_goal_is_the_configured_speed():
    blend = blend_to([0, 0, 0], [0.6, 0, 0], 0.0, speed=0.4)
    speeds = [
        np.linalg.norm(blend.at(t, [0.6, 0, 0], np.zeros(3))[1])
        for t in np.linspace(0, blend.duration, 201)
    ]
    assert max(speeds) == pytest.approx(0.4, rel=1e-3)


def test_grasp_needs_position_orientation_and_relative_speed():
    plan = _plan()
    assert grasp_ready(_observe(0.0, ITEM + [0.009, 0, 0]), plan)
    assert not grasp_ready(_observe(0.0, ITEM + [0.011, 0, 0]), plan)
    moving = _observe(0.0, ITEM, item_velocity=[0.2, 0, 0], tool_velocity=[0.179, 0, 0])
    assert not grasp_ready(moving, plan)
    tilted = replace(
        _observe(0.0, ITEM),
        tool_rotation=DOWN
        @ np.array(
            [
                [1, 0, 0],
                [0, math.cos(0.1), -math.sin(0.1)],
                [0, math.sin(0.1), math.cos(0.1)],
            ]
        ),
    )  # 5.7° off
    assert not grasp_ready(tilted, plan)


def _drive(plan, until, *, state=None, tool=None, steps=5000, **observed):
    """Steps the machine with the tool exactly on its reference (an ideal
    tracker) until ``until(state)``; returns the state and the tool position.
    `observed` sets the observation's other fields (``_observe``)."""
    state = PickPlaceState() if state is None else state
    tool = plan.home.copy() if tool is None else np.asarray(tool, dtype=float)
    t = 0.0
    for _ in range(steps):
        state = step(state, _observe(t, tool, **observed), plan)
        if until(state):
            return state, tool
        tool, _ = reference(state, _observe(t, tool, **observed), plan)
        t += 0.008
    raise AssertionError(f"stuck in {state.phase}")


def test_a_grasp_on_target_lifts_the_item():
    plan = _plan()
    state, _ = _drive(plan, lambda s: s.phase not in ("wait", "approach", "descend"))
    assert state.phase == "lift" and state.carried == 0 and state.attempts == 1
    assert np.linalg.norm(state.grasp_offset) < 0.01


def test_a_missed_grasp_is_retried_then_skipped_with_the_reason():
    plan = _plan(max_grasp_attempts=2)
    # The perception is 3 cm off the true item: the cup closes on nothing.
    true_item = ITEM + [0.03, 0.0, 0.0]
    state, _ = _drive(plan, lambda s: s.records, true_item=true_item)
    (record,) = state.records
    assert record.outcome == "skipped" and record.grasp_attempts == 2
    assert "missed 2 grasps" in record.reason and "3.0 cm" in record.reason
    assert state.done_through == 0 and state.carried == -1


def test_an_item_that_leaves_the_window_is_skipped():
    plan = _plan()
    state = step(PickPlaceState(), _observe(0.0, plan.home), plan)
    assert state.phase == "approach" and state.item == 0
    # The source has moved on to item 1: item 0 passed the window's end.
    state = step(state, _observe(0.1, plan.home, index=1), plan)
    (record,) = state.records
    assert record.reason == "left the reachable window before it was grasped"
    assert state.done_through == 0 and state.phase in ("wait", "retreat")


def test_an_item_out_of_reach_is_skipped_at_once():
    plan = _plan()
    far = np.array([-1.6, 0.0, 0.05])
    state = step(PickPlaceState(), _observe(0.0, plan.home, item=far), plan)
    (record,) = state.records
    assert record.outcome == "skipped" and record.reason.startswith("out of reach")
    assert state.item == -1 and state.done_through == 0


def test_a_stale_estimate_stops_the_descent_and_a_long_one_skips():
    plan = _plan(max_stale_time=0.5)
    state, t = PickPlaceState(), 0.0
    state = step(state, _observe(t, plan.home), plan)
    state = replace(state, phase="descend", phase_start=t, blend=None)
    state = step(state, _observe(0.1, ITEM + [0, 0, 0.08], stale=True), plan)
    assert state.phase == "reacquire"
    # No grasp while stale, even on the item.
    state = step(state, _observe(0.3, ITEM, stale=True), plan)
    assert state.phase == "reacquire" and state.carried == -1
    # Fresh again: approach anew.
    fresh = step(state, _observe(0.4, ITEM + [0, 0, 0.1]), plan)
    assert fresh.phase == "approach"
    # Stale for max_stale_time: skipped.
    state = step(state, _observe(0.61, ITEM, stale=True), plan)
    (record,) = state.records
    assert record.reason == "camera lost the item for 0.5 s"


def test_placing_fills_the_box_slots_and_stacks():
    plan = _plan()
    slots = plan.config.box_slots
    first = plan.rest_position(0)
    assert np.allclose(first, plan.box_floor + [*slots[0], 0.05])
    above = plan.rest_position(len(slots))
    assert np.allclose(above, plan.box_floor + [*slots[0], 0.10])


def test_every_item_drawn_where_it_is():
    state = PickPlaceState(
        carried=1,
        grasp_offset=np.array([0.0, 0.0, -0.001]),
        placed=((0, np.array([1.0, 2.0, 3.0])),),
    )
    source = np.zeros((3, 3))
    positions = pick_place.item_positions(state, source, [0.5, 0.5, 0.5])
    assert np.allclose(positions[0], [1, 2, 3])
    assert np.allclose(positions[1], [0.5, 0.5, 0.499])
    assert np.allclose(positions[2], 0.0)


def test_done_once_every_item_is_done_and_home_is_reached():
    plan = _plan()
    state, tool = _drive(
        plan,
        lambda s: s.phase == "done",
        state=PickPlaceState(done_through=1),
        tool=[-0.5, 0.2, 0.3],
        steps=1000,
        index=-1,
        in_reach=False,
    )
    assert state.phase == "done"
    assert np.linalg.norm(tool - plan.home) < 0.02


def test_an_item_in_reach_never_seen_is_waited_for_then_skipped():
    plan = _plan(max_item_time=2.0)
    state = PickPlaceState()
    # Stale from the start (no frame has measured it): the arm waits.
    for t in (0.0, 1.0, 1.99):
        state = step(state, _observe(t, plan.home, stale=True), plan)
        assert state.phase == "wait" and not state.records
    # Seen at last before the limit would restart the wait.
    seen = step(state, _observe(1.995, plan.home), plan)
    assert seen.phase == "approach" and seen.item == 0
    state = step(state, _observe(2.0, plan.home, stale=True), plan)
    (record,) = state.records
    assert record.outcome == "skipped"
    assert record.reason == "not seen by the camera for 2 s in reach"
    assert state.done_through == 0


def test_items_the_source_passes_while_the_arm_waits_are_skipped():
    plan = _plan()
    # Item 0 never measured in reach; the source moves on to item 1 ...
    state = step(PickPlaceState(), _observe(0.0, plan.home, stale=True), plan)
    state = step(state, _observe(0.1, plan.home, index=1, stale=True), plan)
    (record,) = state.records
    assert record.index == 0 and record.outcome == "skipped"
    assert record.reason.startswith("left the reachable window while the arm waited")
    assert state.done_through == 0
    # ... then past the last one: every item has its record.
    state = step(state, _observe(0.2, plan.home, index=-1, stale=True), plan)
    assert [r.index for r in state.records] == [0, 1]
    assert state.done_through == 1
