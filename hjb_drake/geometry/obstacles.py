"""The geometry of a scenario's obstacles: Drake shapes and poses, the law's
analytic signed distances, and the paper's virtual collision points.

A scenario's obstacle (``SphereObstacle``, ``BoxObstacle``,
``CylinderObstacle`` in ``hjb_drake.apps.episode.scenario``) is data; this module says
where it is at time t (``center + velocity·t``, a fixed orientation), what
Drake ``Shape`` it is, and how the obstacle-aware law sees it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.geometry import Box, Cylinder, Shape, Sphere
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from hjb_drake.geometry.shapes import BoxShape, CylinderShape, SphereShape
from hjb_drake.sim.configs import BoxObstacle, CylinderObstacle, SphereObstacle


def velocity(obstacle) -> np.ndarray:
    """The obstacle's constant velocity in W (3,), m/s."""
    return np.asarray(obstacle.velocity, dtype=float).reshape(3)


def is_moving(obstacle) -> bool:
    return bool(np.any(velocity(obstacle) != 0.0))


def center(obstacle, t: float = 0.0) -> np.ndarray:
    """The obstacle's centre at time t (3,): the paper's collision point."""
    return np.asarray(obstacle.center, dtype=float).reshape(3) + velocity(obstacle) * t


def centers(obstacles: Sequence, t: float = 0.0) -> np.ndarray:
    """The centres of `obstacles` at time t (O, 3)."""
    return np.array([center(o, t) for o in obstacles], dtype=float).reshape(-1, 3)


def rotation(obstacle) -> RotationMatrix:
    """R_WO, the obstacle frame's orientation (identity for a sphere)."""
    if isinstance(obstacle, SphereObstacle):
        return RotationMatrix()
    return RotationMatrix(RollPitchYaw(np.radians(obstacle.rpy_deg)))


def pose(obstacle, t: float = 0.0) -> RigidTransform:
    """X_WO at time t."""
    return RigidTransform(rotation(obstacle), center(obstacle, t))


def shape(obstacle) -> Shape:
    """The Drake shape of an obstacle, in its own frame O."""
    if isinstance(obstacle, BoxObstacle):
        return Box(*np.asarray(obstacle.size, dtype=float))
    if isinstance(obstacle, CylinderObstacle):
        return Cylinder(float(obstacle.radius), float(obstacle.length))
    return Sphere(float(obstacle.radius))


def law_obstacle(obstacle):
    """The obstacle as a ``hjb_drake.geometry.shapes`` shape, whose signed
    distance the avoidance law computes (the law's and the baselines'
    analytic geometry)."""
    v = velocity(obstacle)
    R_WO = rotation(obstacle).matrix()
    if isinstance(obstacle, BoxObstacle):
        return BoxShape(
            center=tuple(obstacle.center),
            half_size=tuple(0.5 * np.asarray(obstacle.size, dtype=float)),
            rotation=R_WO,
            velocity=tuple(v),
            name=obstacle.name,
        )
    if isinstance(obstacle, CylinderObstacle):
        return CylinderShape(
            center=tuple(obstacle.center),
            radius=float(obstacle.radius),
            half_length=0.5 * float(obstacle.length),
            rotation=R_WO,
            velocity=tuple(v),
            name=obstacle.name,
        )
    return SphereShape(
        center=tuple(obstacle.center),
        radius=float(obstacle.radius),
        velocity=tuple(v),
        name=obstacle.name,
    )
