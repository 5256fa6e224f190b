"""The compiled parts of hjb_avoid's tick against their definitions.

The arm spheres' compiled kinematics against Drake's queries, the
clearance kernel against ``hjb_drake.geometry.shapes``' signed distances
and a direct statement of the cost, the compiled guard against numpy's
eigendecomposition, and the controllers' compiled pose against Drake's.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hjb_drake.control.avoid.cost import (
    clearance_cost_and_gradient,
    compact_support_cost,
    penetration_stiffness,
    watched_pair_arrays,
)
from hjb_drake.control.avoid.filters import guarded_feedback
from hjb_drake.geometry.shapes import (
    BoxShape,
    CylinderShape,
    SphereShape,
    pack_obstacles,
)
from hjb_drake.task_space import pose_error


@settings(max_examples=60, deadline=None)
@given(q=st.lists(st.floats(-2 * np.pi, 2 * np.pi), min_size=6, max_size=6))
def test_compiled_sphere_kinematics_are_drakes(spheres, q):
    """ArmSpheres.at(q, compiled=True): every centre and its translational
    Jacobian, Drake's (the default ``at``) to rounding."""
    q = np.array(q)
    drake = spheres.at(q)
    compiled = spheres.at(q, compiled=True)
    assert spheres.has_compiled_chain
    np.testing.assert_allclose(compiled.centers, drake.centers, rtol=0, atol=1e-12)
    np.testing.assert_allclose(compiled.jacobians, drake.jacobians, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(compiled.radii, drake.radii)


def _scene(rng, points, count):
    """Obstacles of every kind near `points`, some rotated, some moving."""
    obstacles = []
    for i in range(count):
        center = points[rng.integers(points.shape[0])] + rng.normal(0.0, 0.1, 3)
        rotation = np.linalg.qr(rng.normal(size=(3, 3)))[0] if i % 2 else None
        velocity = rng.normal(0.0, 0.3, 3) if rng.random() < 0.4 else None
        kind = i % 3
        if kind == 0:
            obstacles.append(
                SphereShape(
                    center=tuple(center),
                    radius=float(rng.uniform(0.02, 0.2)),
                    velocity=(0.0, 0.0, 0.0) if velocity is None else tuple(velocity),
                )
            )
        elif kind == 1:
            obstacles.append(
                BoxShape(
                    center=center,
                    half_size=rng.uniform(0.02, 0.2, 3),
                    rotation=rotation,
                    velocity=velocity,
                )
            )
        else:
            obstacles.append(
                CylinderShape(
                    center=center,
                    radius=float(rng.uniform(0.02, 0.2)),
                    half_length=float(rng.uniform(0.02, 0.3)),
                    rotation=rotation,
                    velocity=velocity,
                )
            )
    return obstacles


@pytest.mark.parametrize("seed", range(6))
def test_the_kernels_pairs_are_the_shapes_distances(spheres, seed):
    """The clearance kernel's clearances, watched pairs, normals and rates
    are those of shapes' numpy signed distances (the definition), with
    points inside obstacles and on their medial planes included."""
    rng = np.random.default_rng(seed)
    at = spheres.at(rng.uniform(-3.0, 3.0, 6), compiled=True)
    obstacles = _scene(rng, at.centers, 7)
    # Some sphere centres at obstacles' centres (inside, on every medial
    # plane of a box: the normals' fallbacks).
    centers = at.centers.copy()
    for b, obstacle in zip((3, 20, 30), obstacles, strict=False):
        centers[b] = np.asarray(obstacle.center, dtype=float)
    packed = pack_obstacles(obstacles)
    t, D, lookahead, margin = 0.4, 0.15, 0.3, 0.01
    clearances, o, b, d, normals, rates = watched_pair_arrays(
        packed,
        centers,
        at.radii,
        t=t,
        influence_distance=D,
        lookahead=lookahead,
        margin=margin,
    )
    sd, sd_normals = packed.signed_distances(centers, t)
    np.testing.assert_allclose(clearances, (sd - at.radii).T, rtol=0, atol=1e-12)
    np.testing.assert_allclose(normals, sd_normals[o, b], rtol=0, atol=1e-12)
    expected_rates = -np.einsum("opk,ok->op", sd_normals, packed.velocities)
    np.testing.assert_allclose(rates, expected_rates[o, b], rtol=0, atol=1e-12)
    # Watched: inside the influence distance, or reaching it within the
    # look-ahead; obstacle by obstacle, spheres in order.
    inflated = (sd - at.radii) - margin
    watched = inflated < D + lookahead * np.maximum(-expected_rates, 0.0)
    o_expected, b_expected = np.nonzero(watched)
    np.testing.assert_array_equal(o, o_expected)
    np.testing.assert_array_equal(b, b_expected)
    np.testing.assert_allclose(d, inflated[o, b], rtol=0, atol=1e-12)
    assert o.size > 0 and (d < 0.0).any()


@pytest.mark.parametrize("seed", range(6))
def test_the_clearance_terms_are_the_costs_sums(spheres, seed):
    """C, ∇C, the Gauss-Newton Hessian, their moving part and the static
    pairs' penetration term, as their sums over the watched pairs state
    them (numpy, from shapes' distances and Drake's sphere Jacobians)."""
    rng = np.random.default_rng(100 + seed)
    q = rng.uniform(-3.0, 3.0, 6)
    drake = spheres.at(q)
    obstacles = _scene(rng, drake.centers, 6)
    packed = pack_obstacles(obstacles)
    w, k, D, t, lookahead, margin = 2.0, 8.0, 0.2, 0.3, 0.3, 0.01
    terms = clearance_cost_and_gradient(
        drake.centers,
        drake.radii,
        drake.jacobians,
        packed,
        w=w,
        k=k,
        influence_distance=D,
        t=t,
        lookahead=lookahead,
        margin=margin,
    )
    sd, normals = packed.signed_distances(drake.centers, t)
    d = sd - drake.radii - margin
    rates = -np.einsum("opk,ok->op", normals, packed.velocities)
    o, b = np.nonzero(d < D + lookahead * np.maximum(-rates, 0.0))
    g = np.einsum("pk,pkn->pn", normals[o, b], drake.jacobians[b])
    phi, dphi, ddphi = compact_support_cost(d[o, b], w, k, D)
    moving = packed.moving[o]
    static_inside = ~moving & (d[o, b] < 0.0)
    depth = np.minimum(d[o, b], 0.0) * ~moving
    stiffness = penetration_stiffness(w, k, D, margin)

    def close(actual, expected):
        np.testing.assert_allclose(actual, expected, rtol=1e-12, atol=1e-12)

    close(terms.rows, g)
    close(terms.cost, phi.sum())
    close(terms.gradient, dphi @ g)
    close(terms.hessian, (g * ddphi[:, None]).T @ g)
    close(terms.moving_cost, phi[moving].sum())
    close(terms.moving_gradient, dphi[moving] @ g[moving])
    close(terms.moving_hessian, (g[moving] * ddphi[moving, None]).T @ g[moving])
    close(terms.penetration_cost, stiffness * (depth * depth).sum())
    close(terms.penetration_gradient, (2.0 * stiffness * depth) @ g)
    close(
        terms.penetration_hessian,
        2.0 * stiffness * (g[static_inside].T @ g[static_inside]),
    )
    close(terms.clearances, (sd - drake.radii).T)
    assert o.size > 0


def _guarded_by_numpy(direction, magnitude, J, Q, R, H, period, fraction, floor):
    """The guard as its docstring states it, with numpy's eigh."""
    scale = 1.0 / np.sqrt(R)
    H_hat = scale[:, None] * ((J.T * Q) @ J + H) * scale[None, :]
    H_hat = 0.5 * (H_hat + H_hat.T)
    norm = np.linalg.norm(direction)
    gain = period * magnitude / norm
    lambdas, V = np.linalg.eigh(H_hat)
    lambdas = np.maximum(lambdas, floor * max(lambdas[-1], 0.0))
    gains = gain * lambdas
    scales = np.where(gains > fraction, fraction / np.where(gains > 0, gains, 1), 1.0)
    z = -(magnitude / norm) * (V @ (scales * (V.T @ direction)))
    return scale * z, np.linalg.norm(z) / magnitude


@pytest.mark.parametrize("floor", [1.0, 0.1])
def test_the_compiled_guard_is_its_definition(kinematics, floor):
    """guarded_feedback: the unguarded feedback, and past the bound the
    mode-wise scaled one and its speed ratio, as numpy states them."""
    rng = np.random.default_rng(7)
    R = np.array([0.5] * 3 + [1.0] * 3)
    Q = np.array([100.0] * 3 + [10.0] * 3)
    scaled = 0
    for _ in range(40):
        J = kinematics.jacobian(rng.uniform(-3.0, 3.0, 6))
        A = rng.normal(size=(6, 2))
        H = 50.0 * (A @ A.T)
        direction = rng.normal(size=6)
        magnitude = float(rng.uniform(0.5, 20.0))
        unguarded, feedback, ratio = guarded_feedback(
            direction, magnitude, J, Q, R, H, 1e-9, True, 0.008, 0.9, floor, 1 - 1e-9
        )
        np.testing.assert_allclose(
            unguarded,
            -(direction / np.linalg.norm(direction)) * magnitude / np.sqrt(R),
            rtol=1e-13,
        )
        expected, expected_ratio = _guarded_by_numpy(
            direction, magnitude, J, Q, R, H, 0.008, 0.9, floor
        )
        np.testing.assert_allclose(feedback, expected, rtol=1e-10, atol=1e-12)
        assert ratio == pytest.approx(expected_ratio, rel=1e-10)
        scaled += ratio < 1.0
    assert scaled > 10
    # Off (no period), or nothing to steer by: the feedback as it is, or 0.
    off = guarded_feedback(
        direction, magnitude, J, Q, R, H, 1e-9, False, 0.0, 0.0, floor, 1 - 1e-9
    )
    np.testing.assert_array_equal(off[1], off[0])
    assert off[2] == 1.0
    zero = guarded_feedback(
        np.zeros(6), magnitude, J, Q, R, H, 1e-9, True, 0.008, 0.9, floor, 1 - 1e-9
    )
    np.testing.assert_array_equal(zero[1], np.zeros(6))


def test_the_avoid_controllers_compiled_pose_is_drakes(kinematics, spheres):
    """hjb_avoid's tick takes X, J and e from the compiled chain
    (compiled_kinematics): Drake's pose, Jacobian and task_space's pose
    error to rounding."""
    from hjb_drake.control.baselines import BASELINE_CONFIGS
    from hjb_drake.control.configs import HjbConfig, HjbReachConfig
    from hjb_drake.control.registry import ControllerContext, make_controller
    from hjb_drake.sim.configs import CollisionCostConfig
    from hjb_drake.systems.avoid_controller import make_hjb_avoid_controller

    controller = make_hjb_avoid_controller(kinematics, [], spheres)
    # The HJB laws with obstacles tick on the chain; the paper's law (its
    # own compiled tick aside) and the baselines on Drake's queries.
    context = ControllerContext(kinematics, [], CollisionCostConfig(), lambda: spheres)
    for config in (HjbReachConfig(), HjbConfig(), BASELINE_CONFIGS["svf_clik"]()):
        chained = make_controller(config, context)._kinematics_chain is not None
        assert chained == isinstance(config, HjbReachConfig), config
    assert controller._kinematics_chain is not None
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.uniform(-2 * np.pi, 2 * np.pi, 6)
        X_r = kinematics.pose(q + rng.normal(0.0, 0.5, 6))
        X, J, e = controller._chain_pose_and_error(q, X_r)
        X_drake, J_drake = kinematics.pose_and_jacobian(q)
        np.testing.assert_allclose(X[:3], X_drake[:3], rtol=0, atol=1e-12)
        sign = 1.0 if X[3:] @ X_drake[3:] > 0 else -1.0
        np.testing.assert_allclose(X[3:], sign * X_drake[3:], rtol=0, atol=1e-12)
        np.testing.assert_allclose(J, J_drake, rtol=0, atol=1e-12)
        np.testing.assert_allclose(e, pose_error(X_drake, X_r), rtol=0, atol=1e-11)
