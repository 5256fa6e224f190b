"""The obstacle-aware HJB law (``hjb_drake.control.avoid``) and its controller.

Unit tests of the law on seeded random configurations, then diagram
simulations on the kinematic plant. Clearances in the diagram tests are the
observer's (exact geometry) for static obstacles, and the arm spheres'
(``ArmSpheres``) for the moving obstacle, which SceneGraph does not see.
"""

import math

import numpy as np
import pytest
from helpers import plus_rounding, positional_factory
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from hjb_drake.apps.episode import metrics
from hjb_drake.apps.episode.diagram import build_diagram
from hjb_drake.apps.episode.preflight import run_preflight
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import (
    FixedTarget,
    PoseConfig,
    StartConfig,
    load_scenario,
)
from hjb_drake.control.avoid import (
    STATUS_STALLED,
    AvoidanceConfig,
    EscapeMemory,
    hjb_avoid_velocity,
)
from hjb_drake.control.avoid.cost import (
    clearance_cost,
    clearance_cost_and_gradient,
    compact_support_cost,
    joint_limit_cost_and_gradient,
)
from hjb_drake.control.avoid.escape import escape_direction, local_minimum_indicators
from hjb_drake.control.avoid.feedforward import obstacle_feedforward
from hjb_drake.control.avoid.filters import APPROACH_CREEP, guard_mode_scales
from hjb_drake.geometry.shapes import (
    BoxShape,
    CylinderShape,
    SphereShape,
    pack_obstacles,
    signed_distance_to_obstacle,
)
from hjb_drake.resources import EPISODE_SCENARIOS
from hjb_drake.sim.configs import SphereObstacle
from hjb_drake.systems.avoid_controller import (
    HjbAvoidController,
    make_hjb_avoid_controller,
)
from hjb_drake.task_space import pose_error

Q = np.array([100.0] * 3 + [10.0] * 3)
R = np.array([0.5] * 3 + [1.0] * 3)
PERIOD = 0.008


def _configurations(seed: int, count: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    result = []
    for _ in range(count):
        q = rng.uniform(-np.pi, np.pi, 6)
        q[2] = rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 2.8)
        result.append(q)
    return result


def _problem(kinematics, spheres, q, rng, *, shapes=("sphere",)):
    """A random pose error and obstacles near the arm at q (several pairs
    inside the influence distance)."""
    X, J = kinematics.pose_and_jacobian(q)
    q_goal = q + rng.normal(0.0, 0.3, 6)
    e = pose_error(X, kinematics.pose(q_goal))
    at = spheres.at(q)
    obstacles = []
    movable = np.flatnonzero(np.linalg.norm(at.jacobians, axis=(1, 2)) > 1e-3)
    for shape in shapes:
        b = rng.choice(movable)
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        gap = at.radii[b] + rng.uniform(0.01, 0.06)
        if shape == "sphere":
            obstacles.append(
                SphereObstacle(
                    center=(at.centers[b] + (gap + 0.04) * direction).tolist(),
                    radius=0.04,
                )
            )
        elif shape == "box":
            half = np.array([0.05, 0.08, 0.03])
            obstacles.append(
                BoxShape(
                    center=at.centers[b] + (gap + 0.05) * direction, half_size=half
                )
            )
        else:
            obstacles.append(
                CylinderShape(
                    center=at.centers[b] + (gap + 0.04) * direction,
                    radius=0.04,
                    half_length=0.1,
                )
            )
    return X, J, e, at, obstacles


def _command(kinematics, q, J, e, at, obstacles, **kwargs):
    return hjb_avoid_velocity(
        J,
        e,
        Q,
        R,
        q=q,
        spheres=at,
        obstacles=obstacles,
        position_limits=kinematics.position_limits(),
        **kwargs,
    )


# ---------------------------------------------------------------------------
# The cost, the distances and the law.


def test_compact_support_cost_is_c1_finite_and_vanishes_beyond_d_inf():
    w, k, D = 5.0, 50.0, 0.1
    phi, dphi, _ = compact_support_cost(
        np.array([-1.0, -1e-9, 0.0, 1e-9, D, 2 * D]), w, k, D
    )
    assert np.all(np.isfinite(phi)) and np.all(np.isfinite(dphi))
    assert phi[2] == pytest.approx(w) and phi[1] == pytest.approx(w)
    assert phi[4] == 0.0 and phi[5] == 0.0 and dphi[4] == 0.0
    assert dphi[1] == pytest.approx(dphi[3], rel=1e-6)  # C¹ at 0
    d = np.linspace(-0.05, 0.15, 401)
    h = 1e-7
    numeric = (
        compact_support_cost(d + h, w, k, D)[0]
        - compact_support_cost(d - h, w, k, D)[0]
    ) / (2 * h)
    np.testing.assert_allclose(
        compact_support_cost(d, w, k, D)[1], numeric, rtol=1e-5, atol=1e-4
    )
    assert np.all(np.diff(compact_support_cost(d, w, k, D)[0]) <= 0.0)


@pytest.mark.parametrize(
    "obstacle, point, expected",
    [
        (SphereObstacle(center=[0, 0, 0], radius=0.1), [0.3, 0, 0], 0.2),
        (SphereObstacle(center=[0, 0, 0], radius=0.1), [0.05, 0, 0], -0.05),
        (BoxShape(center=[0, 0, 0], half_size=[0.1, 0.2, 0.3]), [0.4, 0, 0], 0.3),
        (
            BoxShape(center=[0, 0, 0], half_size=[0.1, 0.2, 0.3]),
            [0.2, 0.3, 0],
            math.hypot(0.1, 0.1),
        ),
        (BoxShape(center=[0, 0, 0], half_size=[0.1, 0.2, 0.3]), [0.05, 0, 0], -0.05),
        (
            CylinderShape(center=[0, 0, 0], radius=0.1, half_length=0.2),
            [0, 0.3, 0.1],
            0.2,
        ),
        (
            CylinderShape(center=[0, 0, 0], radius=0.1, half_length=0.2),
            [0, 0, 0.5],
            0.3,
        ),
        (
            CylinderShape(center=[0, 0, 0], radius=0.1, half_length=0.2),
            [0.2, 0, 0.3],
            math.hypot(0.1, 0.1),
        ),
        (
            CylinderShape(center=[0, 0, 0], radius=0.1, half_length=0.2),
            [0.05, 0, 0.0],
            -0.05,
        ),
    ],
)
def test_signed_distances(obstacle, point, expected):
    d, normal = signed_distance_to_obstacle(np.array([point]), obstacle)
    assert d[0] == pytest.approx(expected, abs=1e-12)
    assert np.linalg.norm(normal[0]) == pytest.approx(1.0)


@pytest.mark.parametrize("shape", ["sphere", "box", "cylinder"])
def test_signed_distance_normals_are_gradients(shape):
    rng = np.random.default_rng(3)
    rotation = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    obstacle = {
        "sphere": SphereObstacle(center=[0.1, -0.2, 0.3], radius=0.15),
        "box": BoxShape(
            center=[0.1, -0.2, 0.3], half_size=[0.1, 0.15, 0.2], rotation=rotation
        ),
        "cylinder": CylinderShape(
            center=[0.1, -0.2, 0.3], radius=0.12, half_length=0.2, rotation=rotation
        ),
    }[shape]
    points = np.array([0.1, -0.2, 0.3]) + rng.uniform(-0.5, 0.5, (200, 3))
    _d, normals = signed_distance_to_obstacle(points, obstacle)
    h = 1e-6
    numeric = np.column_stack(
        [
            (
                signed_distance_to_obstacle(points + h * axis, obstacle)[0]
                - signed_distance_to_obstacle(points - h * axis, obstacle)[0]
            )
            / (2 * h)
            for axis in np.eye(3)
        ]
    )
    # Away from the medial surfaces (where the gradient jumps), they agree.
    agree = np.linalg.norm(numeric - normals, axis=1) < 1e-5
    assert np.mean(agree) > 0.97


def test_moving_obstacle_is_where_its_velocity_takes_it():
    obstacle = SphereShape(center=[0, 0, 0], radius=0.1, velocity=[1.0, 0, 0])
    d0, _ = signed_distance_to_obstacle(np.array([[0.5, 0, 0]]), obstacle, t=0.0)
    d1, _ = signed_distance_to_obstacle(np.array([[0.5, 0, 0]]), obstacle, t=0.2)
    assert d0[0] == pytest.approx(0.4) and d1[0] == pytest.approx(0.2)


def test_packed_obstacles_give_each_obstacle_its_own_distances():
    """ObstacleArrays (every point against every obstacle at once, the
    gradients only of the obstacles asked for) gives exactly what
    signed_distance_to_obstacle gives one obstacle at a time."""
    rng = np.random.default_rng(11)
    obstacles = []
    for i in range(30):
        center = rng.normal(0.0, 0.3, 3)
        rotation = np.linalg.qr(rng.normal(size=(3, 3)))[0] if i % 2 else None
        velocity = tuple(rng.normal(0.0, 0.3, 3)) if i % 3 == 0 else None
        obstacles.append(
            [
                SphereShape(center=tuple(center), radius=0.05),
                SphereObstacle(center=center.tolist(), radius=0.08),
                BoxShape(
                    center=center,
                    half_size=rng.uniform(0.02, 0.2, 3),
                    rotation=rotation,
                    velocity=velocity,
                ),
                CylinderShape(
                    center=center,
                    radius=0.06,
                    half_length=0.1,
                    rotation=rotation,
                    velocity=velocity,
                ),
            ][i % 4]
        )
    points = np.vstack([rng.normal(0.0, 0.3, (40, 3)), [o.center for o in obstacles]])
    packed = pack_obstacles(obstacles)
    d, normals = packed.signed_distances(points, t=0.3)
    some = np.array([3, 0, 17, 6])
    some_normals = packed.distances(points, t=0.3).normals(some)
    for o, obstacle in enumerate(obstacles):
        d_o, normals_o = signed_distance_to_obstacle(points, obstacle, t=0.3)
        np.testing.assert_array_equal(d[o], d_o)
        np.testing.assert_array_equal(normals[o], normals_o)
    np.testing.assert_array_equal(some_normals, normals[some])


def test_arm_sphere_jacobians_are_each_centres_own_and_of_their_q(spheres):
    """The centres and Jacobians (one query per body, the Jacobians deferred
    to their first use) are those of each sphere's own point, at the q they
    were asked for, whatever was queried in between."""
    plant = spheres._plant
    context = plant.CreateDefaultContext()
    world = plant.world_frame()
    first, second = _configurations(12, 2)
    at_first = spheres.at(first)
    at_second = spheres.at(second)
    spheres.centers(second)
    for q, at in ((first, at_first), (second, at_second)):
        plant.SetPositions(context, q)
        for b, (frame, point) in enumerate(
            zip(spheres._frames, spheres._points, strict=True)
        ):
            np.testing.assert_array_equal(
                at.centers[b],
                plant.CalcPointsPositions(context, frame, point, world)[:, 0],
            )
            np.testing.assert_array_equal(
                at.jacobians[b],
                plant.CalcJacobianTranslationalVelocity(
                    context, JacobianWrtVariable.kV, frame, point, world, world
                ),
            )


def test_sphere_jacobians_of_some_spheres_are_those_of_all(spheres):
    """A deferred SphereSet computes the Jacobians asked for alone (one
    query per body that has one), the same numbers as all of them; once all
    are computed they are indexed."""
    for q in _configurations(13, 3):
        at = spheres.at(q)
        every = spheres.at(q).jacobians
        for chosen in ([0], [5, 6, 30], [43], list(range(spheres.num_spheres))):
            np.testing.assert_array_equal(at.jacobians_of(chosen), every[chosen])
        np.testing.assert_array_equal(at.jacobians, every)
        np.testing.assert_array_equal(at.jacobians_of([2, 40]), every[[2, 40]])


def test_the_terms_from_deferred_jacobians_are_those_from_all_of_them(spheres):
    """The clearance terms with the watched spheres' Jacobians alone (one
    obstacle: each watched sphere once, in order; several: a sphere may be
    watched by more than one) are the terms with every sphere's, bit for
    bit."""
    for q in _configurations(15, 3):
        at = spheres.at(q)
        near = at.centers[[10, 25, 40]]
        for obstacles in (
            [SphereObstacle(name="a", center=near[0].tolist(), radius=0.05)],
            [
                SphereObstacle(name=f"o{i}", center=c.tolist(), radius=0.05)
                for i, c in enumerate(near)
            ],
        ):
            options = {"w": 1.0, "k": 10.0, "influence_distance": 0.3, "margin": 0.01}
            deferred = spheres.at(q)
            terms = clearance_cost_and_gradient(
                lambda d=deferred: d.centers,
                deferred.radii,
                deferred.jacobians_of,
                obstacles,
                num_joints=6,
                **options,
            )
            every = clearance_cost_and_gradient(
                at.centers, at.radii, at.jacobians, obstacles, **options
            )
            assert terms.rows.shape[0] > 0
            # The case each obstacle list is there for: watched spheres in
            # order (one obstacle), or a sphere watched by more than one.
            watched = (
                every.clearances - options["margin"] < options["influence_distance"]
            )
            assert (watched.sum(axis=1) > 1).any() == (len(obstacles) > 1)
            assert terms.cost == every.cost
            np.testing.assert_array_equal(terms.gradient, every.gradient)
            np.testing.assert_array_equal(terms.hessian, every.hessian)
            np.testing.assert_array_equal(terms.rows, every.rows)


def test_with_no_obstacle_the_law_asks_for_no_sphere(kinematics, spheres):
    """With no obstacle the law needs neither the spheres' centres nor
    their Jacobians (ArmSpheres.at defers both), and its command is the one
    it gives with the centres computed; asked for later, the centres are
    those at the set's own q."""
    q, other = _configurations(14, 2)
    X, J = kinematics.pose_and_jacobian(q)
    e = pose_error(X, kinematics.pose(q + 0.2))
    lazy = spheres.at(q)
    eager = spheres.at(q)
    eager_centers = eager.centers
    spheres.centers(other)  # another query in between
    first = _command(kinematics, q, J, e, lazy, [], period=PERIOD)
    second = _command(kinematics, q, J, e, eager, [], period=PERIOD)
    assert "centers" not in lazy.__dict__ and "jacobians" not in lazy.__dict__
    np.testing.assert_array_equal(first.velocity, second.velocity)
    assert first.min_clearance == math.inf
    np.testing.assert_array_equal(lazy.centers, spheres.centers(q))
    np.testing.assert_array_equal(eager_centers, lazy.centers)


def test_compact_support_cost_inside_the_zone_is_its_general_branch():
    """Distances all inside (0, d_inf) take a short path: the same numbers
    as the general one (taken here by one distance outside)."""
    w, k, D = 5.0, 50.0, 0.1
    d = np.random.default_rng(4).uniform(1e-6, D - 1e-6, 50)
    inside = compact_support_cost(d, w, k, D)
    general = compact_support_cost(np.append(d, -0.01), w, k, D)
    for short, full in zip(inside, general, strict=True):
        np.testing.assert_array_equal(short, full[:-1])


def test_guard_mode_scales_slow_each_mode_past_the_step_fraction(recwarn):
    """The guard's modes are Ĥ's eigenvectors, in ascending order of their
    eigenvalues (LAPACK's, to rounding), and each mode above the step
    fraction is scaled to it; a singular Ĥ (zero gains) leaves its null
    modes alone, without a division warning."""
    rng = np.random.default_rng(5)
    A = rng.normal(size=(6, 3))
    H_hat = A @ A.T  # rank 3: three zero eigenvalues
    lambdas, _ = np.linalg.eigh(H_hat)
    for floor in (1.0, 0.2):
        scales, V = guard_mode_scales(H_hat, 2.0, 0.9, floor)
        np.testing.assert_allclose(V.T @ V, np.eye(6), atol=1e-13)
        modes = V.T @ H_hat @ V
        np.testing.assert_allclose(modes, np.diag(np.diag(modes)), atol=1e-13)
        np.testing.assert_allclose(np.diag(modes), lambdas, atol=1e-13)
        gains = 2.0 * np.maximum(lambdas, floor * lambdas[-1])
        expected = np.array([0.9 / g if g > 0.9 else 1.0 for g in gains])
        np.testing.assert_allclose(scales, expected, rtol=1e-13)
    scales, _ = guard_mode_scales(np.zeros((6, 6)), 2.0, 0.9, 1.0)
    np.testing.assert_array_equal(scales, np.ones(6))
    assert not recwarn.list


def test_the_law_is_the_same_with_obstacles_packed_once(kinematics, spheres):
    """hjb_avoid_velocity with the obstacles packed (as the controller does
    once) or as a list (packed per call): the same command."""
    rng = np.random.default_rng(13)
    for q in _configurations(13, 10):
        _X, J, e, at, obstacles = _problem(
            kinematics, spheres, q, rng, shapes=("sphere", "box", "cylinder")
        )
        listed = _command(kinematics, q, J, e, at, obstacles, period=PERIOD)
        packed = _command(
            kinematics, q, J, e, at, pack_obstacles(obstacles), period=PERIOD
        )
        np.testing.assert_array_equal(listed.velocity, packed.velocity)
        assert listed.value == packed.value


def test_hjb_equation_holds_exactly_before_guard_and_saturation(kinematics, spheres):
    """(a) uᵀRu = eᵀQe + C to 1e-9 relative, with obstacles in range."""
    rng = np.random.default_rng(0)
    checked = 0
    for q in _configurations(1, 25):
        _X, J, e, at, obstacles = _problem(
            kinematics, spheres, q, rng, shapes=("sphere", "box", "cylinder")
        )
        command = _command(
            kinematics,
            q,
            J,
            e,
            at,
            obstacles,
            config=AvoidanceConfig(
                obstacle_feedforward=False, approach_speed_limit=None
            ),
        )
        u = command.feedback_unguarded
        target = float(e @ (Q * e)) + command.cost
        assert command.cost > 0.0
        assert float(u @ (R * u)) == pytest.approx(target, rel=1e-9)
        assert command.residual == pytest.approx(0.0, abs=1e-9)
        np.testing.assert_array_equal(command.velocity, u)  # no guard, no ff
        checked += 1
    assert checked == 25


def test_approach_speed_limit_only_slows_the_feedback(kinematics, spheres):
    """The velocity damper scales the feedback (same direction), every
    watched pair then closes no faster than ξ·max(d/d_inf, creep), and
    ∇Pᵀu ≤ 0 still holds."""
    rng = np.random.default_rng(5)
    config = AvoidanceConfig(obstacle_feedforward=False)
    free_config = AvoidanceConfig(obstacle_feedforward=False, approach_speed_limit=None)
    slowed = 0
    for q in _configurations(5, 25):
        _X, J, e, at, obstacles = _problem(
            kinematics, spheres, q, rng, shapes=("sphere", "box", "cylinder")
        )
        free = _command(kinematics, q, J, e, at, obstacles, config=free_config)
        limited = _command(kinematics, q, J, e, at, obstacles, config=config)
        scale = limited.approach_scale
        assert 0.0 <= scale <= plus_rounding(1.0)  # 1 where nothing is limited
        np.testing.assert_allclose(limited.feedback, scale * free.feedback, atol=1e-12)
        pairs = clearance_cost_and_gradient(
            at.centers,
            at.radii,
            at.jacobians,
            obstacles,
            w=config.w,
            k=config.k,
            influence_distance=config.influence_distance,
            margin=config.clearance_margin,
        )
        D = config.influence_distance
        budget = config.approach_speed_limit * np.maximum(
            np.clip(pairs.row_clearances, 0.0, D) / D, APPROACH_CREEP
        )
        closing = -(pairs.rows @ limited.feedback)
        assert np.all(closing <= budget + 1e-9)
        rate = float(limited.gradient @ limited.velocity)
        assert rate <= 1e-12 * np.linalg.norm(limited.gradient) * np.linalg.norm(
            limited.velocity
        )
        slowed += scale < 1.0
    assert slowed >= 5  # the limit was active on a good share of the draws


def test_approach_scale_falls_at_once_and_recovers_at_its_release_rate(
    kinematics, spheres
):
    """With the control period given, the approach scale may rise by at most
    T/approach_release_time a tick (from the memory's), and it falls to the
    budget's value at once."""
    rng = np.random.default_rng(5)
    config = AvoidanceConfig(obstacle_feedforward=False)
    step = PERIOD / config.approach_release_time
    falls = capped = 0
    for q in _configurations(5, 25):
        _X, J, e, at, obstacles = _problem(
            kinematics, spheres, q, rng, shapes=("sphere", "box", "cylinder")
        )
        # Fresh memory (scale 1): the budget's value, reached at once.
        budget = _command(
            kinematics, q, J, e, at, obstacles, config=config, period=PERIOD
        ).approach_scale
        after_slow = _command(
            kinematics,
            q,
            J,
            e,
            at,
            obstacles,
            config=config,
            period=PERIOD,
            memory=EscapeMemory(approach_scale=0.1),
        )
        assert after_slow.approach_scale == pytest.approx(min(budget, 0.1 + step))
        assert after_slow.memory.approach_scale == after_slow.approach_scale
        falls += budget < 1.0
        capped += budget > 0.1 + step
    assert falls >= 5 and capped >= 5  # both branches were exercised


def test_goal_fade_makes_the_goal_the_rest_point_near_an_obstacle(kinematics, spheres):
    """A static sphere 3 cm from the arm at its goal: with the goal fade the
    cost, and so the command, vanish at e = 0 and the goal pull is all that
    remains near it; without the fade the cost pushes the arm off its goal.
    A moving obstacle keeps its whole cost at the goal."""
    q = _configurations(7, 1)[0]
    X, J = kinematics.pose_and_jacobian(q)
    at = spheres.at(q)
    b = int(np.argmax(np.linalg.norm(at.jacobians, axis=(1, 2))))
    center = at.centers[b] + (at.radii[b] + 0.03 + 0.04) * np.array([0.0, 0.0, 1.0])
    static = SphereObstacle(center=center.tolist(), radius=0.04)
    zero = np.zeros(6)
    faded = _command(kinematics, q, J, zero, at, [static])
    assert faded.cost == 0.0 and faded.collision_cost == 0.0
    np.testing.assert_array_equal(faded.velocity, np.zeros(6))
    unfaded = _command(
        kinematics, q, J, zero, at, [static], config=AvoidanceConfig(goal_fade_radius=0)
    )
    assert unfaded.cost > 0.0 and np.linalg.norm(unfaded.velocity) > 0.01
    # With the goal a few millimetres away, the command closes the error:
    # d(eᵀQe)/dt = 2(Qe)ᵀJu < 0 (e = X ⊖ X_r).
    e = pose_error(X, kinematics.pose(q + 0.005 * at.jacobians[b][0]))
    near = _command(kinematics, q, J, e, at, [static])
    assert float((J @ near.velocity) @ (Q * e)) < 0.0
    pushed = _command(
        kinematics, q, J, e, at, [static], config=AvoidanceConfig(goal_fade_radius=0)
    )
    assert float((J @ pushed.velocity) @ (Q * e)) > 0.0  # held off the goal
    moving = SphereShape(center=center.tolist(), radius=0.04, velocity=[0.0, 0.0, 0.1])
    kept = _command(kinematics, q, J, zero, at, [moving])
    assert kept.cost == pytest.approx(
        clearance_cost(
            at.centers,
            at.radii,
            [moving],
            w=5.0,
            k=50.0,
            influence_distance=0.1,
            margin=AvoidanceConfig.clearance_margin,
        )
    )
    assert kept.cost > 0.0


def test_potential_does_not_increase(kinematics, spheres):
    """(b) ∇Pᵀu ≤ 0, unguarded and with the sampled-data guard."""
    rng = np.random.default_rng(1)
    for q in _configurations(2, 25):
        _X, J, e, at, obstacles = _problem(
            kinematics, spheres, q, rng, shapes=("sphere", "box")
        )
        for period in (None, PERIOD):
            command = _command(kinematics, q, J, e, at, obstacles, period=period)
            rate = float(command.gradient @ command.velocity)
            scale = np.linalg.norm(command.gradient) * np.linalg.norm(command.velocity)
            assert rate <= 1e-12 * scale
            if period is not None:
                assert 0.0 < command.guard_scale <= 1.0 + 1e-12


@pytest.mark.parametrize("shape", ["sphere", "box", "cylinder"])
def test_collision_gradient_matches_finite_differences(kinematics, spheres, shape):
    """(c) ∇C through the sphere centres' Jacobians, against central finite
    differences of C(q) through ArmSpheres.centers."""
    rng = np.random.default_rng(5)
    options = {"w": 5.0, "k": 50.0, "influence_distance": 0.1}
    radii = spheres.radii
    for q in _configurations(6, 8):
        _, _, _, at, obstacles = _problem(kinematics, spheres, q, rng, shapes=(shape,))
        terms = clearance_cost_and_gradient(
            at.centers, at.radii, at.jacobians, obstacles, **options
        )
        assert terms.cost > 0.0
        h = 1e-6
        numeric = np.array(
            [
                (
                    clearance_cost(
                        spheres.centers(q + h * dq), radii, obstacles, **options
                    )
                    - clearance_cost(
                        spheres.centers(q - h * dq), radii, obstacles, **options
                    )
                )
                / (2 * h)
                for dq in np.eye(6)
            ]
        )
        np.testing.assert_allclose(
            terms.gradient,
            numeric,
            rtol=1e-5,
            atol=1e-6 * max(1.0, np.abs(numeric).max()),
        )


def test_joint_limit_gradient_matches_finite_differences(kinematics):
    lower, upper = kinematics.position_limits()
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = rng.uniform(lower + 0.3, upper - 0.3)
        near = rng.choice(6, size=2, replace=False)
        q[near[0]] = lower[near[0]] + rng.uniform(
            -0.05, 0.19
        )  # inside the margin, or past it
        q[near[1]] = upper[near[1]] - rng.uniform(0.01, 0.19)
        options = {"w": 5.0, "k": 10.0, "margin": 0.2}
        cost, gradient, _ = joint_limit_cost_and_gradient(q, lower, upper, **options)
        assert cost > 0.0
        h = 1e-7
        numeric = np.array(
            [
                (
                    joint_limit_cost_and_gradient(q + h * dq, lower, upper, **options)[
                        0
                    ]
                    - joint_limit_cost_and_gradient(
                        q - h * dq, lower, upper, **options
                    )[0]
                )
                / (2 * h)
                for dq in np.eye(6)
            ]
        )
        np.testing.assert_allclose(gradient, numeric, rtol=1e-6, atol=1e-6)
        assert (
            gradient[near[0]] < 0.0 and gradient[near[1]] > 0.0
        )  # descent pushes inward


def test_far_obstacles_give_the_plain_weighted_gradient_law(kinematics, spheres):
    """(d) With every clearance beyond d_inf, C = 0 and the law is
    u = −R^{-1} JᵀQe / ‖R^{-1/2}JᵀQe‖ · sqrt(eᵀQe)."""
    rng = np.random.default_rng(8)
    far = [
        SphereObstacle(center=[3.0, 3.0, 3.0], radius=0.2),
        BoxShape(center=[-3, 0, 0], half_size=[0.1] * 3),
    ]
    for q in _configurations(9, 15):
        lower, upper = kinematics.position_limits()
        q = np.clip(q, lower + 0.5, upper - 0.5)
        X, J = kinematics.pose_and_jacobian(q)
        e = pose_error(X, kinematics.pose(q + rng.normal(0.0, 0.2, 6)))
        at = spheres.at(q)
        command = _command(kinematics, q, J, e, at, far)
        assert command.cost == 0.0 and not np.any(command.cost_gradient)
        g = J.T @ (Q * e)
        expected = (
            -(g / R) / np.linalg.norm(g / np.sqrt(R)) * math.sqrt(float(e @ (Q * e)))
        )
        np.testing.assert_allclose(
            command.feedback_unguarded, expected, rtol=1e-12, atol=1e-14
        )
        np.testing.assert_array_equal(command.feedforward, np.zeros(6))


def test_no_nan_at_the_goal_or_touching_an_obstacle(kinematics, spheres):
    """(e) e = 0 and C = 0 give exactly zero; an arm sphere exactly touching
    an obstacle (d = 0), or an obstacle centred on an arm sphere, gives a
    finite command pushing out."""
    q = np.array([0.3, -1.2, 1.4, -1.0, -1.5, 0.2])
    X, J = kinematics.pose_and_jacobian(q)
    at = spheres.at(q)
    for period in (None, PERIOD):
        command = _command(kinematics, q, J, np.zeros(6), at, [], period=period)
        np.testing.assert_array_equal(command.velocity, np.zeros(6))
        assert command.value == 0.0 and command.residual == 0.0
    b = int(np.argmax(np.linalg.norm(at.jacobians, axis=(1, 2))))
    n = np.array([0.0, 0.6, 0.8])
    touching = SphereObstacle(
        center=(at.centers[b] + (at.radii[b] + 0.05) * n).tolist(), radius=0.05
    )
    centred = SphereObstacle(center=at.centers[b].tolist(), radius=0.05)
    for obstacle in (touching, centred):
        for e in (np.zeros(6), pose_error(X, kinematics.pose(q + 0.1))):
            command = _command(kinematics, q, J, e, at, [obstacle], period=PERIOD)
            assert np.all(np.isfinite(command.velocity)) and np.any(
                command.velocity != 0.0
            )
            assert math.isfinite(command.value) and math.isfinite(command.residual)
    terms = clearance_cost_and_gradient(
        at.centers,
        at.radii,
        at.jacobians,
        [touching],
        w=5.0,
        k=50.0,
        influence_distance=0.1,
    )
    assert terms.clearances[b, 0] == pytest.approx(0.0, abs=1e-12)
    command = _command(kinematics, q, J, np.zeros(6), at, [touching])
    assert float(command.cost_gradient @ command.velocity) < 0.0


def test_escape_direction_is_tangential_and_keeps_its_side():
    rng = np.random.default_rng(11)
    for _ in range(50):
        g_cost = rng.normal(size=6)
        g_goal = -2.0 * g_cost + 0.3 * rng.normal(size=6)
        side = escape_direction(g_goal, g_cost)
        assert abs(side @ g_cost) < 1e-9 * np.linalg.norm(g_cost)
        assert np.linalg.norm(side) == pytest.approx(1.0)
        assert side @ g_goal < 0.0  # lowers the goal cost
        # The goal gradient's tangential part flips: the side is kept.
        normal = g_cost / np.linalg.norm(g_cost)
        tangent = g_goal - (g_goal @ normal) * normal
        flipped = g_goal - 2.0 * tangent
        assert escape_direction(flipped, g_cost, side) @ side > 0.99
        # At an exact stationary point (no tangential part) it still has one.
        exact = escape_direction(-g_cost, g_cost, side)
        assert exact @ side == pytest.approx(1.0)
        assert np.linalg.norm(escape_direction(-g_cost, g_cost)) == pytest.approx(1.0)
    kappa, rho = local_minimum_indicators(-g_cost, g_cost)
    assert kappa == pytest.approx(1.0) and rho == pytest.approx(0.0, abs=1e-12)


def test_feedforward_cancels_the_approach():
    rows = np.array([[0.3, -0.2, 0.5, 0.1, 0.0, 0.05]])
    rates = np.array([-0.4])  # closing at 0.4 m/s
    u = obstacle_feedforward(rows, [0.02], rates, R, 0.1, damping=1e-6)
    assert rows[0] @ u == pytest.approx(0.4, rel=1e-6)
    # It is along R^{-1}∇d, and zero for a receding obstacle or one far away.
    np.testing.assert_allclose(
        u / np.linalg.norm(u), (rows[0] / R) / np.linalg.norm(rows[0] / R)
    )
    assert not np.any(obstacle_feedforward(rows, [0.02], -rates, R, 0.1))
    assert not np.any(obstacle_feedforward(rows, [0.5], rates, R, 0.1, lookahead=0.1))
    assert np.any(obstacle_feedforward(rows, [0.12], rates, R, 0.1, lookahead=0.1))


def test_controller_ports(kinematics, spheres):
    controller = HjbAvoidController(kinematics, Q, R, [], spheres)
    context = controller.CreateDefaultContext()
    status = controller.GetOutputPort("avoidance_status").Eval(context)
    assert status[0] == 0.0 and controller.escape_memory(context).status == 0
    assert isinstance(controller.escape_memory(context), EscapeMemory)
    assert controller.HasOutputPort("velocity_command")


# ---------------------------------------------------------------------------
# Diagram simulations (kinematic plant).


SCENARIOS = EPISODE_SCENARIOS


def _kinematic(scenario_name: str, **changes):
    scenario = load_scenario(SCENARIOS, scenario_name)
    scenario.plant.mode = "kinematic"
    for key, value in changes.items():
        setattr(scenario, key, value)
    return scenario


def _after(result, t0: float) -> float:
    return float(np.min(result.clearance[result.times >= t0]))


def test_regulation_obstacle_keeps_clear_and_rests_short_of_its_blocked_goal(spheres):
    """(f) On ``regulation_obstacle`` the paper's law drives the wrist 4 cm
    into the sphere. The start pose itself touches the sphere (−0.09 cm), so
    the clearance is measured from t = 0.3 s. The goal pose is itself in
    contact (its IK configuration puts the wrist into the sphere; measured:
    in each of the 8 IK branches the arm spheres are less than 0.4 cm
    clear), so no controller can converge there and stay 1 cm clear:
    hjb_avoid stops short and comes to rest (its memory then reports a
    stall, status 2)."""
    scenario = _kinematic("regulation_obstacle")
    preflight = run_preflight(scenario)
    obstacle = scenario.obstacles[0]
    goal_clearance = spheres.clearances(
        preflight.target_ik.q, [obstacle.center], [obstacle.radius]
    )
    assert np.min(goal_clearance) < 0.01

    result = run_scenario(
        scenario,
        preflight=preflight,
        controller_factory=positional_factory(make_hjb_avoid_controller),
    )
    assert _after(result, 0.3) >= 0.01
    assert not result.converged
    assert result.final_sign_flips == 0
    assert np.max(np.abs(result.u[-125:])) < 1e-3  # at rest
    assert result.final_rms_error < 0.05


def test_regulation_obstacle_with_a_clear_goal_converges_around_the_sphere():
    """(f) The same start and sphere with the target moved 12 cm, to
    [0, -0.3, 0.45] m, where the goal configuration is 11 cm clear of the
    sphere: the paper's law collides, hjb_avoid goes round and converges
    within the 5 s."""
    scenario = _kinematic("regulation_obstacle")
    scenario.target.pose.position = [0.0, -0.3, 0.45]
    preflight = run_preflight(scenario)
    result = run_scenario(
        scenario,
        preflight=preflight,
        controller_factory=positional_factory(make_hjb_avoid_controller),
    )
    assert result.converged and result.convergence_time < 5.0
    assert _after(result, 0.3) >= 0.01
    assert result.final_sign_flips == 0
    paper = run_scenario(scenario, preflight=preflight)
    assert paper.min_clearance < 0.0


def test_goal_inside_the_influence_zone_is_reached_with_the_goal_fade(spheres):
    """(f) ``regulation`` with a 4 cm sphere 4 cm above the flange's sphere
    at the goal: the goal configuration is inside the sphere's 10 cm
    influence zone. With the goal fade the arm converges and comes to rest
    there, clear of the sphere; without it the sphere's cost holds the arm
    short of the goal."""
    base = _kinematic("regulation")
    preflight = run_preflight(base)
    q_goal = preflight.target_ik.q
    at_goal = spheres.at(q_goal)
    flange = at_goal.radii.size - 1
    center = at_goal.centers[flange] + (at_goal.radii[flange] + 0.08) * np.array(
        [0.0, 0.0, 1.0]
    )
    obstacle = SphereObstacle(name="above", center=center.tolist(), radius=0.04)
    assert np.min(spheres.clearances(q_goal, [center], [0.04])) == pytest.approx(0.04)
    scenario = _kinematic("regulation", obstacles=[obstacle], duration=6.0)
    faded = run_scenario(
        scenario,
        preflight=preflight,
        controller_factory=positional_factory(make_hjb_avoid_controller),
    )
    assert faded.converged and faded.final_sign_flips == 0
    assert faded.min_clearance > 0.01
    held = run_scenario(
        scenario,
        preflight=preflight,
        controller_factory=positional_factory(
            make_hjb_avoid_controller, goal_fade_radius=0.0
        ),
    )
    assert not held.converged and held.final_rms_error > 3e-3


def test_regulation_without_obstacles_converges_within_5_s():
    """(f) ``regulation``: nothing in range, the law is the weighted-gradient
    HJB law."""
    result = run_scenario(
        _kinematic("regulation"),
        controller_factory=positional_factory(make_hjb_avoid_controller),
    )
    assert result.converged and result.convergence_time < 5.0
    assert result.final_sign_flips == 0
    assert np.nanmax(np.abs(result.hjb_residual[result.saturated == 0])) < 1e-9


def _simulate(scenario, factory):
    """Runs a scenario; returns the errors, commands, times and the
    controller's final escape memory (which run_scenario does not keep)."""
    preflight = run_preflight(scenario)
    hjb = build_diagram(scenario, controller_factory=factory)
    simulator = Simulator(hjb.diagram)
    ApplySimulatorConfig(hjb.station.simulator_config(), simulator)
    context = simulator.get_mutable_context()
    hjb.station.set_initial_positions(hjb.diagram, context, preflight.q0)
    simulator.Initialize()
    simulator.AdvanceTo(scenario.duration + 0.5 * scenario.control_period)
    log = lambda name: hjb.loggers[name].FindLog(context)
    times = log("velocity_command").sample_times()
    steps = times.size - 1
    # Controller logs lag one row behind the station's (see simulate.py).
    u = log("velocity_command").data().T[1 : steps + 1]
    e = log("pose_error").data().T[1 : steps + 1]
    q = log("estimated_state").data().T[:steps, :6]
    clearance, _ = hjb.clearances(times[:steps], q)
    memory = hjb.controller.escape_memory(hjb.controller.GetMyContextFromRoot(context))
    return times[:steps], e, u, clearance, memory


def _local_minimum_scenario(kinematics):
    """A regulation task with a 5 cm sphere midway on the straight line
    between the start and goal positions (task t08s1 of the benchmark's
    seed-2024 task set): the plain gradient stalls against it."""
    q0 = [1.9945, -0.5819, -0.6409, -2.0522, 0.3476, 0.7787]
    X_r = np.array([-0.3670, 0.6751, 0.7258, 0.5906, 0.3112, 0.7375, 0.1022])
    midway = 0.5 * (kinematics.pose(q0)[:3] + X_r[:3])
    scenario = _kinematic(
        "regulation",
        name="local_minimum",
        start=StartConfig(joint_positions=q0),
        target=FixedTarget(
            pose=PoseConfig(
                position=X_r[:3].tolist(), quaternion_xyzw=[*X_r[4:], X_r[3]]
            )
        ),
        obstacles=[SphereObstacle(name="midway", center=midway.tolist(), radius=0.05)],
    )
    return scenario


def test_local_minimum_is_detected_and_escaped(kinematics):
    """(g) With escape, the stall is flagged, left sideways and the arm
    converges with positive clearance. (The stall is found at 1.4 s: the
    approach-speed limit slows the arm before the sphere; under 1 s without.)"""
    scenario = _local_minimum_scenario(kinematics)
    scenario.duration = 9.0
    times, e, u, clearance, memory = _simulate(
        scenario, positional_factory(make_hjb_avoid_controller)
    )
    assert memory.escape_onsets >= 1 and memory.first_escape_time < 2.0
    # The escape term fades in: over the 0.3 s after the onset the command
    # changes by under 1 rad/s per tick (measured 0.77; switched on at once
    # and re-choosing its side each tick, 1.92).
    onset = int(np.searchsorted(times, memory.first_escape_time))
    steps = np.linalg.norm(np.diff(u[onset - 1 : onset + 38], axis=0), axis=1)
    assert np.max(steps) < 1.0
    assert memory.status != STATUS_STALLED
    index = metrics.convergence_index(e, scenario.convergence_threshold)
    assert index is not None and times[index] < 9.0
    assert np.min(clearance) > 0.005


def test_local_minimum_without_escape_stalls_and_says_so(kinematics):
    """(g) With escape off, the arm comes to rest at the local minimum (no
    chattering: no sign flips of the command over the last second) and the
    controller reports the stall."""
    scenario = _local_minimum_scenario(kinematics)
    scenario.duration = 6.0
    factory = positional_factory(make_hjb_avoid_controller, escape=False)
    _times, e, u, clearance, memory = _simulate(scenario, factory)
    assert memory.status == STATUS_STALLED and memory.first_stall_time < 2.0
    assert memory.escape_onsets == 0
    assert metrics.convergence_index(e, scenario.convergence_threshold) is None
    assert metrics.rms_error(e)[-1] > 0.1
    assert metrics.sign_flips(u, tail_steps=round(1.0 / PERIOD)) == 0
    assert np.min(clearance) > 0.005


def test_moving_obstacle_feedforward_keeps_clearance(spheres):
    """(h) The arm holds the ``regulation`` goal; a 5 cm sphere crosses at
    1.5 m/s along +x, its path 3 cm below the flange, passing at t = 1 s.
    The obstacle is known to the controller only (SceneGraph does not move
    it), so clearances are the arm spheres' at the logged q and t. The law
    with the obstacle's velocity (cost at c0 + v·t and the feed-forward)
    stays at least 1 cm clear; the same law without the feed-forward (the
    cost still follows the obstacle) gets closer."""
    base = _kinematic("regulation")
    q_goal = run_preflight(base).target_ik.q
    scenario = _kinematic(
        "regulation", start=StartConfig(joint_positions=q_goal.tolist()), duration=2.0
    )
    p = base.target.pose.position
    velocity = np.array([1.5, 0.0, 0.0])
    c0 = np.array(p) + [0.0, 0.0, -0.03] - velocity * 1.0
    obstacle = SphereShape(center=c0.tolist(), radius=0.05, velocity=velocity.tolist())

    def min_clearance(feedforward: bool) -> float:
        factory = lambda context: make_hjb_avoid_controller(
            context.kinematics,
            [obstacle],
            context.spheres,
            obstacle_feedforward=feedforward,
        )
        result = run_scenario(scenario, controller_factory=factory)
        return min(
            float(np.min(spheres.clearances(q, [c0 + velocity * t], [obstacle.radius])))
            for t, q in zip(result.times, result.q, strict=True)
        )

    with_feedforward, without = min_clearance(True), min_clearance(False)
    assert with_feedforward >= 0.01
    assert without < with_feedforward - 0.01
