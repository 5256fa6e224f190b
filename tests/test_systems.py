"""Each system alone: FixValue, update or CalcOutput, compare with the laws."""

import numpy as np
import pytest
from helpers import observer_diagram
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from hjb_drake.control import laws
from hjb_drake.sim.configs import BoxObstacle, CylinderObstacle, SphereObstacle
from hjb_drake.systems import (
    CircularTrajectorySource,
    FixedPoseSource,
    HjbController,
    JointVelocityIntegrator,
)
from hjb_drake.systems.integrator import integration_config
from hjb_drake.systems.velocity_controller import DIAGNOSTICS
from hjb_drake.task_space import pose_error

Q = np.array([100.0] * 3 + [10.0] * 3)
R = np.array([0.5] * 3 + [1.0] * 3)
Q0 = np.array([0.1, -1.2, 1.4, -1.7, -1.5, 0.3])


def _discrete_update(system, context) -> None:
    """Runs the controller's periodic update at t = 0 once, in `context`."""
    simulator = Simulator(system, context)
    simulator.AdvanceTo(1e-6)


def _controller_context(controller, q, X_r, twist=None, cost=None):
    context = controller.CreateDefaultContext()
    controller.GetInputPort("estimated_state").FixValue(
        context, np.concatenate([q, np.zeros(6)])
    )
    controller.GetInputPort("desired_pose").FixValue(context, X_r)
    if twist is not None:
        controller.GetInputPort("desired_twist").FixValue(context, twist)
    if cost is not None:
        controller.GetInputPort("collision_cost").FixValue(context, [cost])
    return context


def test_controller_ports_and_no_feedthrough(kinematics):
    controller = HjbController(kinematics, Q, R)
    inputs = [
        controller.get_input_port(i).get_name()
        for i in range(controller.num_input_ports())
    ]
    outputs = [
        controller.get_output_port(i).get_name()
        for i in range(controller.num_output_ports())
    ]
    assert inputs == [
        "estimated_state",
        "desired_pose",
        "desired_twist",
        "collision_cost",
        "target_stamp",
    ]
    assert outputs == [
        "velocity_command",
        "pose_error",
        "diagnostics",
        "value",
        "hjb_residual",
        "saturated",
        "fault",
        "compute_time",
        "command_limited",
        "target_stale",
        "protective_stop",
    ]
    assert not controller.HasAnyDirectFeedthrough()
    assert controller.period == pytest.approx(0.008)


def test_controller_matches_the_law(kinematics):
    controller = HjbController(kinematics, Q, R, step_fraction=None)
    X_r = kinematics.pose(Q0 + 0.05)
    context = _controller_context(controller, Q0, X_r, cost=0.3)
    # Before any update the held command is zero.
    assert np.all(controller.GetOutputPort("velocity_command").Eval(context) == 0.0)
    _discrete_update(controller, context)
    X, J = kinematics.pose_and_jacobian(Q0)
    e = pose_error(X, X_r)
    expected = laws.hjb_regulation_velocity(J, e, Q, R, 0.3)
    expected, scale = laws.saturate_velocity(expected, kinematics.velocity_limits())
    u = controller.GetOutputPort("velocity_command").Eval(context)
    assert np.allclose(u, expected, atol=1e-12)
    assert np.allclose(controller.GetOutputPort("pose_error").Eval(context), e)
    assert controller.GetOutputPort("value").Eval(context)[0] == pytest.approx(
        laws.potential(e, Q, 0.3)
    )
    assert controller.GetOutputPort("fault").Eval(context)[0] == 0.0
    assert controller.GetOutputPort("saturated").Eval(context)[0] == float(scale < 1.0)
    if scale == 1.0:
        assert abs(controller.GetOutputPort("hjb_residual").Eval(context)[0]) < 1e-9
    # The diagnostics port holds the scalar ports, in DIAGNOSTICS order.
    diagnostics = controller.GetOutputPort("diagnostics").Eval(context)
    assert diagnostics.tolist() == [
        controller.GetOutputPort(name).Eval(context)[0] for name in DIAGNOSTICS
    ]


def test_controller_tracking_feedforward(kinematics):
    controller = HjbController(kinematics, Q, R, step_fraction=None)
    twist = np.array([0.05, -0.02, 0.01, 0.0, 0.0, 0.1])
    context = _controller_context(controller, Q0, kinematics.pose(Q0), twist=twist)
    _discrete_update(controller, context)
    u = controller.GetOutputPort("velocity_command").Eval(context)
    # At zero error only the feed-forward remains: J u = Ẋ_r.
    assert np.allclose(kinematics.jacobian(Q0) @ u, twist, atol=1e-9)


@pytest.mark.parametrize(
    "corrupt",
    [
        lambda X: np.full(7, np.nan),
        lambda X: np.concatenate([X[:3], [np.nan, 0, 0, 1]]),
        lambda X: np.concatenate([X[:3], np.zeros(4)]),
        lambda X: np.concatenate([[np.inf], X[1:]]),
    ],
    ids=["all_nan", "nan_quaternion", "zero_quaternion", "inf_position"],
)
def test_controller_bad_desired_pose_gives_zero_and_fault(kinematics, corrupt):
    controller = HjbController(kinematics, Q, R)
    context = _controller_context(controller, Q0, corrupt(kinematics.pose(Q0 + 0.1)))
    _discrete_update(controller, context)
    u = controller.GetOutputPort("velocity_command").Eval(context)
    assert np.array_equal(u, np.zeros(6))
    assert controller.GetOutputPort("fault").Eval(context)[0] == 1.0
    for name in ["pose_error", "value", "hjb_residual", "saturated"]:
        assert np.all(np.isfinite(controller.GetOutputPort(name).Eval(context)))


def test_controller_nan_state_gives_zero_and_fault(kinematics):
    controller = HjbController(kinematics, Q, R)
    q = Q0.copy()
    q[3] = np.nan
    context = _controller_context(controller, q, kinematics.pose(Q0))
    _discrete_update(controller, context)
    assert np.array_equal(
        controller.GetOutputPort("velocity_command").Eval(context), np.zeros(6)
    )
    assert controller.GetOutputPort("fault").Eval(context)[0] == 1.0


def test_fixed_pose_source(kinematics):
    X_r = kinematics.pose(Q0)
    source = FixedPoseSource(X_r)
    context = source.CreateDefaultContext()
    assert np.allclose(source.GetOutputPort("desired_pose").Eval(context), X_r)
    assert np.all(source.GetOutputPort("desired_twist").Eval(context) == 0.0)
    with pytest.raises(ValueError):
        FixedPoseSource(np.concatenate([X_r[:3], np.zeros(4)]))


@pytest.mark.parametrize("normal", [[0, 0, 1], [1, 0, 0], [0.3, -0.5, 0.8]])
def test_circular_source_pose_and_twist_agree(normal):
    source = CircularTrajectorySource(
        center=[-0.8, 0.0, 0.5],
        radius=0.2,
        angular_speed=1.5,
        normal=normal,
        quaternion_wxyz=[0, 1, 0, 0],
        phase=0.3,
    )
    context = source.CreateDefaultContext()
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    h = 1e-6
    for t in np.linspace(0.0, 4.0, 9):
        context.SetTime(t)
        pose = source.GetOutputPort("desired_pose").Eval(context).copy()
        twist = source.GetOutputPort("desired_twist").Eval(context).copy()
        p = pose[:3]
        # On the circle, in the plane.
        assert np.linalg.norm(p - [-0.8, 0, 0.5]) == pytest.approx(0.2)
        assert (p - [-0.8, 0, 0.5]) @ n == pytest.approx(0.0, abs=1e-12)
        # The twist is the pose's derivative; speed r ω; no rotation.
        derivative = (source.position(t + h) - source.position(t - h)) / (2 * h)
        assert np.allclose(twist[:3], derivative, atol=1e-7)
        assert np.linalg.norm(twist[:3]) == pytest.approx(0.3)
        assert np.all(twist[3:] == 0.0)
        assert np.allclose(pose[3:], [0, 1, 0, 0])
    # Positive ω turns counter-clockwise about the normal.
    p0, v0 = source.position(0.0) - [-0.8, 0, 0.5], source.velocity(0.0)
    assert np.cross(p0, v0) @ n > 0


def _simulator(integrator, context):
    simulator = Simulator(integrator, context)
    ApplySimulatorConfig(integration_config(integrator.step), simulator)
    return simulator


def test_integrator_is_exact_for_held_commands():
    integrator = JointVelocityIntegrator(2, 0.008, initial_positions=[0.0, 1.0])
    context = integrator.CreateDefaultContext()
    integrator.get_input_port().FixValue(context, [1.0, -2.0])
    _simulator(integrator, context).AdvanceTo(0.024)
    state = integrator.get_output_port().Eval(context)
    assert np.allclose(state, [0.024, 1.0 - 0.048, 1.0, -2.0], rtol=0, atol=1e-15)
    # Limits hold q exactly at the limit and zero the outward velocity; the
    # other joint, inside its limits, integrates its command.
    limited = JointVelocityIntegrator(
        2,
        0.008,
        initial_positions=[0.99, 0.0],
        position_limits=([-1.0, -1.0], [1.0, 1.0]),
    )
    context = limited.CreateDefaultContext()
    simulator = _simulator(limited, context)
    limited.get_input_port().FixValue(context, [1.0, -2.0])
    simulator.AdvanceTo(0.08)
    state = limited.get_output_port().Eval(context)
    assert state[0] == pytest.approx(1.0, abs=1e-12)
    assert state[1] == pytest.approx(-0.16, abs=1e-12)
    assert state[2] == pytest.approx(0.0, abs=1e-9)
    assert state[3] == pytest.approx(-2.0, abs=1e-9)
    # Driven back, it leaves the limit at once.
    limited.get_input_port().FixValue(context, [-1.0, 0.0])
    simulator.AdvanceTo(0.088)
    assert limited.get_output_port().Eval(context)[0] == pytest.approx(
        1.0 - 0.008, abs=1e-12
    )


def test_observer_cost_and_clearances():
    # An obstacle far away, and one centred 2 cm inside the last link.
    diagram, plant, observer, kinematics = observer_diagram([])
    X_WE = kinematics.transform(Q0)
    p_flange = X_WE.translation()
    p_inside = p_flange - 0.02 * X_WE.rotation().col(2)
    obstacles = [
        SphereObstacle(
            name="far", center=(p_flange + [0.0, 0.0, 1.0]).tolist(), radius=0.05
        ),
        SphereObstacle(name="in_wrist", center=p_inside.tolist(), radius=0.01),
    ]
    diagram, plant, observer, kinematics = observer_diagram(obstacles)
    context = diagram.CreateDefaultContext()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), Q0)
    observer_context = observer.GetMyContextFromRoot(context)
    cost = observer.GetOutputPort("collision_cost").Eval(observer_context)[0]
    centers = np.array([o.center for o in obstacles])
    assert cost == pytest.approx(laws.collision_cost(p_flange, centers, 5.0, 50.0))
    ee = observer.GetOutputPort("end_effector_clearance").Eval(observer_context)
    assert ee == pytest.approx([1.0 - 0.05, 0.02 - 0.01])
    arm = observer.GetOutputPort("arm_clearance").Eval(observer_context)[0]
    # That centre is 2 cm deep in the wrist's collision cylinder.
    assert arm == pytest.approx(-0.02 - 0.01, abs=1e-9)


def test_observer_end_effector_clearances_of_many_samples_are_its_ports():
    # The clearances after a run take every sample at once; each row must
    # be what the port gives at that time and state, bit for bit.
    obstacles = [
        SphereObstacle(name="fixed", center=[0.5, 0.2, 0.6], radius=0.05),
        SphereObstacle(
            name="moving", center=[0.3, -0.4, 0.5], radius=0.04, velocity=[0.1, 0, 0]
        ),
        BoxObstacle(name="box", center=[-0.4, 0.3, 0.4], size=[0.1, 0.2, 0.05]),
        CylinderObstacle(name="post", center=[0.0, 0.6, 0.3], radius=0.05, length=0.4),
    ]
    diagram, plant, observer, _ = observer_diagram(obstacles)
    context = diagram.CreateDefaultContext()
    observer_context = observer.GetMyContextFromRoot(context)
    port = observer.GetOutputPort("end_effector_clearance")
    rng = np.random.default_rng(4)
    q = Q0 + rng.normal(0.0, 0.5, (40, Q0.size))
    times = np.arange(40) * 0.008
    batch = observer.end_effector_clearances(times, q)
    for t, q_k, row in zip(times, q, batch, strict=True):
        context.SetTime(t)
        plant.SetPositions(plant.GetMyMutableContextFromRoot(context), q_k)
        np.testing.assert_array_equal(row, port.Eval(observer_context))
    # At one q, only the moving sphere's distance changes with time.
    still = observer.end_effector_clearances(times, np.repeat(Q0[None], 40, axis=0))
    assert [len(np.unique(column)) for column in still.T] == [1, 40, 1, 1]


def test_observer_without_obstacles():
    diagram, _, observer, _ = observer_diagram([])
    context = diagram.CreateDefaultContext()
    observer_context = observer.GetMyContextFromRoot(context)
    assert observer.GetOutputPort("collision_cost").Eval(observer_context)[0] == 0.0
    assert observer.GetOutputPort("arm_clearance").Eval(observer_context)[0] == np.inf


def test_observer_clearance_is_distance_to_the_arm():
    diagram, plant, observer, kinematics = observer_diagram([])
    # A sphere 0.3 m straight above the flange, beyond the last link.
    X_WE = kinematics.transform(Q0)
    center = X_WE.translation() + X_WE.rotation().col(2) * 0.3
    diagram, plant, observer, kinematics = observer_diagram(
        [SphereObstacle(center=center.tolist(), radius=0.1)]
    )
    context = diagram.CreateDefaultContext()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), Q0)
    observer_context = observer.GetMyContextFromRoot(context)
    arm = observer.GetOutputPort("arm_clearance").Eval(observer_context)[0]
    ee = observer.GetOutputPort("end_effector_clearance").Eval(observer_context)[0]
    assert ee == pytest.approx(0.2)
    # The arm's geometry ends at the flange: its clearance is at most the
    # flange's, and positive.
    assert 0.0 < arm <= ee + 1e-9
