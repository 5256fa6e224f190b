"""The geometry of a scenario's obstacles: Drake shapes and poses, the law's
analytic signed distances, and the paper's virtual collision points.

A scenario's obstacle (``SphereObstacle``, ``BoxObstacle``,
``CylinderObstacle`` in ``hjb_drake.apps.episode.scenario``) is data; this module says
where it is at time t (``center + velocity·t`` plus its waypoint script,
``hjb_drake.geometry.motion``; a fixed orientation), what
Drake ``Shape`` it is, and how the obstacle-aware law sees it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Box, Cylinder, Shape, Sphere
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from hjb_drake.geometry.motion import WaypointMotion, waypoint_motion
from hjb_drake.geometry.shapes import BoxShape, CylinderShape, SphereShape
from hjb_drake.sim.configs import BoxObstacle, CylinderObstacle, SphereObstacle


def velocity(obstacle) -> np.ndarray:
    """The obstacle's constant velocity in W (3,), m/s (its script's comes
    on top: ``CenterMotion.velocity``)."""
    return np.asarray(obstacle.velocity, dtype=float).reshape(3)


@dataclass(frozen=True, eq=False)
class CenterMotion:
    """Where an obstacle's centre is over time: ``start + velocity·t`` plus
    its waypoint script's offset. Build it once (``motion``) where the
    centre is wanted at every tick.

    Attributes:
        start: the obstacle's ``center`` (3,), m.
        constant_velocity: its ``velocity`` (3,), m/s.
        script: its waypoint script, or None.
    """

    start: np.ndarray
    constant_velocity: np.ndarray
    script: WaypointMotion | None = None

    @property
    def moving(self) -> bool:
        """A nonzero velocity, or a script whose waypoints are not all at
        one place."""
        if np.any(self.constant_velocity != 0.0):
            return True
        script = self.script
        return script is not None and bool(np.any(script.offsets != script.offsets[0]))

    def center(self, t: float = 0.0) -> np.ndarray:
        """The centre at time t (3,), m."""
        c = self.start + self.constant_velocity * float(t)
        return c if self.script is None else c + self.script.offset(t)

    def velocity(self, t: float = 0.0) -> np.ndarray:
        """The centre's velocity at time t (3,), m/s."""
        v = self.constant_velocity
        return v if self.script is None else v + self.script.rate(t)

    def max_speed(self) -> float:
        """The fastest the centre moves, m/s (a bound: the constant speed
        plus the script's largest)."""
        speed = float(np.linalg.norm(self.constant_velocity))
        return speed if self.script is None else speed + self.script.max_speed()


def motion(obstacle) -> CenterMotion:
    """The obstacle's ``CenterMotion`` (its centre, velocity and script)."""
    return CenterMotion(
        start=np.asarray(obstacle.center, dtype=float).reshape(3),
        constant_velocity=velocity(obstacle),
        script=waypoint_motion(
            getattr(obstacle, "waypoints", ()),
            getattr(obstacle, "interpolation", "linear"),
        ),
    )


def is_moving(obstacle) -> bool:
    return motion(obstacle).moving


def center(obstacle, t: float = 0.0) -> np.ndarray:
    """The obstacle's centre at time t (3,): the paper's collision point."""
    return motion(obstacle).center(t)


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
    script = motion(obstacle).script
    R_WO = rotation(obstacle).matrix()
    if isinstance(obstacle, BoxObstacle):
        return BoxShape(
            center=tuple(obstacle.center),
            half_size=tuple(0.5 * np.asarray(obstacle.size, dtype=float)),
            rotation=R_WO,
            velocity=tuple(v),
            motion=script,
            name=obstacle.name,
        )
    if isinstance(obstacle, CylinderObstacle):
        return CylinderShape(
            center=tuple(obstacle.center),
            radius=float(obstacle.radius),
            half_length=0.5 * float(obstacle.length),
            rotation=R_WO,
            velocity=tuple(v),
            motion=script,
            name=obstacle.name,
        )
    return SphereShape(
        center=tuple(obstacle.center),
        radius=float(obstacle.radius),
        velocity=tuple(v),
        motion=script,
        name=obstacle.name,
    )
