"""``hjb_reach``: the closed-form UR IK, the goal supervisor, the law with its
joint goal, and the controller in closed loop on tasks the paper's law
does not finish."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
from helpers import plus_rounding
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.systems.analysis import Simulator

from hjb_drake.apps.episode.diagram import build_diagram
from hjb_drake.apps.episode.preflight import run_preflight
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import load_scenario
from hjb_drake.benchmark.episodes import Protocol, episode_scenario
from hjb_drake.control.avoid import AvoidanceConfig, hjb_avoid_velocity
from hjb_drake.control.avoid.law import JointGoal
from hjb_drake.control.configs import HjbConfig, HjbReachConfig
from hjb_drake.control.reach import (
    BRAKING_MARGIN,
    OBSTACLE_BRAKING_FLOOR,
    OBSTACLE_BRAKING_LEVER,
    RETREAT_GRADIENT_SCALE,
    Braking,
    GoalMemory,
    ReachCommand,
    braked_feedback,
    choose_goal,
    obstacle_braked_feedback,
    proximity_scale,
    slowed_feedback,
)
from hjb_drake.geometry.arm_spheres import make_arm_spheres
from hjb_drake.geometry.shapes import SphereShape, pack_obstacles
from hjb_drake.loading import ScenarioError
from hjb_drake.model.analytic_ik import (
    ALL_BRANCHES,
    Branch,
    UrArmIk,
    nearest_equivalent,
)
from hjb_drake.model.arm import make_arm_model
from hjb_drake.sim.run import simulate
from hjb_drake.task_space import pose_error


@pytest.fixture(scope="module")
def arm():
    return make_arm_model().kinematics()


@pytest.fixture(scope="module")
def ik(arm):
    return UrArmIk.from_kinematics(arm)


def _random_q(rng):
    return rng.uniform(-np.pi, np.pi, 6)


# ---------------------------------------------------------------------------
# Closed-form IK.


def test_ik_reads_the_ur10_parameters_off_the_model(ik):
    p = ik.parameters
    assert (p.d1, p.a2, p.a3, p.d4, p.d5) == (0.1273, -0.612, -0.5723, 0.163941, 0.1157)
    assert p.d6 == pytest.approx(0.0922, abs=1e-12)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-math.pi, math.pi), min_size=6, max_size=6))
def test_every_solution_reaches_the_pose_and_its_own_branch_gives_q_back(ik, arm, q):
    q = np.array(q)
    X = arm.pose(q)
    candidates = ik.candidates(X, q)
    branches = [c.branch for c in candidates]
    assert len(set(branches)) == len(branches)
    for candidate in candidates:
        # (1e-12 away from singularities; acos near ±1 turns rounding into
        # ~2e-8 rad at an exact one, e.g. q = 0.)
        assert np.abs(pose_error(arm.pose(candidate.q), X)).max() < 1e-7
    # Off the wrist singularity (q4, q6 unique) and the stretched elbow
    # (where acos near ±1 turns rounding into ~1e-7 rad), q itself.
    if abs(math.sin(q[4])) > 1e-3 and abs(math.sin(q[2])) > 1e-3:
        solved = ik.solve(X, ik.branch(q), q)
        assert solved is not None
        np.testing.assert_allclose(solved, q, atol=1e-7)


def test_ik_takes_the_tool_offset(arm):
    tool = make_arm_model().kinematics(p_TE=(0.0, 0.02, 0.15))
    ik = UrArmIk.from_kinematics(tool)
    q = np.array([0.4, -1.2, 1.4, -0.9, 1.1, 0.3])
    solved = ik.solve(tool.pose(q), ik.branch(q), q)
    np.testing.assert_allclose(solved, q, atol=1e-9)


def test_a_pose_out_of_reach_has_no_solution(ik, arm):
    X = arm.pose(np.zeros(6)).copy()
    X[:3] = [3.0, 0.0, 0.5]  # 3 m away: the UR10 reaches 1.3 m
    assert ik.candidates(X, np.zeros(6)) == []
    assert all(ik.solve(X, b, np.zeros(6)) is None for b in ALL_BRANCHES)


def test_an_arm_of_another_shape_is_refused(arm):
    class SevenJoints:
        num_positions = 7

    with pytest.raises(ValueError, match="six-joint UR-type"):
        UrArmIk.from_kinematics(SevenJoints())


def test_the_wrapped_solution_is_nearest_the_reference_inside_the_limits():
    lower, upper = np.full(2, -2 * np.pi), np.full(2, 2 * np.pi)
    q = np.array([3.0, -3.0])
    np.testing.assert_allclose(
        nearest_equivalent(q, [-3.0, 3.2], lower, upper),
        [3.0 - 2 * np.pi, -3.0 + 2 * np.pi],
    )
    # The nearest turn past a limit steps back inside.
    np.testing.assert_allclose(
        nearest_equivalent([6.0, 0.0], [12.0, 0.0], lower, upper), [6.0, 0.0]
    )
    assert nearest_equivalent([4.0], [0.0], [-1.0], [1.0]) is None


# ---------------------------------------------------------------------------
# The supervisor.


def _pose_and_start(arm):
    q_goal = np.array([0.5, -1.3, 1.6, -1.0, 1.2, 0.2])
    q_start = np.array([-0.3, -1.8, 1.0, -1.4, 1.5, -0.6])
    return arm.pose(q_goal), q_goal, q_start


def test_a_fixed_target_keeps_its_goal_and_a_jump_chooses_nearest_the_arm(ik, arm):
    X, _, q_start = _pose_and_start(arm)
    first = choose_goal(ik, X, q_start, GoalMemory())
    nearest = ik.nearest(X, q_start)
    np.testing.assert_array_equal(first.q, nearest.q)
    assert first.reselections == 1
    assert choose_goal(ik, X, q_start + 0.1, first) is first
    # A new target 20 cm away: chosen again from the arm.
    X_far = X.copy()
    X_far[0] += 0.2
    second = choose_goal(ik, X_far, q_start, first)
    assert second.reselections == 2
    assert np.abs(pose_error(arm.pose(second.q), X_far)).max() < 1e-8


def test_a_target_moving_continuously_is_followed_on_one_branch(ik, arm):
    X, q_goal, _ = _pose_and_start(arm)
    memory = choose_goal(ik, X, q_goal, GoalMemory())
    branch = memory.branch
    for k in range(1, 50):
        X_k = X.copy()
        X_k[:3] += 0.002 * k * np.array([1.0, -0.5, 0.3])
        memory = choose_goal(ik, X_k, q_goal, memory)
        assert memory.branch == branch
        assert np.abs(pose_error(arm.pose(memory.q), X_k)).max() < 1e-8
    assert memory.reselections == 1


def test_a_stall_gives_up_the_branch_and_ramps_to_another(ik, arm):
    X, _, q_start = _pose_and_start(arm)
    memory = choose_goal(ik, X, q_start, GoalMemory())
    switched = choose_goal(ik, X, q_start, memory, stalled=True, t=2.0)
    assert switched.branch != memory.branch
    assert switched.excluded == (memory.branch,)
    assert switched.switches == 1
    # The pull moves from the old goal to the new one, C¹, in 0.5 s.
    np.testing.assert_array_equal(switched.pull(2.0, 0.5), memory.q)
    np.testing.assert_array_equal(switched.pull(2.5, 0.5), switched.q)
    halfway = switched.pull(2.25, 0.5)
    np.testing.assert_allclose(halfway, 0.5 * (memory.q + switched.q))
    # Every branch given up: the goal stays.
    exhausted = switched._replace(excluded=tuple(ALL_BRANCHES))
    assert choose_goal(ik, X, q_start, exhausted, stalled=True) is exhausted


def test_the_goal_prefers_a_solution_clear_of_the_obstacles(ik, arm):
    X, _, q_start = _pose_and_start(arm)
    nearest = ik.nearest(X, q_start)

    # A clearance function under which the nearest solution is in contact.
    def clearance(q):
        return -0.05 if np.allclose(q, nearest.q) else 0.5

    chosen = choose_goal(
        ik, X, q_start, GoalMemory(), clearance=clearance, clear_distance=0.1
    )
    assert chosen.branch != nearest.branch


# ---------------------------------------------------------------------------
# The law.


@pytest.fixture(scope="module")
def spheres():
    return make_arm_spheres()


def _law_inputs(arm, seed):
    rng = np.random.default_rng(seed)
    q = _random_q(rng)
    X, J = arm.pose_and_jacobian(q)
    X_r = arm.pose(q + rng.normal(0.0, 0.4, 6))
    return q, J, pose_error(X, X_r), rng.normal(0.0, 1.0, 6)


@pytest.mark.parametrize("seed", range(20))
def test_the_joint_goal_keeps_the_hjb_identity_and_descends(arm, spheres, seed):
    q, J, e, q_goal = _law_inputs(arm, seed)
    Q = np.array([100.0] * 3 + [10.0] * 3)
    R = np.array([0.5] * 3 + [1.0] * 3)
    weights = np.full(6, 10.0)
    obstacle = SphereShape(
        center=list(spheres.at(q).centers[8] + [0.0, 0.0, 0.12]), radius=0.05
    )
    command = hjb_avoid_velocity(
        J,
        e,
        Q,
        R,
        q=q,
        spheres=spheres.at(q),
        obstacles=pack_obstacles([obstacle]),
        position_limits=arm.position_limits(),
        # (No goal fade: its pull on the cost is along JᵀQe.)
        config=AvoidanceConfig(escape=False, goal_fade_radius=0.0),
        joint_goal=JointGoal(q_goal, weights, 0.0),
    )
    assert command.cost > 0.0  # (the obstacle is in play: the identity with C)
    u = command.feedback_unguarded
    e_q = q - q_goal
    state_cost = float(e @ (Q * e)) + float(e_q @ (weights * e_q)) + command.cost
    assert float(u @ (R * u)) == pytest.approx(state_cost, rel=1e-9)
    # β = 0: the pose part leaves the gradient; P falls along u.
    np.testing.assert_allclose(
        command.gradient, weights * e_q + command.cost_gradient, rtol=1e-12, atol=1e-12
    )
    assert float(command.gradient @ u) <= 0.0


def test_the_proximity_slow_down_is_continuous_and_bounded():
    d = np.linspace(-0.05, 0.3, 3501)
    s = np.array([proximity_scale(x, 0.2, 0.01, 0.3) for x in d])
    assert s.min() == pytest.approx(0.3) and s.max() == 1.0
    assert np.all(np.diff(s) >= 0.0)
    assert np.abs(np.diff(s)).max() < 1e-3  # no jump at 1e-4 m steps
    assert proximity_scale(0.05, 0.2, 0.01, 1.0) == 1.0


def test_the_slow_down_keeps_a_retreat_from_a_strongly_pushing_moving_obstacle():
    R = np.array([0.5] * 3 + [1.0] * 3)
    # ∇C_moving far above RETREAT_GRADIENT_SCALE: the retreat is kept
    # (almost) whole.
    gradient = np.array([1000.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    away = np.array([-2.0, 1.0, 0.0, 0.0, 0.0, 0.0])  # lowers C_moving
    slowed = slowed_feedback(away, gradient, R, 0.3)
    assert slowed[0] == pytest.approx(away[0], rel=1e-4)  # the retreat kept
    assert slowed[1] == pytest.approx(0.3 * away[1])  # the rest slowed
    towards = -away
    np.testing.assert_allclose(
        slowed_feedback(towards, gradient, R, 0.3), 0.3 * towards
    )
    np.testing.assert_allclose(slowed_feedback(away, np.zeros(6), R, 0.3), 0.3 * away)


def test_the_kept_retreat_is_continuous_where_the_moving_gradient_turns():
    # The crossing sphere passing a link: ∇C_moving shrinks through zero
    # while its direction turns by 90°. Kept on the unit direction, the
    # retreat jumped from one direction to the other in one step; kept in
    # proportion to the gradient's strength it fades out and in.
    R = np.array([0.5] * 3 + [1.0] * 3)
    feedback = np.array([-3.0, -3.0, 1.0, 0.5, 0.0, 0.0])
    a = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    b = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0])
    s = np.linspace(-1.0, 1.0, 2001)  # the gradient goes a·|s| → b·s
    slowed = np.array(
        [
            slowed_feedback(feedback, (-x * a if x < 0 else x * b) * 0.5, R, 0.3)
            for x in s
        ]
    )
    steps = np.abs(np.diff(slowed, axis=0)).max(axis=1)
    assert steps.max() < 1e-3  # no jump over 1e-3 steps in the gradient
    # With no gradient the feedback is slowed whole; with a strong one the
    # retreat is kept.
    np.testing.assert_allclose(slowed[1000], 0.3 * feedback)
    strong = 100.0 * RETREAT_GRADIENT_SCALE * b
    assert slowed_feedback(feedback, strong, R, 0.3)[1] == pytest.approx(
        feedback[1], rel=1e-3
    )


# ---------------------------------------------------------------------------
# Closed loop: tasks of the benchmark's set (seed 2024) the paper's law does
# not finish in 10 s.

# Measured: the paper's law ends t00s2 at RMS 0.084 (a kinematic local
# minimum) and t05s3 at 0.41.
HARD = ("t00s2", "t05s3")


@pytest.fixture(scope="module")
def task_set():
    from hjb_drake.benchmark.tasks import SamplingConfig, generate_task_set

    return generate_task_set(
        make_arm_model().kinematics(), make_arm_spheres(), SamplingConfig()
    )


def _task(task_set, case, task_id):
    tasks = task_set.case(case)
    index = [t.task_id for t in tasks].index(task_id)
    return index, tasks[index]


@pytest.mark.parametrize("task_id", HARD)
def test_hjb_reach_finishes_what_the_paper_law_does_not(task_set, task_id):
    index, task = _task(task_set, "regulation", task_id)
    finals = {}
    for name, config in (("hjb", HjbConfig()), ("hjb_reach", HjbReachConfig())):
        scenario = episode_scenario("regulation", task, index, 0, Protocol(), config)
        result = run_scenario(scenario, stop_when_settled=0.5)
        finals[name] = (result.converged, result.final_rms_error)
    assert not finals["hjb"][0] and finals["hjb"][1] > 1e-2
    assert finals["hjb_reach"][0] and finals["hjb_reach"][1] < 1e-3


@pytest.mark.parametrize("gain", [1.0, 0.35])
def test_behind_the_stage_the_braking_cap_is_a_speed_whatever_the_gain(task_set, gain):
    # The braking cap was applied before the saturation's scale and so
    # scaled by it: the larger the gain, the slower the arm behind the stage
    # (t01s1 at gain 1: RMS error 0.88 at 1 s, 1.3 at 10 s; 78 % of the
    # avoidance benchmark's obstacle-free tasks converged at default gains).
    index, task = _task(task_set, "regulation", "t01s1")
    protocol = Protocol(command_stage=True)
    scenario = episode_scenario(
        "regulation", task, index, 0, protocol, HjbReachConfig(gain=gain)
    )
    result = run_scenario(scenario, stop_when_settled=0.5)
    assert result.converged and result.convergence_time < 7.0


def test_behind_the_stage_the_arm_brakes_for_the_obstacle(task_set):
    # Table I's t14s0 with the midway sphere: behind the stage, without
    # the obstacle braking cap, the arm kept its speed while the law turned
    # and ran 7 cm into the sphere.
    index, task = _task(task_set, "regulation_obstacle", "t14s0")
    scenario = episode_scenario(
        "regulation_obstacle",
        task,
        index,
        0,
        Protocol(command_stage=True),
        HjbReachConfig(gain=0.35),
    )
    result = run_scenario(scenario, stop_when_settled=0.5)
    assert result.min_clearance > 0.01
    assert result.converged


def test_behind_the_stage_an_arm_in_contact_still_leaves_it(scenarios_file):
    # regulation_obstacle_clear_goal starts 0.9 mm inside the sphere: a
    # braking cap falling to zero in contact froze the arm there.

    scenario = load_scenario(scenarios_file, "regulation_obstacle_clear_goal")
    scenario.plant.mode = "kinematic"
    scenario.command_stage.enabled = True
    result = run_scenario(scenario)
    assert result.clearance[0] < 0.0
    assert result.converged


def test_the_obstacle_braking_cap_is_the_stopping_speed():
    u = np.array([3.0, 0.0, 4.0, 0.0, 0.0, 0.0])
    assert obstacle_braked_feedback(u, math.inf, 1.4) is u
    d, a = 0.05, 1.4
    capped = obstacle_braked_feedback(u, d, a)
    cap = BRAKING_MARGIN * math.sqrt(2 * a * d / OBSTACLE_BRAKING_LEVER)
    assert np.linalg.norm(capped) == pytest.approx(cap)
    assert np.allclose(capped / np.linalg.norm(capped), u / 5.0)
    # In contact, the cap is the floor's: the arm can still leave.
    floor = obstacle_braked_feedback(u, -0.01, a)
    assert np.linalg.norm(floor) == pytest.approx(
        BRAKING_MARGIN
        * math.sqrt(2 * a * OBSTACLE_BRAKING_FLOOR / OBSTACLE_BRAKING_LEVER)
    )
    slow = 0.1 * u / np.linalg.norm(u)
    assert obstacle_braked_feedback(slow, d, a) is slow


def test_the_braking_caps_leave_a_retreat_alone():
    # Behind the stage, 5 mm from a crossing sphere: the part of the
    # feedback that retreats from it is sent whole; the part that does not
    # is capped (obstacle cap, then the goal's).
    R = np.array([0.5] * 3 + [1.0] * 3)
    push = np.array([100.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # ∇C, far above g₀
    braking = Braking(joint_error=np.full(6, 0.001), acceleration=1.4, R=R)
    # (What the caps read of the hjb_avoid command.)
    crossing = SimpleNamespace(
        min_clearance=0.005, obstacle_cost_gradient=push, moving_cost_gradient=push
    )
    away = np.array([-2.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    sideways = np.array([0.0, 2.0, 0.0, 0.0, 0.0, 0.0])

    def sent(feedback, avoid=crossing):
        command = ReachCommand(avoid, np.zeros(6), 1.0, feedback, braking)
        return command.sent_feedback(1.0)

    assert sent(away)[0] == pytest.approx(away[0], rel=1e-3)
    goal_cap = BRAKING_MARGIN * math.sqrt(2 * 1.4 * np.linalg.norm(np.full(6, 0.001)))
    assert np.linalg.norm(sent(sideways)) == pytest.approx(goal_cap)
    both = sent(away + sideways)
    assert both[0] == pytest.approx(away[0], rel=1e-3)
    assert abs(both[1]) == pytest.approx(goal_cap, rel=1e-3)
    # A static obstacle's retreat is left alone by its own cap, not by the
    # goal's.
    static = SimpleNamespace(**{**vars(crossing), "moving_cost_gradient": np.zeros(6)})
    assert np.linalg.norm(sent(away, static)) == pytest.approx(goal_cap)


@pytest.mark.parametrize("task_id", ["t05s3", "t24s0"])
def test_behind_the_stage_the_arm_gets_out_of_the_crossing_spheres_way(
    task_set, task_id
):
    # Seed 2024's crossing sphere behind the stage: with the braking caps
    # on the retreat too, the arm was held at 0.17-0.4 rad/s in the
    # sphere's way (t05s3 1.8 cm, t24s0 3.8 cm inside it).
    case = "regulation_obstacle_moving"
    index, task = _task(task_set, case, task_id)
    scenario = episode_scenario(
        case, task, index, 0, Protocol(command_stage=True), HjbReachConfig()
    )
    result = run_scenario(scenario, stop_when_settled=0.5)
    assert result.min_clearance > 0.0
    assert result.converged


@pytest.mark.parametrize("case", ["regulation_obstacle", "regulation_obstacle_moving"])
def test_hjb_reach_goes_round_the_midway_sphere(task_set, case):
    index, task = _task(task_set, case, HARD[0])
    scenario = episode_scenario(case, task, index, 0, Protocol(), HjbReachConfig())
    result = run_scenario(scenario, stop_when_settled=0.5)
    assert result.converged
    assert result.min_clearance >= 0.01
    assert result.controller_status.startswith("hjb_reach: ended")


def test_the_command_stays_inside_the_velocity_limits(task_set):
    index, task = _task(task_set, "regulation", HARD[1])
    scenario = episode_scenario(
        "regulation", task, index, 0, Protocol(), HjbReachConfig()
    )
    result = run_scenario(scenario)
    limits = make_arm_model().kinematics().velocity_limits()
    assert np.all(np.abs(result.u) <= plus_rounding(limits))


@pytest.mark.parametrize(
    "field, value",
    [
        ("joint_weight", -1.0),
        ("pose_weight", 1.5),
        ("proximity_floor", 0.0),
        ("proximity_distance", 0.0),
        ("switch_ramp_time", -0.1),
        ("joint_q_diag", [1.0, 2.0]),
    ],
)
def test_bad_reach_fields_name_the_field(field, value):
    from hjb_drake.control.configs import validate_any_controller

    config = HjbReachConfig()
    setattr(config, field, value)
    with pytest.raises(ScenarioError, match=f"controller.{field}"):
        validate_any_controller(config)


def test_branch_names_read_as_signs():
    assert str(Branch(1, -1, 1)) == "shoulder +, elbow -, wrist +"


def test_behind_a_command_stage_the_feedback_can_brake_at_the_goal():
    u = np.array([2.0, -1.0, 0.5, 0.0, 0.0, 0.0])
    e_q = np.array([0.02, 0.0, 0.0, 0.0, 0.0, 0.0])
    capped = braked_feedback(u, e_q, 1.4)
    cap = BRAKING_MARGIN * math.sqrt(2.0 * 1.4 * 0.02)
    assert np.linalg.norm(capped) == pytest.approx(cap)
    np.testing.assert_allclose(capped / np.linalg.norm(capped), u / np.linalg.norm(u))
    slow = 0.01 * u
    assert braked_feedback(slow, e_q, 1.4) is slow


def test_hjb_reach_tracks_the_circle_behind_the_default_command_stage(scenarios_file):

    scenario = load_scenario(scenarios_file, "tracking_circle")
    assert scenario.command_stage.is_on(scenario.plant)
    result = run_scenario(scenario)
    # (Without the braking cap it swung to 0.5 m of error and never converged.)
    assert result.converged and result.convergence_time < 3.0
    assert np.max(np.linalg.norm(result.e[result.times >= 3.0, :3], axis=1)) < 1e-3


def test_a_copied_context_shares_the_memory_and_runs_on_alone(scenarios_file):
    # hjb_reach's memory is never changed in place, so a copy of the state
    # (Drake's, at every unrestricted update, or a context's Clone) shares it
    # rather than deep-copying it; a run from the copy leaves the original's
    # memory as it was and both go on to the same commands.
    scenario = load_scenario(scenarios_file, "regulation_obstacle")
    scenario.plant.mode = "kinematic"
    assert isinstance(scenario.controller, HjbReachConfig)
    hjb = build_diagram(scenario)
    period = scenario.control_period
    run = simulate(
        hjb.diagram,
        hjb.station,
        run_preflight(scenario).q0,
        duration=0.4,
        period=period,
    )
    original = run.simulator.get_context()
    copy = original.Clone()
    controller = hjb.controller

    def memory(root):
        return controller.memory(controller.GetMyContextFromRoot(root))

    def command(root):
        context = controller.GetMyContextFromRoot(root)
        return controller.GetOutputPort("velocity_command").Eval(context).copy()

    before = memory(original)
    assert memory(copy) is before
    alone = Simulator(hjb.diagram, copy)
    alone.AdvanceTo(1.0)
    assert memory(original) is before
    assert memory(copy) is not before
    run.simulator.AdvanceTo(1.0)
    # (To rounding: the second simulator integrates from the copy in other
    # steps.)
    assert np.allclose(command(original), command(copy), rtol=0, atol=1e-9)
    assert memory(original).goal.switches == memory(copy).goal.switches
