"""The obstacle shapes the avoidance law sees, and their signed distance.

Analytic boxes, cylinders and spheres, each posed at ``center + velocity·t``
plus an optional waypoint script's offset (``hjb_drake.geometry.motion``),
with a fixed orientation (pure numpy). ``hjb_drake.geometry.obstacles``
builds them from a scenario's obstacles (``law_obstacle``); any object with
``center`` and ``radius`` (and optionally ``velocity``) counts as a sphere.
``signed_distance_to_obstacle`` measures points against one obstacle;
``pack_obstacles`` packs many into ``ObstacleArrays``, which measures points
against all of them at once.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hjb_drake.geometry.motion import WaypointMotion, waypoint_motion


@dataclass(frozen=True)
class BoxShape:
    """A box, axis-aligned in its own frame O.

    Attributes:
        center: p_WO, the box centre in W (3,), m, at t = 0.
        half_size: half the side lengths along O's x, y, z (3,), m.
        rotation: R_WO (3, 3); identity when None.
        velocity: constant translational velocity in W (3,), m/s; None = 0.
        motion: a waypoint script whose offset adds to the centre; None.
        name: a label.
    """

    center: Sequence[float]
    half_size: Sequence[float]
    rotation: np.ndarray | None = None
    velocity: Sequence[float] | None = None
    motion: WaypointMotion | None = None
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
        motion: a waypoint script whose offset adds to the centre; None.
        name: a label.
    """

    center: Sequence[float]
    radius: float
    half_length: float
    rotation: np.ndarray | None = None
    velocity: Sequence[float] | None = None
    motion: WaypointMotion | None = None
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
        motion: a waypoint script whose offset adds to the centre; None.
        name: a label.
    """

    center: Sequence[float]
    radius: float
    velocity: Sequence[float] = (0.0, 0.0, 0.0)
    motion: WaypointMotion | None = None
    name: str = "sphere"


def obstacle_velocity(obstacle) -> np.ndarray:
    """Returns the obstacle's constant velocity in W (3,), zero if it has
    none."""
    v = getattr(obstacle, "velocity", None)
    return np.zeros(3) if v is None else np.asarray(v, dtype=float).reshape(3)


def obstacle_center(obstacle, t: float = 0.0) -> np.ndarray:
    """Returns the obstacle's centre at time t: ``c0 + v·t`` plus its
    script's offset (3,)."""
    c = np.asarray(obstacle.center, dtype=float).reshape(3) + obstacle_velocity(
        obstacle
    ) * float(t)
    script = obstacle_script(obstacle)
    return c if script is None else c + script.offset(t)


def obstacle_script(obstacle) -> WaypointMotion | None:
    """The obstacle's waypoint script: a shape's ``motion``, or a scenario
    obstacle's ``waypoints`` (None when it has neither)."""
    script = getattr(obstacle, "motion", None)
    if script is None and getattr(obstacle, "waypoints", None):
        script = waypoint_motion(
            obstacle.waypoints, getattr(obstacle, "interpolation", "linear")
        )
    return script


def norms(vectors: np.ndarray) -> np.ndarray:
    """Norms along the last axis, as ``np.linalg.norm(vectors, axis=-1)``
    computes them (the same numbers, without its wrapper: the per-step
    laws call it on small arrays)."""
    return np.sqrt(np.add.reduce(vectors * vectors, axis=-1))


def _units(vectors: np.ndarray, norms: np.ndarray, fallback: np.ndarray):
    """`vectors` (last axis) divided by their `norms`, `fallback` where a
    norm is zero."""
    safe = np.where(norms > 0.0, norms, 1.0)
    return np.where((norms > 0.0)[..., None], vectors / safe[..., None], fallback)


def _rotation(obstacle) -> np.ndarray:
    rotation = getattr(obstacle, "rotation", None)
    return np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)


_X_AXIS = np.array([1.0, 0.0, 0.0])
_Z_AXIS = np.array([0.0, 0.0, 1.0])

# The kernels take K obstacles of one kind at once and P points (P, 3), in
# two steps: `_*_distances` returns the signed distances d (K, P) and what
# the gradients need (`aux`, arrays (K, ...)); `_*_normals` returns the unit
# outward gradients (K', P, 3) of K' of those obstacles from the points,
# their aux (indexed [k]) and their own parameters. Distances are needed
# for every pair, gradients only near an obstacle.


def _sphere_distances(points, centers, radii):
    # ‖p − c‖ coordinate by coordinate ((x² + y²) + z², the order of
    # np.linalg.norm's sum), without the (K, P, 3) offsets.
    norms = points[None, :, 0] - centers[:, 0, None]
    norms *= norms
    for axis in (1, 2):
        delta = points[None, :, axis] - centers[:, axis, None]
        delta *= delta
        norms += delta
    np.sqrt(norms, out=norms)
    return norms - radii[:, None], (centers, norms)


def _sphere_normals(points, aux):
    centers, norms = aux
    return _units(points[None, :, :] - centers[:, None, :], norms, _Z_AXIS)


def _box_distances(points, centers, rotations, half_sizes):
    p = (points[None, :, :] - centers[:, None, :]) @ rotations  # in O
    excess = np.abs(p) - half_sizes[:, None, :]
    outside = np.maximum(excess, 0.0)
    outside_norm = norms(outside)
    distance = np.where(outside_norm > 0.0, outside_norm, np.max(excess, axis=-1))
    return distance, (p, excess, outside, outside_norm)


def _box_normals(points, aux, rotations):
    p, excess, outside, outside_norm = aux
    sign = np.where(p >= 0.0, 1.0, -1.0)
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
    return normal_O @ rotations.transpose(0, 2, 1)


def _cylinder_distances(points, centers, rotations, radii, half_lengths):
    p = (points[None, :, :] - centers[:, None, :]) @ rotations  # in O
    planar = p.copy()
    planar[..., 2] = 0.0
    r = norms(planar)
    excess = np.stack(
        [r - radii[:, None], np.abs(p[..., 2]) - half_lengths[:, None]], axis=-1
    )
    outside = np.maximum(excess, 0.0)
    outside_norm = norms(outside)
    distance = np.where(outside_norm > 0.0, outside_norm, np.max(excess, axis=-1))
    return distance, (p, planar, r, excess, outside, outside_norm)


def _cylinder_normals(points, aux, rotations):
    p, planar, r, excess, outside, outside_norm = aux
    radial = _units(planar, r, _X_AXIS)
    axial = np.where(p[..., 2] >= 0.0, 1.0, -1.0)
    is_outside = outside_norm > 0.0
    safe = np.where(is_outside, outside_norm, 1.0)
    outside_normal = (
        outside[..., :1] * radial + (outside[..., 1] * axial)[..., None] * _Z_AXIS
    ) / safe[..., None]
    to_side = excess[..., 0] >= excess[..., 1]
    inside_normal = np.where(to_side[..., None], radial, axial[..., None] * _Z_AXIS)
    normal_O = np.where(is_outside[..., None], outside_normal, inside_normal)
    return normal_O @ rotations.transpose(0, 2, 1)


# Kind codes of ObstacleArrays.kinds.
_SPHERE, _BOX, _CYLINDER = 0, 1, 2


@dataclass(frozen=True)
class ObstacleArrays:
    """Obstacles packed into arrays, kind by kind, for the signed distances
    of many points to all of them at once (``pack_obstacles`` builds it:
    pack once, query every tick).

    Attributes:
        centers: the centres at t = 0 (O, 3), in the obstacles' order.
        velocities: their constant velocities (O, 3).
        moving: whether each moves (a nonzero velocity or a script) (O,);
            any_moving: whether any does.
        scripts: (index, ``WaypointMotion``) of each scripted obstacle,
            whose offset and rate add to ``c0 + v·t`` and ``v``.
        kinds: each obstacle's kind (O,): 0 sphere, 1 box, 2 cylinder.
        positions: each obstacle's position among those of its kind (O,).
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
    any_moving: bool
    kinds: np.ndarray
    positions: np.ndarray
    sphere_index: np.ndarray
    sphere_radii: np.ndarray
    box_index: np.ndarray
    box_rotations: np.ndarray
    box_half_sizes: np.ndarray
    cylinder_index: np.ndarray
    cylinder_rotations: np.ndarray
    cylinder_radii: np.ndarray
    cylinder_half_lengths: np.ndarray
    scripts: tuple = ()

    @property
    def count(self) -> int:
        return self.centers.shape[0]

    @property
    def shape_arrays(self) -> tuple[np.ndarray, ...]:
        """The kinds' own parameters, as the compiled clearance kernel
        takes them (``control.avoid.cost_kernel``): (sphere radii, box
        rotations, box half sizes, cylinder rotations, cylinder radii,
        cylinder half lengths)."""
        return (
            self.sphere_radii,
            self.box_rotations,
            self.box_half_sizes,
            self.cylinder_rotations,
            self.cylinder_radii,
            self.cylinder_half_lengths,
        )

    def centers_at(self, t: float = 0.0) -> np.ndarray:
        """The centres at time t, ``c0 + v·t`` plus the scripts' offsets
        (O, 3)."""
        if not self.any_moving:
            return self.centers
        centers = self.centers + self.velocities * float(t)
        for index, script in self.scripts:
            centers[index] += script.offset(t)
        return centers

    def velocities_at(self, t: float = 0.0) -> np.ndarray:
        """The centres' velocities at time t, ``v`` plus the scripts' rates
        (O, 3)."""
        if not self.scripts:
            return self.velocities
        velocities = self.velocities.copy()
        for index, script in self.scripts:
            velocities[index] += script.rate(t)
        return velocities

    def distances(self, points, t: float = 0.0) -> ObstacleDistances:
        """Returns the signed distances of `points` (P, 3) in W to every
        obstacle at time t, (O, P) in ``.values`` (negative inside), with
        what their gradients need (``ObstacleDistances.normals``)."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        centers = self.centers_at(t)
        parts = []
        if self.sphere_index.size:
            d, aux = _sphere_distances(
                points,
                centers
                if self.sphere_index.size == self.count
                else centers[self.sphere_index],
                self.sphere_radii,
            )
            parts.append((_SPHERE, self.sphere_index, d, aux))
        if self.box_index.size:
            d, aux = _box_distances(
                points,
                centers[self.box_index],
                self.box_rotations,
                self.box_half_sizes,
            )
            parts.append((_BOX, self.box_index, d, aux))
        if self.cylinder_index.size:
            d, aux = _cylinder_distances(
                points,
                centers[self.cylinder_index],
                self.cylinder_rotations,
                self.cylinder_radii,
                self.cylinder_half_lengths,
            )
            parts.append((_CYLINDER, self.cylinder_index, d, aux))
        if len(parts) == 1:
            values = parts[0][2]  # one kind: already in the obstacles' order
        else:
            values = np.empty((self.count, points.shape[0]))
            for _kind, index, d, _aux in parts:
                values[index] = d
        return ObstacleDistances(
            values, points, self, {kind: aux for kind, _index, _d, aux in parts}
        )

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
        distances = self.distances(points, t)
        return distances.values, distances.normals(np.arange(self.count))


class ObstacleDistances(NamedTuple):
    """Signed distances of P points to the O obstacles of an
    ``ObstacleArrays`` (``ObstacleArrays.distances``; a named tuple: the
    avoidance law makes one at every tick)."""

    # d (O, P), negative inside.
    values: np.ndarray
    # The points (P, 3) and the obstacles.
    points: np.ndarray
    obstacles: ObstacleArrays
    # Per kind code, what the kind's normals need (see the kernels).
    aux: dict

    def normals(self, index) -> np.ndarray:
        """Returns the unit outward gradients ∂d/∂p (K, P, 3) in W of the
        obstacles `index` (K,) (conventions of ``signed_distance_to_obstacle``)."""
        index = np.asarray(index, dtype=int).reshape(-1)
        packed = self.obstacles
        kinds = packed.kinds[index]
        positions = packed.positions[index]
        normals = np.empty((index.size, self.values.shape[1], 3))
        for kind, aux in self.aux.items():
            chosen = kinds == kind
            if not chosen.any():
                continue
            k = positions[chosen]
            mine = tuple(a[k] for a in aux)
            if kind == _SPHERE:
                normals[chosen] = _sphere_normals(self.points, mine)
            elif kind == _BOX:
                normals[chosen] = _box_normals(
                    self.points, mine, packed.box_rotations[k]
                )
            else:
                normals[chosen] = _cylinder_normals(
                    self.points, mine, packed.cylinder_rotations[k]
                )
        return normals


def pack_obstacles(obstacles: Sequence) -> ObstacleArrays:
    """Returns the obstacles as ``ObstacleArrays``: ``BoxShape``,
    ``CylinderShape``, or anything with ``center`` and ``radius`` (a sphere),
    each with an optional ``velocity``, as ``signed_distance_to_obstacle``
    reads them."""
    kinds, positions, centers, velocities, scripts = [], [], [], [], []
    spheres = {"radii": []}
    boxes = {"rotations": [], "half_sizes": []}
    cylinders = {"rotations": [], "radii": [], "half_lengths": []}
    for o in obstacles:
        centers.append(np.asarray(o.center, dtype=float).reshape(3))
        velocities.append(obstacle_velocity(o))
        script = obstacle_script(o)
        if script is not None:
            scripts.append((len(centers) - 1, script))
        if isinstance(o, BoxShape):
            kinds.append(_BOX)
            positions.append(len(boxes["half_sizes"]))
            boxes["rotations"].append(_rotation(o))
            boxes["half_sizes"].append(np.asarray(o.half_size, dtype=float).reshape(3))
        elif isinstance(o, CylinderShape):
            kinds.append(_CYLINDER)
            positions.append(len(cylinders["radii"]))
            cylinders["rotations"].append(_rotation(o))
            cylinders["radii"].append(float(o.radius))
            cylinders["half_lengths"].append(float(o.half_length))
        else:
            kinds.append(_SPHERE)
            positions.append(len(spheres["radii"]))
            spheres["radii"].append(float(o.radius))
    kinds = np.array(kinds, dtype=int)
    velocities = np.array(velocities, dtype=float).reshape(-1, 3)
    moving = np.any(velocities != 0.0, axis=1)
    for index, _script in scripts:
        moving[index] = True
    return ObstacleArrays(
        centers=np.array(centers, dtype=float).reshape(-1, 3),
        velocities=velocities,
        moving=moving,
        any_moving=bool(moving.any()),
        kinds=kinds,
        positions=np.array(positions, dtype=int),
        sphere_index=np.flatnonzero(kinds == _SPHERE),
        sphere_radii=np.array(spheres["radii"], dtype=float),
        box_index=np.flatnonzero(kinds == _BOX),
        box_rotations=np.array(boxes["rotations"], dtype=float).reshape(-1, 3, 3),
        box_half_sizes=np.array(boxes["half_sizes"], dtype=float).reshape(-1, 3),
        cylinder_index=np.flatnonzero(kinds == _CYLINDER),
        cylinder_rotations=np.array(cylinders["rotations"], dtype=float).reshape(
            -1, 3, 3
        ),
        cylinder_radii=np.array(cylinders["radii"], dtype=float),
        cylinder_half_lengths=np.array(cylinders["half_lengths"], dtype=float),
        scripts=tuple(scripts),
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
        rotations = _rotation(obstacle)[None]
        d, aux = _box_distances(
            points,
            centers,
            rotations,
            np.asarray(obstacle.half_size, dtype=float).reshape(1, 3),
        )
        normals = _box_normals(points, aux, rotations)
    elif isinstance(obstacle, CylinderShape):
        rotations = _rotation(obstacle)[None]
        d, aux = _cylinder_distances(
            points,
            centers,
            rotations,
            np.array([float(obstacle.radius)]),
            np.array([float(obstacle.half_length)]),
        )
        normals = _cylinder_normals(points, aux, rotations)
    else:
        d, aux = _sphere_distances(points, centers, np.array([float(obstacle.radius)]))
        normals = _sphere_normals(points, aux)
    return d[0], normals[0]
