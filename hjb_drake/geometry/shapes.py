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
    """Rows normalized, `fallback` where a row is zero; also the norms."""
    norms = np.linalg.norm(vectors, axis=-1)
    safe = np.where(norms > 0.0, norms, 1.0)
    units = np.where((norms > 0.0)[..., None], vectors / safe[..., None], fallback)
    return units, norms


def _rotation(obstacle) -> np.ndarray:
    rotation = getattr(obstacle, "rotation", None)
    return np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)


def _sphere_distance(points, obstacle, t):
    offsets = points - obstacle_center(obstacle, t)[None, :]
    normals, norms = _unit_rows(offsets, np.array([0.0, 0.0, 1.0]))
    return norms - float(obstacle.radius), normals


def _box_distance(points, obstacle, t):
    R_WO = _rotation(obstacle)
    p = (points - obstacle_center(obstacle, t)[None, :]) @ R_WO  # in O
    h = np.asarray(obstacle.half_size, dtype=float).reshape(1, 3)
    sign = np.where(p >= 0.0, 1.0, -1.0)
    excess = np.abs(p) - h
    outside = np.maximum(excess, 0.0)
    outside_norm = np.linalg.norm(outside, axis=1)
    # Inside: the nearest face is the one of the largest (least negative)
    # excess; its outward normal is the gradient.
    axis = np.argmax(excess, axis=1)
    inside_normal = np.zeros_like(p)
    inside_normal[np.arange(p.shape[0]), axis] = sign[np.arange(p.shape[0]), axis]
    is_outside = outside_norm > 0.0
    safe = np.where(is_outside, outside_norm, 1.0)
    normal_O = np.where(
        is_outside[:, None], sign * outside / safe[:, None], inside_normal
    )
    distance = np.where(is_outside, outside_norm, np.max(excess, axis=1))
    return distance, normal_O @ R_WO.T


def _cylinder_distance(points, obstacle, t):
    R_WO = _rotation(obstacle)
    p = (points - obstacle_center(obstacle, t)[None, :]) @ R_WO  # in O
    radial, r = _unit_rows(
        np.column_stack([p[:, 0], p[:, 1], np.zeros(p.shape[0])]),
        np.array([1.0, 0.0, 0.0]),
    )
    axial = np.where(p[:, 2] >= 0.0, 1.0, -1.0)
    excess = np.column_stack(
        [r - float(obstacle.radius), np.abs(p[:, 2]) - float(obstacle.half_length)]
    )
    outside = np.maximum(excess, 0.0)
    outside_norm = np.linalg.norm(outside, axis=1)
    is_outside = outside_norm > 0.0
    safe = np.where(is_outside, outside_norm, 1.0)
    z_axis = np.array([0.0, 0.0, 1.0])
    outside_normal = (
        outside[:, :1] * radial + (outside[:, 1] * axial)[:, None] * z_axis
    ) / safe[:, None]
    to_side = excess[:, 0] >= excess[:, 1]
    inside_normal = np.where(to_side[:, None], radial, axial[:, None] * z_axis)
    normal_O = np.where(is_outside[:, None], outside_normal, inside_normal)
    distance = np.where(is_outside, outside_norm, np.max(excess, axis=1))
    return distance, normal_O @ R_WO.T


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
    if isinstance(obstacle, BoxShape):
        return _box_distance(points, obstacle, t)
    if isinstance(obstacle, CylinderShape):
        return _cylinder_distance(points, obstacle, t)
    return _sphere_distance(points, obstacle, t)
