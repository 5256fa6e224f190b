"""What an episode scenario draws in Meshcat besides SceneGraph's geometry:
the obstacles' influence zones (drawn by the diagram's ``meshcat_overlay``,
moving with their obstacles) and the target frame before the run starts
(the rest is `hjb_drake.sim.viz`)."""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Box, Cylinder, Meshcat, Shape, Sphere

from hjb_drake.apps.episode.scenario import Scenario
from hjb_drake.apps.episode.targets import is_tracking, target_path
from hjb_drake.control.configs import AvoidLawConfig
from hjb_drake.geometry import obstacles as obstacle_geometry
from hjb_drake.geometry.reach import bounding_radius
from hjb_drake.sim.configs import BoxObstacle, CylinderObstacle
from hjb_drake.sim.viz import InfluenceHalo, draw_target, draw_target_frame

# The paper's collision cost w·exp(-k d) is drawn out to where it has fallen
# to this fraction of w.
COST_FRACTION_SHOWN = 0.01

# Points of a moving target's path drawn before the run.
TARGET_PATH_POINTS = 400


def influence_distance(scenario: Scenario) -> float | None:
    """How far beyond an obstacle's surface the scenario's controller feels
    it, m, for the obstacle-aware laws (``clearance_margin`` +
    ``influence_distance``: the cost, taken on the obstacle inflated by the
    margin, is exactly zero beyond); None for the paper's point cost."""
    controller = scenario.controller
    if isinstance(controller, AvoidLawConfig):
        return controller.clearance_margin + controller.influence_distance
    return None


def point_cost_radius(scenario: Scenario) -> float:
    """The distance from an obstacle's centre at which the paper's
    C_o = w exp(-k ‖p - p_j‖) has fallen to COST_FRACTION_SHOWN of w, m."""
    return float(np.log(1.0 / COST_FRACTION_SHOWN) / scenario.collision_cost.k)


def influence_shape(scenario: Scenario, obstacle) -> Shape | None:
    """The zone, in the obstacle's frame, inside which the scenario's
    collision cost is felt: for the obstacle-aware laws the obstacle grown
    by `influence_distance` (a box's sides and a cylinder's radius and
    length alike: the box drawn contains the rounded zone); for the paper's
    point cost, the sphere of `point_cost_radius` about the centre. None
    when that sphere lies inside the obstacle (nothing to draw)."""
    grow = influence_distance(scenario)
    if grow is None:
        radius = point_cost_radius(scenario)
        shape = obstacle_geometry.shape(obstacle)
        return Sphere(radius) if radius > bounding_radius(shape) else None
    if isinstance(obstacle, BoxObstacle):
        return Box(*(np.asarray(obstacle.size, dtype=float) + 2.0 * grow))
    if isinstance(obstacle, CylinderObstacle):
        return Cylinder(
            float(obstacle.radius) + grow, float(obstacle.length) + 2.0 * grow
        )
    return Sphere(float(obstacle.radius) + grow)


def influence_halos(scenario: Scenario) -> list[InfluenceHalo]:
    """The obstacles' influence zones as the overlay draws them (one per
    obstacle that has one), in the scenario's order."""
    halos = []
    for i, obstacle in enumerate(scenario.obstacles):
        shape = influence_shape(scenario, obstacle)
        if shape is None:
            continue
        halos.append(
            InfluenceHalo(
                path=f"hjb/obstacle_influence/{i}_{obstacle.name}",
                shape=shape,
                rotation=obstacle_geometry.rotation(obstacle),
                motion=obstacle_geometry.motion(obstacle),
            )
        )
    return halos


def draw_scenario(meshcat: Meshcat, scenario: Scenario) -> None:
    """Draws what a scenario fixes before it runs: the target frame at t = 0
    and, for a moving target, the path it will follow over the duration
    (the influence zones come with the diagram's overlay)."""
    path = target_path(scenario.target)
    draw_target_frame(meshcat, path.pose(0.0))
    if is_tracking(scenario.target):
        times = np.linspace(0.0, scenario.duration, TARGET_PATH_POINTS)
        draw_target(meshcat, np.array([path.position(t) for t in times]))
