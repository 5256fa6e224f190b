"""Clearance terms between the arm's collision spheres and sphere obstacles.

Pure numpy helpers shared by the instantaneous baselines (SVF CLIK, RNN).
For an arm sphere b (centre p_b, radius r_b, translational Jacobian J_pb) and
an obstacle o (centre c_o, radius r_o)::

    d   = ‖p_b − c_o‖ − r_b − r_o              clearance, m
    n   = (p_b − c_o) / ‖p_b − c_o‖            unit normal, pointing away from o
    ∂d/∂q = nᵀ J_pb                            gradient row (1, n)

so the clearance rate under a joint-velocity command u is ḋ = (∂d/∂q) u.
``closest_pairs`` keeps only the pairs that matter: inside an influence
distance, with a usable gradient (spheres on the fixed base have none), the
closest first, and per obstacle at most a few spheres that are apart from
each other (neighbouring spheres on one link give nearly the same row).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hjb_drake.geometry.arm_spheres import SphereSet

# A gradient row shorter than this (m/rad) carries no usable direction: the
# sphere does not move (fixed base) or sits on the obstacle's centre.
DEFAULT_MIN_GRADIENT_NORM = 1e-6


@dataclass(frozen=True)
class ClearancePairs:
    """Selected (arm sphere, obstacle) pairs at one configuration."""

    # Index of the arm sphere of each pair (k,).
    sphere: np.ndarray
    # Index of the obstacle of each pair (k,).
    obstacle: np.ndarray
    # Clearance d of each pair (k,), m; negative inside the obstacle.
    clearance: np.ndarray
    # Unit normals from the obstacle centre to the sphere centre (k, 3).
    normal: np.ndarray
    # Gradient rows ∂d/∂q = nᵀ J_pb (k, n).
    gradient: np.ndarray

    @property
    def size(self) -> int:
        return int(self.clearance.size)

    def keys(self) -> list[tuple[int, int]]:
        """The (sphere, obstacle) index of each pair, to match pairs across
        ticks."""
        return [
            (int(b), int(o)) for b, o in zip(self.sphere, self.obstacle, strict=True)
        ]


def obstacle_arrays(obstacles: Sequence) -> tuple[np.ndarray, np.ndarray]:
    """Returns the centres (O, 3) and radii (O,) of sphere obstacles.

    Args:
        obstacles: objects with ``.center`` (3 numbers) and ``.radius``, such
            as ``hjb_drake.apps.episode.scenario.SphereObstacle``; may be empty.
    """
    centers = np.array([o.center for o in obstacles], dtype=float).reshape(-1, 3)
    radii = np.array([o.radius for o in obstacles], dtype=float).reshape(-1)
    return centers, radii


def sphere_clearances(
    centers, radii, obstacle_centers, obstacle_radii
) -> tuple[np.ndarray, np.ndarray]:
    """Returns the clearance of every arm sphere to every obstacle and the
    unit normals.

    Args:
        centers: arm sphere centres (m, 3).
        radii: arm sphere radii (m,).
        obstacle_centers: obstacle centres (O, 3).
        obstacle_radii: obstacle radii (O,).

    Returns:
        ``(d, normals)``: d (m, O) = ‖p_b − c_o‖ − r_b − r_o, and normals
        (m, O, 3) = (p_b − c_o)/‖p_b − c_o‖ (zero where the centres coincide).
    """
    centers = np.asarray(centers, dtype=float).reshape(-1, 3)
    obstacle_centers = np.asarray(obstacle_centers, dtype=float).reshape(-1, 3)
    offsets = centers[:, None, :] - obstacle_centers[None, :, :]
    distances = np.linalg.norm(offsets, axis=2)
    safe = np.where(distances > 0.0, distances, 1.0)
    normals = np.where((distances > 0.0)[..., None], offsets / safe[..., None], 0.0)
    d = (
        distances
        - np.asarray(radii, dtype=float).reshape(-1, 1)
        - np.asarray(obstacle_radii, dtype=float).reshape(1, -1)
    )
    return d, normals


def clearance_gradients(normals, jacobians) -> np.ndarray:
    """Returns the gradient rows ∂d/∂q = nᵀ J_pb of every pair (m, O, n).

    Args:
        normals: unit normals (m, O, 3) from ``sphere_clearances``.
        jacobians: translational Jacobians of the sphere centres (m, 3, n).
    """
    return np.einsum("bok,bkn->bon", np.asarray(normals), np.asarray(jacobians))


def closest_pairs(
    spheres: SphereSet,
    obstacle_centers,
    obstacle_radii,
    *,
    influence_distance: float,
    max_pairs_per_obstacle: int = 3,
    min_separation: float = 0.1,
    min_gradient_norm: float = DEFAULT_MIN_GRADIENT_NORM,
) -> ClearancePairs:
    """Returns the active pairs: per obstacle, the closest arm spheres whose
    clearance is below ``influence_distance``.

    Per obstacle the candidates are taken in order of clearance; a sphere is
    kept when its gradient row is usable and its centre is at least
    ``min_separation`` from every sphere already kept for that obstacle, up
    to ``max_pairs_per_obstacle``. The result is ordered by obstacle, then by
    clearance.

    Args:
        spheres: the arm's spheres at q (``ArmSpheres.at(q)``).
        obstacle_centers: obstacle centres (O, 3).
        obstacle_radii: obstacle radii (O,).
        influence_distance: pairs with d at or beyond this are ignored, m.
        max_pairs_per_obstacle: at most this many spheres per obstacle.
        min_separation: least distance between the centres of two spheres
            kept for one obstacle, m.
        min_gradient_norm: rows shorter than this are not kept.

    Returns:
        The selected pairs (possibly none).
    """
    n = spheres.jacobians.shape[2]
    d, normals = sphere_clearances(
        spheres.centers, spheres.radii, obstacle_centers, obstacle_radii
    )
    gradients = clearance_gradients(normals, spheres.jacobians)
    gradient_norms = np.linalg.norm(gradients, axis=2)
    chosen: list[tuple[int, int]] = []
    for o in range(d.shape[1]):
        kept: list[int] = []
        for b in np.argsort(d[:, o], kind="stable"):
            if d[b, o] >= influence_distance or len(kept) >= max_pairs_per_obstacle:
                break
            if gradient_norms[b, o] < min_gradient_norm:
                continue
            separations = [
                np.linalg.norm(spheres.centers[b] - spheres.centers[c]) for c in kept
            ]
            if separations and min(separations) < min_separation:
                continue
            kept.append(int(b))
        chosen.extend((b, o) for b in kept)
    if not chosen:
        return ClearancePairs(
            sphere=np.zeros(0, dtype=int),
            obstacle=np.zeros(0, dtype=int),
            clearance=np.zeros(0),
            normal=np.zeros((0, 3)),
            gradient=np.zeros((0, n)),
        )
    b_index = np.array([b for b, _ in chosen], dtype=int)
    o_index = np.array([o for _, o in chosen], dtype=int)
    return ClearancePairs(
        sphere=b_index,
        obstacle=o_index,
        clearance=d[b_index, o_index],
        normal=normals[b_index, o_index],
        gradient=gradients[b_index, o_index],
    )
