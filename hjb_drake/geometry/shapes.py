"""The obstacle shapes the avoidance law sees, and their signed distance.

Analytic boxes, cylinders and spheres, each posed at ``center + velocity·t``
with a fixed orientation (pure numpy). ``hjb_drake.geometry.obstacles``
builds them from a scenario's obstacles (``law_obstacle``); any object with
``center`` and ``radius`` (and optionally ``velocity``) counts as a sphere.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BoxShape:
    """A box, axis-aligned in its own frame O.

    Attributes:
        center: p_WO, the box centre in W (3,), m, at t = 0.
        half_size: half the side lengths along O's x, y, z (3,), m.
        rotation: R_WO (3, 3); identity when None.
        velocity: constant translational velocity in W (3,), m/s; None = 0.
        name: a label.
    """

    center: Sequence[float]
    half_size: Sequence[float]
    rotation: np.ndarray | None = None
    velocity: Sequence[float] | None = None
    name: str = "box"


@dataclass(frozen=True)
class CylinderShape:
    """A solid cylinder whose axis is the z axis of its own frame O.

    Attributes:
        center: p_WO, the centre of the cylinder in W (3,), m, at t = 0.
        radius: m.
        half_length: half the length along O's z, m.
        rotation: R_WO (3, 3); identity when None.
        velocity: constant translational velocity in W (3,), m/s; None = 0.
        name: a label.
    """

    center: Sequence[float]
    radius: float
    half_length: float
    rotation: np.ndarray | None = None
    velocity: Sequence[float] | None = None
    name: str = "cylinder"


@dataclass(frozen=True)
class SphereShape:
    """A sphere at a constant velocity (zero by default); any object with
    ``center``, ``radius`` and optionally ``velocity`` (such as the
    scenario's ``SphereObstacle``) is treated the same way.

    Attributes:
        center: centre in W at t = 0 (3,), m.
        radius: m.
        velocity: constant velocity in W (3,), m/s.
        name: a label.
    """

    center: Sequence[float]
    radius: float
    velocity: Sequence[float] = (0.0, 0.0, 0.0)
    name: str = "sphere"


def obstacle_velocity(obstacle) -> np.ndarray:
    """Returns the obstacle's constant velocity in W (3,), zero if it has
    none."""
    v = getattr(obstacle, "velocity", None)
    return np.zeros(3) if v is None else np.asarray(v, dtype=float).reshape(3)


def obstacle_center(obstacle, t: float = 0.0) -> np.ndarray:
    """Returns the obstacle's centre at time t: ``c0 + v·t`` (3,)."""
    return np.asarray(obstacle.center, dtype=float).reshape(3) + obstacle_velocity(
        obstacle
    ) * float(t)


def _unit_rows(
    vectors: np.ndarray, fallback: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rows (last axis) normalized, `fallback` where a row is zero; also the
    norms."""
    norms = np.linalg.norm(vectors, axis=-1)
    safe = np.where(norms > 0.0, norms, 1.0)
    units = np.where((norms > 0.0)[..., None], vectors / safe[..., None], fallback)
    return units, norms


def _rotation(obstacle) -> np.ndarray:
    rotation = getattr(obstacle, "rotation", None)
    return np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)


_X_AXIS = np.array([1.0, 0.0, 0.0])
_Z_AXIS = np.array([0.0, 0.0, 1.0])

# The kernels below take K obstacles of one kind at once (their centres at
# the time of the query, (K, 3), and their sizes) and P points (P, 3), and
# return (d (K, P), normals (K, P, 3)) with the conventions of
# signed_distance_to_obstacle.


def _sphere_distances(points, centers, radii):
    offsets = points[None, :, :] - centers[:, None, :]
    normals, norms = _unit_rows(offsets, _Z_AXIS)
    return norms - radii[:, None], normals


def _box_distances(points, centers, rotations, half_sizes):
    p = (points[None, :, :] - centers[:, None, :]) @ rotations  # in O
    h = half_sizes[:, None, :]
    sign = np.where(p >= 0.0, 1.0, -1.0)
    excess = np.abs(p) - h
    outside = np.maximum(excess, 0.0)
    outside_norm = np.linalg.norm(outside, axis=-1)
    # Inside: the nearest face is the one of the largest (least negative)
    # excess; its outward normal is the gradient.
    axis = np.argmax(excess, axis=-1)[..., None]
    inside_normal = np.zeros_like(p)
    np.put_along_axis(
        inside_normal, axis, np.take_along_axis(sign, axis, axis=-1), axis=-1
    )
    is_outside = outside_norm > 0.0
    safe = np.where(is_outside, outside_norm, 1.0)
    normal_O = np.where(
        is_outside[..., None], sign * outside / safe[..., None], inside_normal
    )
    distance = np.where(is_outside, outside_norm, np.max(excess, axis=-1))
    return distance, normal_O @ rotations.transpose(0, 2, 1)


def _cylinder_distances(points, centers, rotations, radii, half_lengths):
    p = (points[None, :, :] - centers[:, None, :]) @ rotations  # in O
    planar = p.copy()
    planar[..., 2] = 0.0
    radial, r = _unit_rows(planar, _X_AXIS)
    axial = np.where(p[..., 2] >= 0.0, 1.0, -1.0)
    excess = np.stack(
        [r - radii[:, None], np.abs(p[..., 2]) - half_lengths[:, None]], axis=-1
    )
    outside = np.maximum(excess, 0.0)
    outside_norm = np.linalg.norm(outside, axis=-1)
    is_outside = outside_norm > 0.0
    safe = np.where(is_outside, outside_norm, 1.0)
    outside_normal = (
        outside[..., :1] * radial + (outside[..., 1] * axial)[..., None] * _Z_AXIS
    ) / safe[..., None]
    to_side = excess[..., 0] >= excess[..., 1]
    inside_normal = np.where(to_side[..., None], radial, axial[..., None] * _Z_AXIS)
    normal_O = np.where(is_outside[..., None], outside_normal, inside_normal)
    distance = np.where(is_outside, outside_norm, np.max(excess, axis=-1))
    return distance, normal_O @ rotations.transpose(0, 2, 1)


@dataclass(frozen=True)
class ObstacleArrays:
    """Obstacles packed into arrays, kind by kind, for the signed distance of
    many points to all of them at once (``pack_obstacles`` builds it; pack
    once, query every tick).

    Attributes:
        centers: the centres at t = 0 (O, 3), in the obstacles' order.
        velocities: their constant velocities (O, 3).
        moving: whether each has a nonzero velocity (O,).
        sphere_index, box_index, cylinder_index: the positions (in the
            obstacles' order) of the spheres, boxes and cylinders.
        sphere_radii: (S,).
        box_rotations, box_half_sizes: R_WO (B, 3, 3) and half sizes (B, 3).
        cylinder_rotations, cylinder_radii, cylinder_half_lengths: R_WO
            (C, 3, 3), radii (C,) and half lengths (C,).
    """

    centers: np.ndarray
    velocities: np.ndarray
    moving: np.ndarray
    sphere_index: np.ndarray
    sphere_radii: np.ndarray
    box_index: np.ndarray
    box_rotations: np.ndarray
    box_half_sizes: np.ndarray
    cylinder_index: np.ndarray
    cylinder_rotations: np.ndarray
    cylinder_radii: np.ndarray
    cylinder_half_lengths: np.ndarray

    @property
    def count(self) -> int:
        return self.centers.shape[0]

    def centers_at(self, t: float = 0.0) -> np.ndarray:
        """The centres at time t, ``c0 + v·t`` (O, 3)."""
        if not self.moving.any():
            return self.centers
        return self.centers + self.velocities * float(t)

    def signed_distances(self, points, t: float = 0.0):
        """Returns the signed distance of every point to every obstacle and
        its gradient, as ``signed_distance_to_obstacle`` for each obstacle.

        Args:
            points: query points in W (P, 3).
            t: time, s.

        Returns:
            ``(d, normals)``: d (O, P), obstacle-major, negative inside;
            normals (O, P, 3), the unit outward gradients ∂d/∂p in W.
        """
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        centers = self.centers_at(t)
        parts = []
        if self.sphere_index.size:
            parts.append(
                (
                    self.sphere_index,
                    _sphere_distances(
                        points, centers[self.sphere_index], self.sphere_radii
                    ),
                )
            )
        if self.box_index.size:
            parts.append(
                (
                    self.box_index,
                    _box_distances(
                        points,
                        centers[self.box_index],
                        self.box_rotations,
                        self.box_half_sizes,
                    ),
                )
            )
        if self.cylinder_index.size:
            parts.append(
                (
                    self.cylinder_index,
                    _cylinder_distances(
                        points,
                        centers[self.cylinder_index],
                        self.cylinder_rotations,
                        self.cylinder_radii,
                        self.cylinder_half_lengths,
                    ),
                )
            )
        if len(parts) == 1:
            return parts[0][1]  # one kind: already in the obstacles' order
        d = np.empty((self.count, points.shape[0]))
        normals = np.empty((self.count, points.shape[0], 3))
        for index, (d_kind, normals_kind) in parts:
            d[index] = d_kind
            normals[index] = normals_kind
        return d, normals


def pack_obstacles(obstacles: Sequence) -> ObstacleArrays:
    """Returns the obstacles as ``ObstacleArrays``: ``BoxShape``,
    ``CylinderShape``, or anything with ``center`` and ``radius`` (a sphere),
    each with an optional ``velocity``, as ``signed_distance_to_obstacle``
    reads them."""
    obstacles = list(obstacles)
    kinds = [
        "box"
        if isinstance(o, BoxShape)
        else "cylinder"
        if isinstance(o, CylinderShape)
        else "sphere"
        for o in obstacles
    ]

    def index(kind):
        return np.array([i for i, k in enumerate(kinds) if k == kind], dtype=int)

    def of(kind):
        return [o for o, k in zip(obstacles, kinds, strict=True) if k == kind]

    def rotations(kind):
        return np.array([_rotation(o) for o in of(kind)], dtype=float).reshape(-1, 3, 3)

    velocities = np.array(
        [obstacle_velocity(o) for o in obstacles], dtype=float
    ).reshape(-1, 3)
    return ObstacleArrays(
        centers=np.array(
            [np.asarray(o.center, dtype=float).reshape(3) for o in obstacles],
            dtype=float,
        ).reshape(-1, 3),
        velocities=velocities,
        moving=np.any(velocities != 0.0, axis=1),
        sphere_index=index("sphere"),
        sphere_radii=np.array([float(o.radius) for o in of("sphere")], dtype=float),
        box_index=index("box"),
        box_rotations=rotations("box"),
        box_half_sizes=np.array(
            [np.asarray(o.half_size, dtype=float).reshape(3) for o in of("box")],
            dtype=float,
        ).reshape(-1, 3),
        cylinder_index=index("cylinder"),
        cylinder_rotations=rotations("cylinder"),
        cylinder_radii=np.array([float(o.radius) for o in of("cylinder")], dtype=float),
        cylinder_half_lengths=np.array(
            [float(o.half_length) for o in of("cylinder")], dtype=float
        ),
    )


def as_obstacle_arrays(obstacles) -> ObstacleArrays:
    """`obstacles` packed (``pack_obstacles``), unless they already are."""
    if isinstance(obstacles, ObstacleArrays):
        return obstacles
    return pack_obstacles(obstacles)


def signed_distance_to_obstacle(points, obstacle, t: float = 0.0):
    """Returns the signed distance of points to an obstacle's surface and its
    gradient.

    Dispatches on the obstacle's type: ``BoxShape``, ``CylinderShape``, or
    anything with ``center`` and ``radius`` (a sphere: ``SphereShape``, or
    ``hjb_drake.apps.episode.scenario.SphereObstacle``). A moving obstacle is
    evaluated at its position at time t (``obstacle_center``).

    Args:
        points: query points in W (P, 3).
        obstacle: the obstacle.
        t: time, s.

    Returns:
        ``(d, normals)``: d (P,) is negative inside; normals (P, 3) is the
        unit gradient ∂d/∂p in W (outward; a fixed fallback direction where
        it is undefined, at a sphere's centre or a box's medial planes).
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    centers = obstacle_center(obstacle, t)[None, :]
    if isinstance(obstacle, BoxShape):
        d, normals = _box_distances(
            points,
            centers,
            _rotation(obstacle)[None],
            np.asarray(obstacle.half_size, dtype=float).reshape(1, 3),
        )
    elif isinstance(obstacle, CylinderShape):
        d, normals = _cylinder_distances(
            points,
            centers,
            _rotation(obstacle)[None],
            np.array([float(obstacle.radius)]),
            np.array([float(obstacle.half_length)]),
        )
    else:
        d, normals = _sphere_distances(
            points, centers, np.array([float(obstacle.radius)])
        )
    return d[0], normals[0]
