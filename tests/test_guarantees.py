"""Hard guarantees of the commands, property-tested (derandomized, as
test_laws.py): over random states, targets, obstacles and gains every
command is finite and within the joint-velocity limits; near a singularity
it stays bounded; near a joint-position limit, what holds (the hjb_avoid law
itself does not promise to stay out of the limit: see
test_hjb_avoid_can_push_into_a_limit_when_the_goal_pulls)."""

import numpy as np
from helpers import minus_rounding, plus_rounding
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from hjb_drake.control import laws
from hjb_drake.control.avoid import AvoidanceConfig, hjb_avoid_velocity
from hjb_drake.geometry.shapes import BoxShape, SphereShape
from hjb_drake.systems import JointVelocityIntegrator
from hjb_drake.systems.integrator import integration_config

PROPERTY = settings(
    max_examples=120,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
)
PERIOD = 0.008
joint_angles = arrays(np.float64, 6, elements=st.floats(-2 * np.pi, 2 * np.pi))
errors = arrays(np.float64, 6, elements=st.floats(-2.0, 2.0))
twists = arrays(np.float64, 6, elements=st.floats(-3.0, 3.0))
weights = arrays(np.float64, 6, elements=st.floats(1e-3, 1e6))
costs = st.floats(0.0, 100.0)
limits = arrays(np.float64, 6, elements=st.floats(0.05, 4.0))
points = arrays(np.float64, 3, elements=st.floats(-1.2, 1.2))
obstacle = st.one_of(
    st.builds(
        lambda c, r, v: SphereShape(center=tuple(c), radius=r, velocity=v),
        points,
        st.floats(0.01, 0.3),
        st.tuples(*[st.floats(-0.5, 0.5)] * 3),
    ),
    st.builds(
        lambda c, h: BoxShape(center=tuple(c), half_size=tuple(h)),
        points,
        arrays(np.float64, 3, elements=st.floats(0.01, 0.3)),
    ),
)
# Near the UR10's singularities: the elbow straight (q3 ≈ 0) or the wrist
# aligned (q5 ≈ 0).
near_singular = st.tuples(
    st.floats(-np.pi, np.pi),
    st.floats(-3.0, 0.0),
    st.floats(-1e-3, 1e-3),
    st.floats(-np.pi, np.pi),
    st.one_of(st.floats(-1e-3, 1e-3), st.floats(0.4, 2.7)),
    st.floats(-np.pi, np.pi),
).map(np.array)


def _within(u, limits) -> bool:
    return bool(np.all(np.isfinite(u)) and np.all(np.abs(u) <= limits * (1 + 1e-12)))


@PROPERTY
@given(
    q=joint_angles, e=errors, Q=weights, R=weights, cost=costs, twist=twists, lim=limits
)
def test_hjb_command_is_finite_and_within_limits(
    kinematics, q, e, Q, R, cost, twist, lim
):
    J = kinematics.jacobian(q)
    for period in (None, PERIOD):
        command = laws.hjb_command(
            J, e, Q, R, lim, collision_cost=cost, xdot_r=twist, period=period
        )
        assert not command.fault
        assert _within(command.velocity, lim)
        assert np.isfinite(command.value) and np.isfinite(command.residual)


@PROPERTY
@given(q=near_singular, e=errors, Q=weights, R=weights, cost=costs, twist=twists)
def test_hjb_command_stays_bounded_near_a_singularity(
    kinematics, q, e, Q, R, cost, twist
):
    J = kinematics.jacobian(q)
    # With limits out of the way: the feedback has ‖R^½ u‖ = sqrt(eᵀQe + C)
    # (the guard only shrinks it) and the damped J⁺ is bounded by
    # max(1/ε, ε/λ², 1/(2λ)) whatever σ_min.
    command = laws.hjb_command(
        J, e, Q, R, np.full(6, 1e12), collision_cost=cost, xdot_r=twist, period=PERIOD
    )
    eps, lam = laws.DEFAULT_SINGULAR_VALUE_THRESHOLD, laws.DEFAULT_MAX_DAMPING
    pinv_bound = max(1 / eps, eps / lam**2, 1 / (2 * lam))
    bound = np.sqrt((e @ (Q * e) + cost) / R.min()) + pinv_bound * np.linalg.norm(twist)
    assert np.all(np.isfinite(command.velocity))
    assert np.linalg.norm(command.velocity) <= bound * (1 + 1e-9) + 1e-12


def _avoid(kinematics, spheres, q, e, Q, R, obstacles, t=0.0, **config):
    J = kinematics.jacobian(q)
    at = spheres.at(q)
    return hjb_avoid_velocity(
        J,
        e,
        Q,
        R,
        q=q,
        spheres=at,
        obstacles=obstacles,
        position_limits=kinematics.position_limits(),
        config=AvoidanceConfig(**config),
        period=PERIOD,
        t=t,
    )


@settings(PROPERTY, max_examples=80)
@given(
    q=st.one_of(joint_angles, near_singular),
    e=errors,
    Q=weights,
    R=weights,
    obstacles=st.lists(obstacle, max_size=3),
    t=st.floats(0.0, 5.0),
    lim=limits,
)
def test_hjb_avoid_command_is_finite_and_within_limits(
    kinematics, spheres, q, e, Q, R, obstacles, t, lim
):
    command = _avoid(kinematics, spheres, q, e, Q, R, obstacles, t)
    assert np.all(np.isfinite(command.velocity))
    # The controller's saturation (HjbAvoidController.compute).
    u, scale = laws.saturate_velocity(command.velocity, lim)
    assert _within(u, lim) and 0.0 < scale <= plus_rounding(1.0)


near_limit = st.tuples(
    st.integers(0, 5), st.floats(0.0, 0.19), st.booleans(), joint_angles
)


@settings(PROPERTY, max_examples=40)
@given(where=near_limit, Q=weights, R=weights)
def test_hjb_avoid_backs_off_a_limit_when_nothing_else_pulls(
    kinematics, spheres, where, Q, R
):
    # At the pose goal (e = 0) and with no obstacle, inside the joint-limit
    # margin the command moves the joint away from its limit and descends
    # the limit cost. (Other joints may move a little: the sampled-data
    # guard scales the modes of JᵀQJ + ∇²C unevenly.)
    joint, distance, upper, q = where
    lower_limits, upper_limits = kinematics.position_limits()
    q = np.clip(q, 0.5 * lower_limits, 0.5 * upper_limits)
    q[joint] = (
        upper_limits[joint] - distance if upper else lower_limits[joint] + distance
    )
    command = _avoid(kinematics, spheres, q, np.zeros(6), Q, R, [])
    u = command.velocity
    outward = u[joint] if upper else -u[joint]
    assert outward < 0.0
    assert u @ command.cost_gradient < 0.0


def test_hjb_avoid_can_push_into_a_limit_when_the_goal_pulls(kinematics, spheres):
    # What the law does NOT guarantee: the joint-limit cost is one term of P,
    # so a large enough pose error pulls a joint on into its limit.
    upper = kinematics.position_limits()[1]
    q = np.array([0.3, -1.2, 1.4, -1.7, -1.5, 0.2])
    q[0] = upper[0] - 0.05
    J = kinematics.jacobian(q)
    e = -J[:, 0] * 0.5  # a pose error the first joint's positive motion reduces
    command = _avoid(kinematics, spheres, q, e, np.full(6, 1e3), np.ones(6), [])
    assert command.velocity[0] > 0.0
    assert command.joint_limit_cost > 0.0


@settings(PROPERTY, max_examples=25)
@given(
    q=joint_angles,
    e=errors,
    Q=weights,
    R=weights,
    joint=st.integers(0, 5),
    upper=st.booleans(),
)
def test_the_kinematic_plant_never_leaves_the_joint_limits(
    kinematics, spheres, q, e, Q, R, joint, upper
):
    # What holds: whatever the law commands, the integrator of the kinematic
    # plant (as the dynamic plant's joint limits) holds q inside the limits,
    # and reports zero velocity for a joint pushed outward at its limit.
    lower_limits, upper_limits = kinematics.position_limits()
    q = np.clip(q, lower_limits, upper_limits)
    q[joint] = upper_limits[joint] - 1e-3 if upper else lower_limits[joint] + 1e-3
    integrator = JointVelocityIntegrator(
        6, PERIOD, position_limits=(lower_limits, upper_limits)
    )
    context = integrator.CreateDefaultContext()
    integrator.set_initial_positions(context, q)
    simulator = Simulator(integrator, context)
    ApplySimulatorConfig(integration_config(PERIOD), simulator)
    limits = kinematics.velocity_limits()
    port = integrator.get_input_port()
    for step in range(4):
        port.FixValue(context, np.zeros(6))
        qk = integrator.get_output_port().Eval(context)[:6]
        command = _avoid(kinematics, spheres, qk, e, Q, R, [])
        u, _ = laws.saturate_velocity(command.velocity, limits)
        # Drive the joint outward at full speed, the worst case.
        u[joint] = limits[joint] if upper else -limits[joint]
        port.FixValue(context, u)
        simulator.AdvanceTo((step + 1) * PERIOD)
        x = integrator.get_output_port().Eval(context)
        # The driven joint is held exactly at its limit.
        assert np.all(x[:6] >= minus_rounding(lower_limits))
        assert np.all(x[:6] <= plus_rounding(upper_limits))
    # (Zero to the rounding of the limit arithmetic, ~1e-16 |q| / T.)
    assert abs(x[6 + joint]) <= 1e-9
