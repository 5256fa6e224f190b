"""The reach bound (hjb_drake.geometry.reach) and the episode's minimum
clearance it lets skip samples for."""

import numpy as np
import pytest
from pydrake.geometry import Box, Capsule, Cylinder, Ellipsoid, HalfSpace, Sphere
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from hjb_drake.apps.episode.diagram import build_diagram
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import load_scenario
from hjb_drake.geometry.reach import bounding_radius, geometry_reach
from hjb_drake.model.arm import add_ur10_model
from hjb_drake.sim.configs import BoxObstacle, SphereObstacle
from hjb_drake.sim.station import arm_geometry_ids


@pytest.mark.parametrize(
    "shape, radius",
    [
        (Sphere(0.1), 0.1),
        (Box(0.2, 0.4, 0.4), 0.3),
        (Cylinder(0.3, 0.8), 0.5),
        (Capsule(0.1, 0.6), 0.4),
        (Ellipsoid(0.1, 0.5, 0.2), 0.5),
        (HalfSpace(), None),
    ],
)
def test_bounding_radius_of_each_shape(shape, radius):
    assert bounding_radius(shape) == (None if radius is None else pytest.approx(radius))


def _shape_corners(shape) -> np.ndarray:
    """Points on the shape's boundary farthest from its centre (3, K)."""
    if isinstance(shape, Cylinder):
        r, h = shape.radius(), 0.5 * shape.length()
        angles = np.linspace(0.0, 2.0 * np.pi, 8, endpoint=False)
        rim = np.stack([r * np.cos(angles), r * np.sin(angles), np.full(8, h)])
        return np.hstack([rim, rim * [[1.0], [1.0], [-1.0]]])
    radius = bounding_radius(shape)
    return radius * np.vstack([np.eye(3), -np.eye(3)])


def test_no_point_of_the_arms_geometry_moves_farther_than_its_reach():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    add_ur10_model(plant)
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    ids = arm_geometry_ids(plant, scene_graph)
    reach = geometry_reach(plant, inspector, ids)
    assert reach.shape == (len(ids), plant.num_positions())
    # About the base joint the arm reaches out more than a metre.
    assert reach[:, 0].max() > 1.0
    context = plant.CreateDefaultContext()

    def points(q):
        plant.SetPositions(context, q)
        out = []
        for geometry_id in ids:
            body = plant.GetBodyFromFrameId(inspector.GetFrameId(geometry_id))
            X_WG = plant.EvalBodyPoseInWorld(context, body) @ (
                inspector.GetPoseInFrame(geometry_id)
            )
            out.append(X_WG.multiply(_shape_corners(inspector.GetShape(geometry_id))))
        return out

    rng = np.random.default_rng(2)
    tightest = 0.0
    for _ in range(100):
        q = rng.uniform(-3.0, 3.0, 6)
        dq = rng.normal(0.0, 10.0 ** rng.uniform(-3.0, -0.5), 6)
        for before, after, bound in zip(
            points(q), points(q + dq), reach @ np.abs(dq), strict=True
        ):
            moved = np.linalg.norm(after - before, axis=0).max()
            assert moved <= bound + 1e-12
            tightest = max(tightest, moved / bound if bound > 0 else 0.0)
    assert tightest > 0.3


@pytest.fixture(scope="module")
def obstacle_result(scenarios_file):
    scenario = load_scenario(scenarios_file, "regulation_obstacle")
    scenario.plant.mode = "kinematic"
    scenario.duration = 4.0
    # A sphere moving across the arm's way and a box near its goal.
    scenario.obstacles = [
        SphereObstacle(
            name="crossing", center=[0.0, -0.6, 0.4], radius=0.05, velocity=[0, 0.2, 0]
        ),
        BoxObstacle(name="box", center=[-0.3, 0.3, 0.3], size=[0.1, 0.1, 0.1]),
    ]
    return scenario, run_scenario(scenario)


def test_the_minimum_from_some_samples_is_the_series_minimum(obstacle_result):
    scenario, result = obstacle_result
    hjb = build_diagram(scenario)
    minimum, evaluated = hjb.arm_clearance_minimum(result.times, result.q)
    assert minimum == result.clearance.min() == result.min_clearance
    shown = np.isfinite(evaluated)
    # Every sample it evaluated is the series' own number; it skipped some.
    np.testing.assert_array_equal(evaluated[shown], result.clearance[shown])
    assert 0 < shown.sum() < 0.8 * shown.size
    assert shown[np.argmin(result.clearance)]
    # Without a bound (a shape it does not cover) it evaluates them all.
    hjb._arm_reach = None
    minimum, evaluated = hjb.arm_clearance_minimum(result.times, result.q)
    assert minimum == result.min_clearance
    np.testing.assert_array_equal(evaluated, result.clearance)


def test_a_run_without_the_clearance_series_scores_the_same(obstacle_result):
    scenario, result = obstacle_result
    summary_only = run_scenario(scenario, clearance_series=False)
    assert summary_only.min_clearance == result.min_clearance
    assert summary_only.collided == result.collided
    np.testing.assert_array_equal(
        summary_only.end_effector_clearance, result.end_effector_clearance
    )
    assert np.isnan(summary_only.clearance).any()
    assert summary_only.antc == result.antc


def test_the_minimum_of_one_sample_and_of_none(obstacle_result):
    scenario, result = obstacle_result
    hjb = build_diagram(scenario)
    minimum, evaluated = hjb.arm_clearance_minimum(result.times[:1], result.q[:1])
    assert minimum == result.clearance[0] and evaluated.tolist() == [minimum]
    minimum, evaluated = hjb.arm_clearance_minimum([], np.zeros((0, 6)))
    assert minimum == np.inf and evaluated.size == 0
