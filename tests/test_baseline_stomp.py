"""The STOMP baseline: the optimizer, its costs, the follower."""

import numpy as np
import pytest
from helpers import assert_equal_to_rounding
from helpers import kinematic_scenario as _scenario

from hjb_drake.apps.episode.preflight import run_preflight
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import pose_vector
from hjb_drake.control.baselines.planning import SphereChain, densify_path
from hjb_drake.control.baselines.stomp import (
    StompConfig,
    acceleration_matrix,
    make_controller,
    smoothing_matrix,
    sphere_obstacle_costs,
    stomp_optimize,
)
from hjb_drake.sim.configs import SphereObstacle

# regulation_obstacle with its obstacle moved to where the straight joint
# line from start to goal passes through it, while start and goal keep more
# than 4 cm of clearance.
BLOCKING_OBSTACLE = SphereObstacle(
    name="blocking", center=[-0.175, -0.2, 0.175], radius=0.05
)


def _run(scenario, config=None):
    config = config or StompConfig()
    return run_scenario(
        scenario,
        controller_factory=lambda c: make_controller(
            config, c.kinematics, c.obstacles, c.spheres
        ),
    )


@pytest.fixture(scope="module")
def blocked_plan(scenarios_file, kinematics, spheres):
    scenario = _scenario(scenarios_file, "regulation_obstacle")
    scenario.obstacles = [BLOCKING_OBSTACLE]
    q0 = run_preflight(scenario, kinematics).q0
    X_r = pose_vector(scenario.target.pose, "target")
    controller = make_controller(StompConfig(), kinematics, scenario.obstacles, spheres)
    return controller, controller.plan_motion(q0, X_r), q0, X_r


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
    # SceneGraph); the straight line would go 3 cm deep.
    result = _run(_scenario(scenarios_file, "regulation_obstacle"))
    assert np.isfinite(result.min_clearance)
    assert result.min_clearance > -0.012
    assert result.converged


def test_cost_decreases_over_iterations(blocked_plan):
    _, plan, _, _ = blocked_plan
    history = plan.details["cost_history"]
    assert history.size > 2
    assert history[-1] < history[0]
    assert history.min() < 0.25 * history[0]


def test_optimized_trajectory_has_a_lower_obstacle_cost_than_the_line(blocked_plan):
    controller, plan, q0, _ = blocked_plan
    trajectory = plan.details["trajectory"]
    line = q0 + np.linspace(0.0, 1.0, trajectory.shape[0])[:, None] * (plan.q_goal - q0)
    line_cost = controller.state_costs(line[None]).sum()
    optimized_cost = controller.state_costs(trajectory[None]).sum()
    assert optimized_cost < 0.5 * line_cost
    # And it is clear where the line is not (the cost is soft: STOMP gives
    # no guarantee, this case happens to come out clear).
    chain = controller.sphere_chain
    assert chain.min_clearance(densify_path(line, 0.01)).min() < -0.02
    assert plan.details["min_clearance"] > 0.0
    np.testing.assert_allclose(plan.path.start, q0)
    np.testing.assert_allclose(plan.path.end, plan.q_goal)


def test_planning_is_deterministic_for_a_seed(blocked_plan, kinematics, spheres):
    controller, plan, q0, X_r = blocked_plan
    again = make_controller(StompConfig(), kinematics, controller.obstacles, spheres)
    replan = again.plan_motion(q0, X_r)
    np.testing.assert_array_equal(plan.waypoints, replan.waypoints)
    np.testing.assert_array_equal(
        plan.details["cost_history"], replan.details["cost_history"]
    )


def test_stomp_matrices():
    A = acceleration_matrix(5)
    theta = np.arange(5.0) ** 2  # constant second difference 2 inside
    np.testing.assert_allclose((A @ theta)[1:-1], 2.0)
    M = smoothing_matrix(np.linalg.inv(A.T @ A), 7)
    np.testing.assert_allclose(M.max(axis=0), 1.0 / 7)


def test_obstacle_cost_is_zero_away_from_obstacles(kinematics, spheres):
    chain = SphereChain(kinematics.plant, spheres, [])
    trajectories = np.zeros((2, 5, 6))
    np.testing.assert_array_equal(sphere_obstacle_costs(chain, trajectories, 0.05), 0.0)


def test_stomp_on_a_toy_cost_bends_the_line():
    # A 2-joint "obstacle" around (0.5, 0): cost where |q - c| < 0.3.
    center = np.array([0.5, 0.0])

    def costs(trajectories):
        inside = 0.3 - np.linalg.norm(trajectories[:, 1:-1] - center, axis=2)
        return np.maximum(inside, 0.0)

    theta, history = stomp_optimize(
        [0.0, 0.0], [1.0, 0.01], costs, num_waypoints=30, noise_std=0.3, seed=1
    )
    assert history[-1] < 0.1 * history[0]
    assert np.min(np.linalg.norm(theta - center, axis=1)) > 0.25
    # (The start is the origin; the goal, 1 rad away, sets the scale.)
    assert_equal_to_rounding(theta[0], [0.0, 0.0], scale=1.0)
    np.testing.assert_allclose(theta[-1], [1.0, 0.01])
