"""The RRT + KDL baseline: KDL-style IK, OMPL RRT-Connect, the follower."""

import numpy as np
import pytest
from helpers import assert_equal_to_rounding
from helpers import kinematic_scenario as _scenario

from hjb_drake.apps.episode.diagram import build_diagram
from hjb_drake.apps.episode.preflight import run_preflight
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import pose_vector
from hjb_drake.control.baselines import planning
from hjb_drake.control.baselines.planning import (
    ClearanceCheck,
    SphereChain,
    densify_path,
    kdl_newton_raphson_ik,
    solve_goal_configuration,
    time_parameterize,
    truncated_pseudoinverse,
)
from hjb_drake.control.baselines.rrt_kdl import (
    RrtKdlConfig,
    make_controller,
    rrt_connect_path,
)
from hjb_drake.sim.configs import SphereObstacle
from hjb_drake.task_space import pose_error

# regulation_obstacle with its obstacle moved to where the straight joint
# line from start to goal passes through it, while start and goal keep more
# than 4 cm of clearance.
BLOCKING_OBSTACLE = SphereObstacle(
    name="blocking", center=[-0.175, -0.2, 0.175], radius=0.05
)


def _blocked_regulation(scenarios_file, kinematics):
    """regulation_obstacle with BLOCKING_OBSTACLE: (scenario, start q0,
    target pose X_r)."""
    scenario = _scenario(scenarios_file, "regulation_obstacle")
    scenario.obstacles = [BLOCKING_OBSTACLE]
    q0 = run_preflight(scenario, kinematics).q0
    return scenario, q0, pose_vector(scenario.target.pose, "target")


def _run(scenario, config=None):
    config = config or RrtKdlConfig()
    return run_scenario(
        scenario,
        controller_factory=lambda c: make_controller(
            config, c.kinematics, c.obstacles, c.spheres
        ),
    )


def _scene_graph_clearance(scenario):
    """q -> the observer's SceneGraph whole-arm clearance at q."""
    hjb = build_diagram(scenario)
    context = hjb.diagram.CreateDefaultContext()
    observer_context = hjb.observer.GetMyContextFromRoot(context)
    port = hjb.observer.GetOutputPort("arm_clearance")

    def clearance(q):
        hjb.station.set_initial_positions(hjb.diagram, context, q)
        return float(port.Eval(observer_context)[0])

    return clearance


def test_converges_on_regulation(scenarios_file):
    result = _run(_scenario(scenarios_file, "regulation"))
    assert result.converged
    assert result.convergence_time < 5.0
    assert result.final_sign_flips == 0
    assert np.max(np.abs(result.u[-10:])) < 1e-6
    assert not np.any(result.fault)


def test_tracks_slow_circle(scenarios_file):
    scenario = _scenario(scenarios_file, "tracking_circle", duration=4.0)
    scenario.target.angular_speed = 0.5
    result = _run(scenario)
    position_error = np.linalg.norm(result.e[:, :3], axis=1)
    assert np.max(position_error[result.times >= 3.0]) < 5e-3


def test_regulation_obstacle_reports_clearance(scenarios_file):
    # The goal configuration itself touches the obstacle (-5.2 mm by
    # SceneGraph, -4.6 mm by the spheres), so the plan is kept no deeper than
    # the goal near it; the straight line would go 3 cm deep.
    result = _run(_scenario(scenarios_file, "regulation_obstacle"))
    assert np.isfinite(result.min_clearance)
    assert result.min_clearance > -0.012
    assert result.converged


def test_plan_is_collision_free_where_the_straight_line_collides(
    scenarios_file, kinematics, spheres
):
    scenario, q0, X_r = _blocked_regulation(scenarios_file, kinematics)
    config = RrtKdlConfig()
    controller = make_controller(config, kinematics, scenario.obstacles, spheres)
    plan = controller.plan_motion(q0, X_r)
    assert plan.ik.converged and plan.status.startswith("Exact")
    np.testing.assert_allclose(plan.path.start, q0)
    np.testing.assert_allclose(plan.path.end, plan.q_goal)

    scene_graph_clearance = _scene_graph_clearance(scenario)
    chain = SphereChain(kinematics.plant, spheres, scenario.obstacles)
    straight = densify_path(np.array([q0, plan.q_goal]), 0.01)
    assert chain.min_clearance(straight).min() < -0.02
    assert min(scene_graph_clearance(q) for q in straight) < -0.02

    times = np.arange(0.0, plan.path.duration + 0.002, 0.002)
    planned = plan.path.sample(times)
    sphere_clearance = np.array(
        [
            spheres.clearances(q, [BLOCKING_OBSTACLE.center], [0.05]).min()
            for q in planned
        ]
    )
    # Checked every 5 mrad along each edge with a 2 cm margin.
    assert sphere_clearance.min() > config.clearance_margin - 0.005
    assert min(scene_graph_clearance(q) for q in planned) > 0.005

    # Timed within the (gain-scaled) velocity limits.
    velocities = np.diff(planned, axis=0) / 0.002
    assert np.all(np.abs(velocities) <= controller.path_velocity_limits * 1.001)


def test_kdl_ik_reaches_a_reachable_pose_and_reports_an_unreachable_one(kinematics):
    q_true = np.array([0.4, -1.2, 1.5, -1.0, -1.4, 0.3])
    X_r = kinematics.pose(q_true)
    seed = q_true + np.array([0.2, -0.15, 0.2, 0.1, -0.2, 0.15])
    result = kdl_newton_raphson_ik(kinematics.pose_and_jacobian, X_r, seed)
    assert result.converged and result.iterations < 100
    assert np.all(np.abs(result.twist_error) < 1e-6)
    assert np.all(np.abs(pose_error(kinematics.pose(result.q), X_r)) < 1e-6)

    unreachable = X_r.copy()
    unreachable[:3] = [2.5, 0.0, 0.5]  # the UR10 reaches 1.3 m
    failed = kdl_newton_raphson_ik(kinematics.pose_and_jacobian, unreachable, seed)
    assert not failed.converged and failed.iterations == 100
    assert not solve_goal_configuration(kinematics, unreachable, seed).converged


def test_goal_configuration_is_inside_the_limits_and_near_the_start(kinematics):
    q0 = np.array([0.4, -1.2, 1.5, -1.0, -1.4, 0.3])
    q_far = q0 + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 4 * np.pi])  # same pose
    result = solve_goal_configuration(kinematics, kinematics.pose(q_far), q0)
    assert result.converged
    lower, upper = kinematics.position_limits()
    assert np.all(result.q >= lower) and np.all(result.q <= upper)
    np.testing.assert_allclose(result.q, q0, atol=1e-5)


def test_truncated_pseudoinverse_drops_small_singular_values():
    J = np.diag([2.0, 1.0, 1e-6, 0.5, 0.5, 0.5])
    # The dropped direction is 0 up to the rounding of the SVD's vectors.
    assert_equal_to_rounding(
        np.diag(truncated_pseudoinverse(J)), [0.5, 1.0, 0.0, 2.0, 2.0, 2.0]
    )


def test_sphere_chain_matches_arm_spheres(kinematics, spheres):
    chain = SphereChain(kinematics.plant, spheres, [BLOCKING_OBSTACLE])
    rng = np.random.default_rng(3)
    Q = rng.uniform(-3.0, 3.0, (10, 6))
    expected = np.array([spheres.centers(q) for q in Q])
    np.testing.assert_allclose(chain.centers(Q), expected, atol=1e-12)
    np.testing.assert_allclose(chain.centers(Q[:1]), expected[:1], atol=1e-12)
    clearances = np.array(
        [spheres.clearances(q, [BLOCKING_OBSTACLE.center], [0.05])[:, 0] for q in Q]
    )
    np.testing.assert_allclose(chain.sphere_clearances(Q), clearances, atol=1e-12)


def test_one_configurations_clearance_is_the_batchs_bit_for_bit(kinematics, spheres):
    # The planner's validity check takes min_clearance_at; the figures and
    # the plan depend on it giving min_clearance's number exactly.
    obstacles = [
        BLOCKING_OBSTACLE,
        SphereObstacle(name="second", center=[0.4, 0.3, 0.5], radius=0.1),
    ]
    chain = SphereChain(kinematics.plant, spheres, obstacles)
    rng = np.random.default_rng(11)
    for q in rng.uniform(-3.0, 3.0, (200, 6)):
        assert chain.min_clearance_at(q) == chain.min_clearance(q)[0]
        assert chain.min_clearance_at(q) == chain.sphere_clearances(q).min()
    # Inside an obstacle the clearance is negative.
    q = np.zeros(6)
    inside = SphereObstacle(
        name="inside", center=spheres.centers(q)[3].tolist(), radius=0.05
    )
    assert SphereChain(kinematics.plant, spheres, [inside]).min_clearance_at(q) < 0.0
    assert SphereChain(kinematics.plant, spheres, []).min_clearance_at(q) == np.inf


def test_no_sphere_moves_farther_than_its_joint_reach_allows(kinematics, spheres):
    chain = SphereChain(kinematics.plant, spheres, [BLOCKING_OBSTACLE])
    reach = chain.joint_reach
    rng = np.random.default_rng(5)
    # The base's spheres move with no joint; about the base joint the arm
    # reaches out more than a metre.
    assert (reach.max(axis=1) == 0.0).any() and reach[:, 0].max() > 1.0
    tightest = 0.0
    for _ in range(300):
        q = rng.uniform(-3.0, 3.0, 6)
        dq = rng.normal(0.0, 10.0 ** rng.uniform(-3.0, 0.0), 6)
        moved = np.linalg.norm(spheres.centers(q + dq) - spheres.centers(q), axis=1)
        bound = reach @ np.abs(dq)
        assert (moved <= bound + 1e-12).all()
        tightest = max(tightest, float((moved / np.maximum(bound, 1e-300)).max()))
    # A bound, not a loose guess: some displacement comes near it.
    assert tightest > 0.5


def test_clearance_check_gives_the_computed_verdict(kinematics, spheres):
    chain = SphereChain(kinematics.plant, spheres, [BLOCKING_OBSTACLE])
    rng = np.random.default_rng(8)
    q = np.zeros(6)
    check = ClearanceCheck(chain, q)
    for step in range(3000):
        # Mostly small steps (an edge), some jumps (a new sample); floors
        # near the clearance itself as well as far from it.
        q = q + rng.normal(0.0, 0.3 if step % 50 == 0 else 0.005, 6)
        clearance = chain.min_clearance_at(q)
        for floor in (0.02, clearance, clearance - 1e-12, clearance + 0.01):
            assert check(q, floor) == (clearance >= floor)
    assert check.bounded > 0 and check.computed > 0


def test_a_sphere_groups_rows_are_a_slice_only_when_consecutive():
    centers = np.arange(18.0).reshape(6, 3)
    for indices in ([2, 3, 4], [1, 3], [5]):
        rows = planning._rows(np.array(indices))
        assert isinstance(rows, slice) == (indices != [1, 3])
        np.testing.assert_array_equal(centers[rows], centers[indices])


def test_time_law_respects_limits_and_rests_at_both_ends():
    waypoints = np.array([[0.0, 0.0], [1.0, 0.2], [1.2, 1.0]])
    v, a = np.array([0.5, 0.8]), np.array([1.0, 2.0])
    path = time_parameterize(waypoints, v, a, max_step=0.01)
    # (The first waypoint is the origin: a tolerance on the path's scale.)
    assert_equal_to_rounding(
        path.sample(0.0), waypoints[0], scale=np.abs(waypoints).max()
    )
    np.testing.assert_allclose(path.sample(path.duration), waypoints[-1])
    assert path.speeds[0] == 0.0 and path.speeds[-1] == 0.0
    t = np.arange(0.0, path.duration, 1e-3)
    velocity = np.diff(path.sample(t), axis=0) / 1e-3
    assert np.all(np.abs(velocity) <= v * 1.001)
    # Half the gain-1 limits (gain 0.5) takes twice as long.
    slow = time_parameterize(waypoints, 0.5 * v, 0.25 * a, max_step=0.01)
    assert slow.duration == pytest.approx(2.0 * path.duration, rel=1e-9)


def test_a_path_sampled_at_one_time_gives_the_batchs_numbers_bit_for_bit():
    # (The follower samples one time at a time, in Python floats; a batch of
    # times goes through numpy. Every segment, both ends, a vertex, a
    # repeated vertex (a zero-length segment) and times outside the path.)
    rng = np.random.default_rng(7)
    waypoints = np.cumsum(rng.normal(size=(6, 6)), axis=0)
    waypoints[3] = waypoints[2]
    path = time_parameterize(waypoints, np.full(6, 0.7), np.full(6, 1.5), max_step=0.05)
    times = np.concatenate(
        [[-1.0, 0.0, path.duration, path.duration + 1.0], path.times[1:-1]]
    )
    times = np.concatenate([times, rng.uniform(0.0, path.duration, 200)])
    batch = path.sample(times)
    for t, q in zip(times, batch, strict=True):
        np.testing.assert_array_equal(path.sample(float(t)), q)
        np.testing.assert_array_equal(path.sample(np.float64(t)), q)
    assert path.sample(0.5).shape == (6,)


def test_planning_is_deterministic_for_a_seed(scenarios_file, kinematics, spheres):
    scenario, q0, X_r = _blocked_regulation(scenarios_file, kinematics)
    plans = [
        make_controller(
            RrtKdlConfig(seed=7), kinematics, scenario.obstacles, spheres
        ).plan_motion(q0, X_r)
        for _ in range(2)
    ]
    np.testing.assert_array_equal(plans[0].waypoints, plans[1].waypoints)
    np.testing.assert_array_equal(plans[0].path.times, plans[1].path.times)


def _plan_across_a_wall(gap_halfwidth: float, max_checks: int, **options):
    """RRT-Connect in a 2-D box [-1, 1]² from (-0.5, 0) to (0.5, 0), a wall
    at |q₀| <= 0.1 in between, with a gap of that half-width around
    q₁ = 0.8 (0: none), a minute of time budget."""

    def valid(q):
        return abs(q[0]) > 0.1 or abs(q[1] - 0.8) < gap_halfwidth

    return rrt_connect_path(
        [-0.5, 0.0],
        [0.5, 0.0],
        valid,
        -np.ones(2),
        np.ones(2),
        time_limit=60.0,
        seed=3,
        max_checks=max_checks,
        **options,
    )


def test_a_check_budget_ends_a_search_that_cannot_succeed_the_same_way_each_time():
    # No edge crosses a wall without a gap: only a budget ends the search.
    results = [_plan_across_a_wall(0.0, 2000, resolution=0.01) for _ in range(2)]
    assert results[0].waypoints is None
    assert results[0].status.endswith("its 2000 validity checks spent")
    # (The search stops at the end of the iteration that reached it.)
    assert 2000 <= results[0].checks < 2100
    assert results[1].checks == results[0].checks


def test_a_check_budget_cuts_a_long_search_and_leaves_a_shorter_one_unchanged():
    # Through a narrow gap: many iterations of short extensions before the
    # trees meet.
    def plan(max_checks):
        return _plan_across_a_wall(
            0.01, max_checks, resolution=0.002, planner_range=0.05
        )

    unbounded = plan(0)
    assert unbounded.waypoints is not None and unbounded.checks > 2000
    same = plan(unbounded.checks + 1)
    np.testing.assert_array_equal(same.waypoints, unbounded.waypoints)
    assert same.checks == unbounded.checks
    cut = plan(unbounded.checks // 4)
    assert cut.waypoints is None
    assert "validity checks spent" in cut.status


def test_the_controller_plans_within_its_check_budget(
    scenarios_file, kinematics, spheres
):
    scenario, q0, X_r = _blocked_regulation(scenarios_file, kinematics)

    def plan(planning_checks):
        config = RrtKdlConfig(seed=7, planning_checks=planning_checks)
        controller = make_controller(config, kinematics, scenario.obstacles, spheres)
        return controller.plan_motion(q0, X_r)

    default = plan(RrtKdlConfig().planning_checks)
    checks = default.details["validity_checks"]
    assert default.status.startswith("Exact") and checks > 100
    unbounded = plan(0)
    np.testing.assert_array_equal(unbounded.waypoints, default.waypoints)
    assert unbounded.details["validity_checks"] == checks


def test_the_follower_plans_again_only_when_its_target_moves_past_the_tolerance(
    kinematics, spheres
):
    config = RrtKdlConfig(replan_tolerance=1e-3)
    controller = make_controller(config, kinematics, [], spheres)
    context = controller.CreateDefaultContext()
    state = context.get_mutable_state()
    q0 = np.array([0.1, -1.2, 1.4, -1.8, -1.5, 0.3])
    X_r = kinematics.pose(q0 + 0.2)
    plans = []
    plan_motion = controller.plan_motion

    def counted(q, target):
        plans.append(np.array(target))
        return plan_motion(q, target)

    controller.plan_motion = counted
    controller.GetInputPort("estimated_state").FixValue(
        context, np.concatenate([q0, np.zeros(6)])
    )
    controller.GetInputPort("desired_twist").FixValue(context, np.zeros(6))
    controller.GetInputPort("collision_cost").FixValue(context, [0.0])
    for target, planned in (
        (X_r, 1),  # the first tick plans
        (X_r, 1),  # the same target: no new plan
        (X_r + [5e-4, 0, 0, 0, 0, 0, 0], 1),  # moved within the tolerance
        (X_r + [5e-3, 0, 0, 0, 0, 0, 0], 2),  # moved past it
    ):
        controller.GetInputPort("desired_pose").FixValue(context, target)
        controller._update(context, state)
        assert len(plans) == planned
    np.testing.assert_array_equal(plans[-1], X_r + [5e-3, 0, 0, 0, 0, 0, 0])
