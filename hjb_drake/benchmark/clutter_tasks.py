"""Reaching tasks among obstacles, sampled unlike ``benchmark.tasks``.

``benchmark.tasks`` samples target poses, starts on the target's branch, and
puts one sphere exactly midway on the start-target line of the end
effector. Here:

- start and goal are joint configurations sampled uniformly in a box of
  the joint space (any branch; the target is the goal's pose), each free
  of the floor, of self-contact (Drake's collision geometry, non-adjacent
  links: ``geometry.self_contact``) and of singularities, the motion large
  (``min_joint_distance`` rad, ``min_distance`` m of the end effector);
- obstacles are placed on the *arm's* sweep, not the end effector's line:
  at a random arm sphere of a random configuration on the straight joint
  path from the start to the goal hjb_reach takes (the target's IK
  solution nearest the start), pushed off it by a random offset (so off
  the midpoint and off the line), and kept clear of the arm at the start
  and at every IK solution of the target;
- kinds: ``sphere`` (one sphere), ``clutter`` (4 to 6 obstacles of 2 or 3
  shapes, spheres, boxes and cylinders in any orientation, one of them
  near the goal: the goal behind an obstacle), ``crossing`` (a sphere that
  crosses the straight path's sweep at a random time, at a random speed,
  from a random side; clear of the arm at the start and of the goal
  configuration all episode long).

A task is plain data and round-trips through JSON (``save_tasks``,
``load_tasks``); ``task_scenario`` makes its episode scenario.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from hjb_drake.geometry.arm_spheres import ArmSpheres, make_arm_spheres
from hjb_drake.geometry.obstacles import law_obstacle
from hjb_drake.geometry.self_contact import SelfContact, self_contact_checker
from hjb_drake.geometry.shapes import pack_obstacles
from hjb_drake.model.analytic_ik import UrArmIk
from hjb_drake.model.arm import make_arm_model
from hjb_drake.sim.configs import BoxObstacle, CylinderObstacle, SphereObstacle

KINDS = ("sphere", "clutter", "crossing")


@dataclass
class ClutterSampling:
    seed: int = 11
    # Joint box the configurations are drawn from, rad (joint 1 keeps the
    # upper arm above the floor; |q_2| >= elbow_min keeps the elbow bent).
    lower: tuple = (-np.pi, -np.pi + 0.15, -2.8, -np.pi, -np.pi, -np.pi)
    upper: tuple = (np.pi, -0.15, 2.8, np.pi, np.pi, np.pi)
    elbow_min: float = 0.35
    # Every arm sphere a joint moves has its centre above this height, m.
    floor_height: float = 0.03
    # Self-clearance (Drake geometry) at start and goal, m.
    min_self_clearance: float = 0.01
    min_singular_value: float = 0.08
    # End effector this far from the base's axis, m.
    min_radial_distance: float = 0.3
    # The motion: joint-space distance (rad) and end-effector distance (m).
    min_joint_distance: float = 1.5
    min_distance: float = 0.35
    # Obstacles keep this clearance from the arm at the start and at every
    # IK solution of the target, m.
    endpoint_clearance: float = 0.03
    # Offset of an obstacle from the arm sphere it is placed at, m (each
    # component drawn uniformly in ±offset).
    offset: float = 0.03
    # Sphere radii, box sides, cylinder radii and lengths, m.
    sphere_radius: tuple = (0.06, 0.12)
    box_side: tuple = (0.08, 0.18)
    cylinder_radius: tuple = (0.04, 0.07)
    cylinder_length: tuple = (0.15, 0.35)
    # How many obstacles a clutter task has (inclusive).
    clutter_count: tuple = (4, 6)
    # Crossing sphere: time it crosses the sweep (s) and speed (m/s).
    crossing_time: tuple = (0.6, 2.0)
    crossing_speed: tuple = (0.1, 0.3)
    # How long an episode lasts (the crossing sphere is checked over it), s.
    duration: float = 10.0


@dataclass
class ClutterTask:
    task_id: str
    kind: str
    start_q: list[float]
    goal_q: list[float]
    # The goal's end-effector pose [x, y, z, qw, qx, qy, qz].
    target_pose: list[float]
    # Obstacles as {"shape": "sphere" | "box" | "cylinder", ...fields of
    # the sim.configs obstacle}.
    obstacles: list[dict] = field(default_factory=list)

    def obstacle_configs(self) -> list:
        return [obstacle_config(o) for o in self.obstacles]


def obstacle_config(entry: dict):
    """A task's obstacle entry as a scenario obstacle (sim.configs)."""
    entry = dict(entry)
    shape = entry.pop("shape")
    return {"sphere": SphereObstacle, "box": BoxObstacle, "cylinder": CylinderObstacle}[
        shape
    ](**entry)


class _Sampler:
    def __init__(self, config: ClutterSampling):
        self.config = config
        self.rng = np.random.default_rng(config.seed)
        arm = make_arm_model()
        self.kinematics = arm.kinematics()
        self.spheres: ArmSpheres = make_arm_spheres()
        self.self_contact: SelfContact = self_contact_checker()
        self.ik = UrArmIk.from_kinematics(self.kinematics)
        # The spheres a joint motion can move (not the base's, the
        # shoulder's on its axis): the ones obstacles are placed at.
        q = np.array([0.3, -1.2, 1.4, -1.0, 1.2, 0.2])
        jacobians = self.spheres.at(q).jacobians
        self.movable = np.flatnonzero(np.linalg.norm(jacobians, axis=(1, 2)) > 0.05)

    def configuration(self) -> np.ndarray:
        c = self.config
        for _ in range(100000):
            q = self.rng.uniform(c.lower, c.upper)
            if abs(q[2]) < c.elbow_min:
                continue
            if np.min(self.spheres.centers(q)[self.movable, 2]) < c.floor_height:
                continue
            p = self.kinematics.pose(q)[:3]
            if np.hypot(p[0], p[1]) < c.min_radial_distance:
                continue
            sigma = np.linalg.svd(self.kinematics.jacobian(q), compute_uv=False)[-1]
            if sigma < c.min_singular_value:
                continue
            if self.self_contact.clearance(q) < c.min_self_clearance:
                continue
            return q
        raise RuntimeError("no configuration found")

    def clearance(self, q, obstacles, t: float = 0.0) -> float:
        arrays = pack_obstacles([law_obstacle(o) for o in obstacles])
        spheres = self.spheres.at(q, compiled=True)
        return float(
            np.min(arrays.distances(spheres.centers, t).values - spheres.radii)
        )

    def shape(self, kind: str, center) -> dict:
        c, rng = self.config, self.rng
        center = [float(x) for x in center]
        rpy = [float(x) for x in rng.uniform(-180.0, 180.0, 3)]
        if kind == "sphere":
            return {
                "shape": "sphere",
                "center": center,
                "radius": float(rng.uniform(*c.sphere_radius)),
            }
        if kind == "box":
            return {
                "shape": "box",
                "center": center,
                "size": [float(x) for x in rng.uniform(*c.box_side, 3)],
                "rpy_deg": rpy,
            }
        return {
            "shape": "cylinder",
            "center": center,
            "radius": float(rng.uniform(*c.cylinder_radius)),
            "length": float(rng.uniform(*c.cylinder_length)),
            "rpy_deg": rpy,
        }

    def on_sweep(self, q_start, q_goal, fraction) -> tuple[np.ndarray, np.ndarray]:
        """A point off a random movable arm sphere at the configuration
        `fraction` of the way, and the sphere's direction of motion there."""
        q = q_start + fraction * (q_goal - q_start)
        b = int(self.rng.choice(self.movable))
        p = self.spheres.centers(q)[b]
        p_next = self.spheres.centers(q + 0.02 * (q_goal - q_start))[b]
        offset = self.rng.uniform(-self.config.offset, self.config.offset, 3)
        return p + offset, p_next - p

    def endpoints_clear(self, q_start, goals, obstacles) -> bool:
        floor = self.config.endpoint_clearance
        return all(self.clearance(q, obstacles) >= floor for q in [q_start, *goals])

    def task(self, index: int, kind: str) -> ClutterTask:
        c = self.config
        while True:
            q_start = self.configuration()
            q_goal = self.configuration()
            X_start = self.kinematics.pose(q_start)
            X_goal = self.kinematics.pose(q_goal)
            if np.linalg.norm(X_goal[:3] - X_start[:3]) < c.min_distance:
                continue
            nearest = self.ik.nearest(X_goal, q_start)
            if nearest is None:
                continue
            q_law = nearest.q
            if np.linalg.norm(q_law - q_start) < c.min_joint_distance:
                continue
            goals = [q.q for q in self.ik.candidates(X_goal, q_start)] + [q_goal]
            obstacles = self.obstacles(kind, q_start, q_law, goals)
            if obstacles is None:
                continue
            return ClutterTask(
                f"{kind}{index:02d}",
                kind,
                q_start.tolist(),
                q_goal.tolist(),
                X_goal.tolist(),
                obstacles,
            )

    def obstacles(self, kind, q_start, q_law, goals) -> list[dict] | None:
        c, rng = self.config, self.rng
        for _ in range(50):
            if kind == "sphere":
                point, _ = self.on_sweep(q_start, q_law, rng.uniform(0.25, 0.75))
                entries = [self.shape("sphere", point)]
            elif kind == "clutter":
                count = int(rng.integers(c.clutter_count[0], c.clutter_count[1] + 1))
                shapes = list(rng.choice(["sphere", "box", "cylinder"], count))
                while len(set(shapes)) < 2:
                    shapes[int(rng.integers(count))] = str(
                        rng.choice(["sphere", "box", "cylinder"])
                    )
                # One near the goal (behind it), the rest along the sweep.
                fractions = [rng.uniform(0.75, 0.9)] + list(
                    rng.uniform(0.15, 0.75, count - 1)
                )
                entries = [
                    self.shape(str(s), self.on_sweep(q_start, q_law, f)[0])
                    for s, f in zip(shapes, fractions)
                ]
            else:
                point, along = self.on_sweep(q_start, q_law, rng.uniform(0.25, 0.75))
                side = np.cross(along, rng.normal(size=3))
                side /= np.linalg.norm(side)
                speed = rng.uniform(*c.crossing_speed)
                t_cross = rng.uniform(*c.crossing_time)
                velocity = speed * side
                entry = self.shape("sphere", point - velocity * t_cross)
                entry["velocity"] = velocity.tolist()
                entries = [entry]
            configs = [obstacle_config(e) for e in entries]
            if any(obstacle_config(e).center[2] < 0.0 for e in entries):
                continue
            if not self.endpoints_clear(q_start, goals, configs):
                continue
            if kind == "crossing" and not self.crossing_clear(q_start, goals, configs):
                continue
            return entries
        return None

    def crossing_clear(self, q_start, goals, obstacles) -> bool:
        """The moving sphere stays clear of the arm at the start for its
        first 0.3 s, of every goal configuration all episode long, and above
        the floor."""
        floor = self.config.endpoint_clearance
        for t in np.arange(0.0, 0.31, 0.05):
            if self.clearance(q_start, obstacles, t) < floor:
                return False
        for t in np.arange(0.0, self.config.duration + 1e-9, 0.1):
            center = (
                np.asarray(obstacles[0].center) + np.asarray(obstacles[0].velocity) * t
            )
            if center[2] < obstacles[0].radius:
                return False
            if any(self.clearance(q, obstacles, t) < floor for q in goals):
                return False
        return True


def sample_clutter_tasks(
    config: ClutterSampling | None = None, counts: dict | None = None
) -> list[ClutterTask]:
    """Samples `counts` (kind -> number; default 10 of each) tasks."""
    config = config or ClutterSampling()
    counts = counts or {kind: 10 for kind in KINDS}
    sampler = _Sampler(config)
    return [sampler.task(i, kind) for kind in KINDS for i in range(counts.get(kind, 0))]


def save_tasks(tasks: list[ClutterTask], path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps([asdict(t) for t in tasks], indent=1))
    return path


def load_tasks(path) -> list[ClutterTask]:
    return [ClutterTask(**t) for t in json.loads(Path(path).read_text())]


def task_scenario(task: ClutterTask, controller, *, seed: int = 0, duration=10.0):
    """The episode scenario of a task: kinematic plant, the task's start
    (not perturbed: it is sampled clear of everything), its target pose,
    its obstacles, `controller`."""
    from hjb_drake.apps.episode.scenario import (
        FixedTarget,
        PoseConfig,
        Scenario,
        StartConfig,
    )

    scenario = Scenario(name=f"clutter/{task.task_id}")
    scenario.plant.mode = "kinematic"
    scenario.plant.measurement_noise_std = 1e-4
    scenario.random_seed = int(seed)
    scenario.start = StartConfig(joint_positions=list(task.start_q))
    X = task.target_pose
    scenario.target = FixedTarget(
        pose=PoseConfig(position=X[:3], quaternion_xyzw=[X[4], X[5], X[6], X[3]])
    )
    scenario.obstacles = task.obstacle_configs()
    scenario.controller = controller
    scenario.duration = float(duration)
    return scenario
