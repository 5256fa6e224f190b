"""What an episode scenario draws in Meshcat before it runs: the obstacles'
influence spheres and the target frame (the rest is `hjb_drake.sim.viz`)."""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Meshcat, Rgba, Sphere
from pydrake.math import RigidTransform

from hjb_drake.apps.episode.scenario import Scenario
from hjb_drake.apps.episode.targets import target_path
from hjb_drake.control.configs import AvoidLawConfig
from hjb_drake.sim.viz import draw_target_frame

INFLUENCE_RGBA = Rgba(0.9, 0.3, 0.1, 0.15)
# The paper's collision cost w·exp(-k d) is drawn out to where it has fallen
# to this fraction of w.
COST_FRACTION_SHOWN = 0.01


def influence_radius(scenario: Scenario, obstacle) -> float:
    """The radius, about the obstacle's centre, inside which the scenario's
    collision cost is felt: for ``law: hjb_avoid``, the obstacle's radius
    plus its ``clearance_margin`` and ``influence_distance`` (the cost,
    taken on the obstacle inflated by the margin, is exactly zero beyond);
    for
    the paper's C_o = w exp(-k ‖p - p_j‖), the distance from the centre at
    which it has fallen to COST_FRACTION_SHOWN of w."""
    controller = scenario.controller
    if isinstance(controller, AvoidLawConfig):
        return (
            obstacle.radius
            + controller.clearance_margin
            + controller.influence_distance
        )
    return float(np.log(1.0 / COST_FRACTION_SHOWN) / scenario.collision_cost.k)


def draw_obstacle_influence(meshcat: Meshcat, scenario: Scenario) -> None:
    """Draws a translucent sphere around each obstacle out to its
    `influence_radius` (the obstacles themselves are SceneGraph geometry)."""
    meshcat.Delete("hjb/obstacle_influence")
    for i, obstacle in enumerate(scenario.obstacles):
        path = f"hjb/obstacle_influence/{i}_{obstacle.name}"
        radius = max(influence_radius(scenario, obstacle), obstacle.radius)
        meshcat.SetObject(path, Sphere(radius), INFLUENCE_RGBA)
        meshcat.SetTransform(path, RigidTransform(np.asarray(obstacle.center, float)))


def draw_scenario(meshcat: Meshcat, scenario: Scenario) -> None:
    """Draws what a scenario fixes before it runs: the obstacles' influence
    spheres and, for a fixed target, the target frame."""
    draw_obstacle_influence(meshcat, scenario)
    draw_target_frame(meshcat, target_path(scenario.target).pose(0.0))
