"""Spheres covering the arm's collision geometry, with their Jacobians.

Baselines that reason about obstacles in closed form (gradient projection,
QP inequalities, STOMP costs, RRT edge checks) need, for points p_b on the
arm, their positions, radii and point Jacobians J_pb so that
``∂d_b/∂q = n_bᵀ J_pb``. ``ArmSpheres`` derives them once from the model's
collision primitives in SceneGraph (cylinders and capsules become chains of
spheres along their axes, spheres stay spheres, boxes get their bounding
sphere), so they cover the same volume the observer's clearance measures.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from pydrake.geometry import Box, Capsule, Cylinder, SceneGraph, Sphere
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex, JacobianWrtVariable

from hjb_drake.model.arm import make_arm_model
from hjb_drake.model.serial_chain import SerialChain, points_and_jacobians


@dataclass(frozen=True)
class SphereSet:
    """Arm spheres at one configuration.

    The centres and the Jacobians are each given as an array or as a
    function computing them (``ArmSpheres.at`` defers both: the avoidance
    law needs no centre while there is no obstacle, no Jacobian while no
    obstacle is near, and then only those of the spheres near one:
    ``jacobians_of``).
    """

    # Centres in W (m, 3), or a function of no arguments returning them.
    centers_source: np.ndarray | Callable[[], np.ndarray]
    # Radii (m,).
    radii: np.ndarray
    # Translational Jacobians of the centres, in W (m, 3, n), or a function
    # of sorted, unique sphere indices (k,) returning theirs (k, 3, n) (all
    # of them for None).
    jacobians_source: np.ndarray | Callable[[np.ndarray | None], np.ndarray]

    @cached_property
    def centers(self) -> np.ndarray:
        """Centres in W (m, 3)."""
        source = self.centers_source
        return source() if callable(source) else source

    @cached_property
    def jacobians(self) -> np.ndarray:
        """Translational Jacobians of the centres, in W (m, 3, n)."""
        source = self.jacobians_source
        return source(None) if callable(source) else source

    def jacobians_of(self, spheres) -> np.ndarray:
        """The Jacobians (k, 3, n) of the spheres `spheres` (sorted, unique
        indices), the same numbers as ``jacobians[spheres]``; from a
        deferred source only those are computed."""
        source = self.jacobians_source
        if callable(source) and "jacobians" not in self.__dict__:
            return source(np.asarray(spheres, dtype=int))
        return self.jacobians[spheres]

    def __reduce__(self):
        # Pickled (and copied) with the arrays themselves, not their sources.
        return (SphereSet, (self.centers, self.radii, self.jacobians))


class ArmSpheres:
    """The arm's collision geometry as spheres attached to its bodies.

    Args:
        plant: a finalized plant of the arm alone (and its tool): every body
            but the world is the arm (`hjb_drake.model.arm.make_arm_model`);
            registered with `scene_graph`.
        scene_graph: the SceneGraph holding the plant's proximity geometry.
    """

    def __init__(self, plant: MultibodyPlant, scene_graph: SceneGraph):
        self._plant = plant
        self._scene_graph = scene_graph
        self._context = plant.CreateDefaultContext()
        self._positions_set = None
        inspector = scene_graph.model_inspector()
        bodies, points, radii, geometries = [], [], [], []
        for index in range(1, plant.num_bodies()):  # 0 is the world
            body = plant.get_body(BodyIndex(index))
            for geometry_id in plant.GetCollisionGeometriesForBody(body):
                X_BG = inspector.GetPoseInFrame(geometry_id)
                for p_GS, radius in _cover(inspector.GetShape(geometry_id)):
                    bodies.append(body)
                    points.append(X_BG @ p_GS)
                    radii.append(radius)
                    geometries.append(geometry_id)
        self._bodies = bodies
        self._geometries = geometries
        self._points = np.array(points)
        self._radii = np.array(radii)
        self._frames = [body.body_frame() for body in bodies]
        # The spheres of one body are consecutive: each body's centres and
        # Jacobians are one Drake query of all its points (p_BoBi_B, 3 x k).
        # A body welded to the world (the base) is queried once, here: its
        # centres and (zero) Jacobians do not depend on q. One group per
        # body: (frame, points (3, k), its spheres (a slice), and for a
        # welded body its (centres, Jacobians), else None); and each
        # sphere's group.
        self._groups = []
        self._group_of = np.empty(len(bodies), dtype=int)
        start = 0
        while start < len(bodies):
            end = start + 1
            while end < len(bodies) and bodies[end].index() == bodies[start].index():
                end += 1
            frame = self._frames[start]
            points = np.ascontiguousarray(self._points[start:end].T)
            fixed = (
                self._query(frame, points) if plant.IsAnchored(bodies[start]) else None
            )
            self._group_of[start:end] = len(self._groups)
            self._groups.append((frame, points, slice(start, end), fixed))
            start = end
        self._chain, self._links = self._read_chain()

    def _read_chain(self) -> tuple[SerialChain | None, np.ndarray | None]:
        """The chain that carries every sphere's body, and each sphere's
        link on it (``at(q, compiled=True)``); (None, None) when the arm is
        not one chain of revolute joints and welds."""
        chains = []
        for index in sorted({body.index() for body in self._bodies}):
            try:
                chains.append(
                    SerialChain.from_plant(
                        self._plant, self._plant.get_body(index).body_frame()
                    )
                )
            except ValueError:
                return None, None
        chain = max(chains, key=lambda c: c.bodies.size, default=None)
        if chain is None:
            return None, None
        links = np.array([chain.link_of(body.index()) for body in self._bodies])
        if (links < 0).any():
            return None, None
        return chain, links.astype(np.int64)

    def self_pairs(self, plant_inspector=None) -> np.ndarray:
        """The sphere pairs (P, 2), i < j, of links the arm can bring
        together: on different bodies whose collision geometries SceneGraph
        does not filter (MultibodyPlant filters bodies joined by a joint,
        the adjacent links), as Drake's own self-collision query pairs them.
        The spheres' gap, ``‖c_i − c_j‖ − r_i − r_j``, is the arm's
        clearance to itself in this cover."""
        inspector = plant_inspector or self._scene_graph.model_inspector()
        pairs = []
        for i in range(len(self._bodies)):
            for j in range(i + 1, len(self._bodies)):
                if self._bodies[i].index() == self._bodies[j].index():
                    continue
                if not inspector.CollisionFiltered(
                    self._geometries[i], self._geometries[j]
                ):
                    pairs.append((i, j))
        return np.array(pairs, dtype=int).reshape(-1, 2)

    @property
    def num_spheres(self) -> int:
        return len(self._bodies)

    @property
    def radii(self) -> np.ndarray:
        return self._radii.copy()

    def body_names(self) -> list[str]:
        """The name of the body each sphere is fixed to."""
        return [frame.body().name() for frame in self._frames]

    def centers(self, q) -> np.ndarray:
        """Sphere centres in W at q (m, 3)."""
        self._set_positions(np.asarray(q, dtype=float))
        return self._centers_at_set_positions()

    def _set_positions(self, q) -> None:
        # The positions last set are remembered by identity: a SphereSet's
        # deferred centres and Jacobians, asked for before any other query,
        # find their q already set (`at` keeps its own copy, never written).
        self._plant.SetPositions(self._context, q)
        self._positions_set = q

    def _query(self, frame, points) -> tuple[np.ndarray, np.ndarray]:
        """Centres (k, 3) and Jacobians (k, 3, n) of a body's points
        (3, k) at the positions set."""
        plant, context = self._plant, self._context
        world = plant.world_frame()
        centers = plant.CalcPointsPositions(context, frame, points, world).T
        # Rows [x_1, y_1, z_1, x_2, ...]: (3k, n) -> (k, 3, n).
        jacobians = plant.CalcJacobianTranslationalVelocity(
            context, JacobianWrtVariable.kV, frame, points, world, world
        ).reshape(-1, 3, plant.num_velocities())
        return centers, jacobians

    def _centers_at_set_positions(self) -> np.ndarray:
        plant, context = self._plant, self._context
        world = plant.world_frame()
        centers = np.empty((self.num_spheres, 3))
        for frame, points, spheres, fixed in self._groups:
            if fixed is not None:
                centers[spheres] = fixed[0]
            else:
                centers[spheres] = plant.CalcPointsPositions(
                    context, frame, points, world
                ).T
        return centers

    @property
    def has_compiled_chain(self) -> bool:
        """Whether ``at(q, compiled=True)`` uses the compiled chain (every
        sphere's body on one chain of revolute joints and welds)."""
        return self._chain is not None

    def at(self, q, *, compiled: bool = False) -> SphereSet:
        """Centres, radii and centre Jacobians at q.

        By default from Drake's queries, each computed on first use, at
        this q (the Jacobians only for the spheres asked for:
        ``SphereSet.jacobians_of``). With `compiled`, all of them at once
        from the compiled chain (``serial_chain.points_and_jacobians``: the
        same numbers to rounding, in one call); Drake's queries where the
        arm has no such chain (``has_compiled_chain``).
        """
        if compiled and self._chain is not None:
            chain = self._chain
            q = np.asarray(q, dtype=float).reshape(-1)
            centers = np.empty((self.num_spheres, 3))
            jacobians = np.zeros((self.num_spheres, 3, q.size))
            points_and_jacobians(
                q,
                chain.fixed,
                chain.axes,
                chain.velocity,
                self._links,
                self._points,
                centers,
                jacobians,
            )
            return SphereSet(centers, self._radii.copy(), jacobians)
        q = np.array(q, dtype=float)  # kept for the deferred queries
        return SphereSet(
            lambda: self._centers_at(q),
            self._radii.copy(),
            lambda spheres: self._jacobians(q, spheres),
        )

    def _centers_at(self, q) -> np.ndarray:
        if self._positions_set is not q:
            self._set_positions(q)
        return self._centers_at_set_positions()

    def _jacobians(self, q, spheres=None) -> np.ndarray:
        """The centre Jacobians at q of the spheres `spheres` (sorted,
        unique indices; None: all), (k, 3, n): one Drake query per body
        that has one of them (a point's Jacobian does not depend on the
        other points queried with it)."""
        plant, context = self._plant, self._context
        if self._positions_set is not q:
            self._set_positions(q)
        world = plant.world_frame()
        n = plant.num_velocities()
        touched = None
        if spheres is not None:
            spheres = np.asarray(spheres, dtype=int).reshape(-1)
            touched = set(self._group_of[spheres].tolist())
        jacobians = np.empty((self.num_spheres, 3, n))
        for group, (frame, points, chosen, fixed) in enumerate(self._groups):
            if touched is not None and group not in touched:
                continue
            if fixed is not None:
                jacobians[chosen] = fixed[1]
            else:
                # Rows [x_1, y_1, z_1, x_2, ...]: (3k, n) -> (k, 3, n).
                jacobians[chosen] = plant.CalcJacobianTranslationalVelocity(
                    context, JacobianWrtVariable.kV, frame, points, world, world
                ).reshape(-1, 3, n)
        return jacobians if spheres is None else jacobians[spheres]

    def clearances(self, q, centers, radii) -> np.ndarray:
        """Signed clearance of every arm sphere to every obstacle sphere, at q
        (m, O): ‖p_b - c_o‖ - r_b - r_o."""
        p = self.centers(q)
        centers = np.asarray(centers, dtype=float).reshape(-1, 3)
        distances = np.linalg.norm(p[:, None, :] - centers[None, :, :], axis=2)
        return (
            distances - self._radii[:, None] - np.asarray(radii, dtype=float)[None, :]
        )


def _cover(shape) -> list[tuple[np.ndarray, float]]:
    """Spheres (centre in the geometry frame, radius) covering a shape."""
    if isinstance(shape, Sphere):
        return [(np.zeros(3), shape.radius())]
    if isinstance(shape, (Cylinder, Capsule)):
        radius, length = shape.radius(), shape.length()
        # Spheres of the shape's radius spaced at most one radius apart along
        # the axis. For a cylinder the end spheres are pulled in by 3/4 of the
        # radius so they do not bulge far past the flat caps.
        inset = 0.0 if isinstance(shape, Capsule) else min(0.75 * radius, length / 2)
        span = length - 2 * inset
        count = max(1, int(np.ceil(span / radius)) + 1)
        z = np.linspace(-span / 2, span / 2, count) if count > 1 else np.zeros(1)
        return [(np.array([0.0, 0.0, zi]), radius) for zi in z]
    if isinstance(shape, Box):
        return [(np.zeros(3), 0.5 * float(np.linalg.norm(shape.size())))]
    raise TypeError(f"no sphere cover for {type(shape).__name__}")


def make_arm_spheres() -> ArmSpheres:
    """Returns ArmSpheres of the standalone UR10 (its arm model)."""
    arm = make_arm_model()
    return ArmSpheres(arm.plant, arm.scene_graph)
