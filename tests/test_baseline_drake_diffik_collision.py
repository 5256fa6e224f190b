"""The Drake differential-IK-with-collision baseline: its collision checker
against the observer, moving obstacles, the fault guard and short kinematic
episodes against plain DiffIK."""

import numpy as np
import pytest
from helpers import baseline_factory
from helpers import kinematic_scenario as _scenario
from pydrake.planning import RobotCollisionType
from pydrake.systems.analysis import Simulator

from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.control.baselines import drake_diffik_collision as dic
from hjb_drake.control.baselines.configs import DrakeDiffIkConfig
from hjb_drake.sim.configs import SphereObstacle
from hjb_drake.task_space import pose_error

CONFIG = dic.DrakeDiffIkCollisionConfig()
Q0 = np.array([0.1, -1.2, 1.4, -1.7, -1.5, 0.3])


def _factory(config=CONFIG):
    # Not through the registry: the module is not registered yet.
    return lambda context: dic.make_controller(
        config, context.kinematics, context.obstacles, context.spheres
    )


def _run(scenarios_file, name, duration, factory):
    return run_scenario(
        _scenario(scenarios_file, name, duration=duration),
        controller_factory=factory,
    )


@pytest.fixture(scope="module")
def clear_goal(scenarios_file):
    """(this baseline, plain DiffIK) on regulation_obstacle_clear_goal."""
    return (
        _run(scenarios_file, "regulation_obstacle_clear_goal", 4.0, _factory()),
        _run(
            scenarios_file,
            "regulation_obstacle_clear_goal",
            4.0,
            baseline_factory(DrakeDiffIkConfig()),
        ),
    )


@pytest.fixture(scope="module")
def goal_at_obstacle(scenarios_file):
    """(this baseline, plain DiffIK) on regulation_obstacle, whose goal
    leaves the wrist inside the sphere."""
    return (
        _run(scenarios_file, "regulation_obstacle", 3.0, _factory()),
        _run(
            scenarios_file,
            "regulation_obstacle",
            3.0,
            baseline_factory(DrakeDiffIkConfig()),
        ),
    )


def _environment_distance(checker, q, influence=1.0):
    clearance = checker.CalcRobotClearance(q, influence)
    environment = [
        d
        for d, kind in zip(clearance.distances(), clearance.collision_types())
        if kind == RobotCollisionType.kEnvironmentCollision
    ]
    return min(environment)


def test_checker_distance_matches_the_observer(clear_goal):
    # The checker's arm-obstacle distance at the start is the observer's
    # SceneGraph clearance (the paper's start touches the sphere: -0.09 cm).
    result, _ = clear_goal
    checker, _ = dic.make_collision_checker(result.scenario.obstacles)
    d = _environment_distance(checker, result.q[0])
    assert d == pytest.approx(result.clearance[0], abs=1e-6)
    assert d < 0.0


def test_moving_obstacles_are_placed_at_the_tick_time(kinematics):
    moving = SphereObstacle(
        name="ball", center=[-0.6, -0.2, 0.9], radius=0.05, velocity=[0.0, 0.0, -0.4]
    )
    controller = dic.make_controller(CONFIG, kinematics, [moving], None)
    X = kinematics.pose(Q0)
    seen = []
    for t in (0.0, 1.0):
        controller.solve(Q0, X, np.zeros(6), np.zeros(6), t)
        center = np.asarray(moving.center) + t * np.asarray(moving.velocity)
        at_t = SphereObstacle(name="ball", center=list(center), radius=0.05)
        reference, _ = dic.make_collision_checker([at_t])
        seen.append(_environment_distance(controller.collision_checker, Q0))
        assert seen[-1] == pytest.approx(_environment_distance(reference, Q0), abs=1e-9)
    assert abs(seen[1] - seen[0]) > 0.05


def test_free_space_command_is_the_least_squares_solution(kinematics):
    # No obstacle, no limit active, nothing to trade: J v = V exactly.
    config = dic.DrakeDiffIkCollisionConfig(acceleration_limits=[])
    controller = dic.make_controller(config, kinematics, [], None)
    X, J = kinematics.pose_and_jacobian(Q0)
    X_r = kinematics.pose(Q0 + 0.02)
    e = pose_error(X, X_r)
    u = controller.solve(Q0, X, e, np.zeros(6))
    assert np.allclose(J @ u, -config.position_gain * e, atol=1e-5)


def test_nan_input_gives_zero_and_fault(kinematics):
    controller = dic.make_controller(CONFIG, kinematics, [], None)
    context = controller.CreateDefaultContext()
    state = np.concatenate([Q0, np.zeros(6)])
    state[2] = np.nan
    controller.GetInputPort("estimated_state").FixValue(context, state)
    controller.GetInputPort("desired_pose").FixValue(context, kinematics.pose(Q0))
    Simulator(controller, context).AdvanceTo(1e-6)
    u = np.array(controller.GetOutputPort("velocity_command").Eval(context))
    assert np.all(u == 0.0)
    assert controller.GetOutputPort("fault").Eval(context)[0] == 1.0


def test_converges_on_regulation(scenarios_file):
    result = _run(scenarios_file, "regulation", 5.0, _factory())
    assert result.converged
    assert result.convergence_time < 5.0
    assert result.final_sign_flips == 0
    assert not np.any(result.fault)


def test_keeps_the_safety_distance_and_converges_on_clear_goal(clear_goal):
    result, plain = clear_goal
    late = result.times >= 0.3
    # Measured: 2.3 cm from 0.3 s on (plain DiffIK: 0.26 cm), converged at
    # about 1.8 s, like plain DiffIK.
    assert np.min(result.clearance[late]) >= CONFIG.safety_distance - 1e-3
    assert np.min(plain.clearance[plain.times >= 0.3]) < CONFIG.safety_distance
    assert result.converged and plain.converged
    assert not np.any(result.fault)


def test_stalls_at_the_safety_distance_when_the_goal_is_behind_it(
    goal_at_obstacle,
):
    result, plain = goal_at_obstacle
    late = result.times >= 0.3
    # Measured: it slides to the safety distance (1.00 cm) and stays there,
    # 1.8 cm short of the goal; plain DiffIK goes through (-4.7 cm) and
    # converges.
    assert np.min(result.clearance[late]) >= CONFIG.safety_distance - 1e-3
    assert not result.converged
    final = np.linalg.norm(result.e[-1, :3])
    assert 0.005 < final < 0.05
    assert np.min(plain.clearance) < -0.03 and plain.converged


def test_horizon_of_one_period_cannot_leave_a_touching_start(scenarios_file):
    # The paper's start is 0.09 cm inside the sphere: with Drake's own use
    # (Δt = period) the collision row asks for a one-tick escape the velocity
    # limits forbid, the QP fails at every tick and the arm never moves.
    config = dic.DrakeDiffIkCollisionConfig(collision_horizon=0.0)
    result = _run(
        scenarios_file, "regulation_obstacle_clear_goal", 0.2, _factory(config)
    )
    assert np.all(result.u == 0.0)


def test_docstring_says_how_it_makes_room():
    doc = dic.__doc__
    assert "least-squares" in doc and "J v = α V" in doc
