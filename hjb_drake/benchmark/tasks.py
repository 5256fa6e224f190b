"""Task sets of the paper's protocol, generated from seeds and saved.

- Regulation: 25 target poses × 5 start poses, each the end-effector pose of a
  joint configuration sampled inside the limits, away from singularities
  (σ_min(J) above a margin), with the end effector outside the base's inner
  cylinder and above the floor, and start and target a minimum distance
  apart.
- Regulation with an obstacle: the same pairs with a sphere placed midway on
  the straight line between the start and target positions.
- Tracking: 25 circles (centre, radius, angular speed, plane and fixed tool
  orientation varied), every sampled point of which is reachable with a
  singularity margin, split into ω < 1 rad/s and ω > 1 rad/s; the arm starts
  at the circle's centre.

A task is plain data (lists of floats) so a task set round-trips through JSON.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from hjb_drake.geometry.arm_spheres import ArmSpheres
from hjb_drake.model.ik import solve_pose_ik
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.task_space import pose_error

CASES = ("regulation", "regulation_obstacle", "tracking_slow", "tracking_fast")
# The obstacle-avoidance benchmark's variants of regulation_obstacle: the same
# tasks with the midway sphere replaced by the cube or the upright cylinder
# inscribed in it (so the start and goal keep their clearance), or by the
# sphere crossing the start-goal line (see episodes.episode_scenario).
OBSTACLE_VARIANTS = (
    "regulation_obstacle_box",
    "regulation_obstacle_cylinder",
    "regulation_obstacle_moving",
)
ALL_CASES = CASES + OBSTACLE_VARIANTS


@dataclass
class SamplingConfig:
    # Seed of the whole task set.
    seed: int = 2024
    num_targets: int = 25
    num_starts: int = 5
    num_circles: int = 25
    # Singularity margin: σ_min(J) at every sampled configuration.
    min_singular_value: float = 0.12
    # Start and target end-effector positions at least this far apart, m.
    min_distance: float = 0.25
    # End effector at least this far from the base's z axis, and above z_min.
    min_radial_distance: float = 0.3
    z_min: float = 0.05
    # Largest rotation between start and target, rad: near π the rotation-
    # vector error flips direction and no local method has a direction.
    max_rotation: float = 2.0
    # Obstacle radius, m (placed midway on the start-target line).
    obstacle_radius: float = 0.05
    # Circles: radius range (m) and angular speed ranges (rad/s).
    circle_radius: tuple[float, float] = (0.05, 0.2)
    slow_speed: tuple[float, float] = (0.3, 0.95)
    fast_speed: tuple[float, float] = (1.05, 2.0)


@dataclass
class RegulationTask:
    task_id: str
    start_q: list[float]
    target_pose: list[float]
    # Empty, or one sphere: centre (3) and radius.
    obstacle_center: list[float] = field(default_factory=list)
    obstacle_radius: float = 0.0


@dataclass
class TrackingTask:
    task_id: str
    start_q: list[float]
    center: list[float]
    radius: float
    angular_speed: float
    normal: list[float]
    quaternion_wxyz: list[float]


@dataclass
class TaskSet:
    sampling: SamplingConfig
    regulation: list[RegulationTask]
    regulation_obstacle: list[RegulationTask]
    tracking_slow: list[TrackingTask]
    tracking_fast: list[TrackingTask]

    def case(self, name: str):
        if name in OBSTACLE_VARIANTS:
            return self.regulation_obstacle
        if name not in CASES:
            raise ValueError(f"unknown case {name!r} (known: {', '.join(ALL_CASES)})")
        return getattr(self, name)

    def save(self, path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(asdict(self), indent=1))
        return path

    @staticmethod
    def load(path) -> TaskSet:
        data = json.loads(Path(path).read_text())
        sampling = SamplingConfig(
            **{
                k: tuple(v) if isinstance(v, list) else v
                for k, v in data["sampling"].items()
            }
        )
        return TaskSet(
            sampling=sampling,
            regulation=[RegulationTask(**t) for t in data["regulation"]],
            regulation_obstacle=[
                RegulationTask(**t) for t in data["regulation_obstacle"]
            ],
            tracking_slow=[TrackingTask(**t) for t in data["tracking_slow"]],
            tracking_fast=[TrackingTask(**t) for t in data["tracking_fast"]],
        )


def _sigma_min(kinematics: ArmKinematics, q) -> float:
    return float(np.linalg.svd(kinematics.jacobian(q), compute_uv=False)[-1])


def _feasible_configuration(
    kinematics, spheres, rng, config: SamplingConfig, *, attempts=10000
):
    lower, upper = kinematics.position_limits()
    for _ in range(attempts):
        q = rng.uniform(np.maximum(lower, -np.pi), np.minimum(upper, np.pi))
        q[1] = rng.uniform(-2.9, -0.25)  # upper arm above the table
        q[2] = rng.choice([-1.0, 1.0]) * rng.uniform(0.4, 2.6)  # elbow bent
        p = kinematics.pose(q)[:3]
        if p[2] < config.z_min or np.hypot(p[0], p[1]) < config.min_radial_distance:
            continue
        if np.any(spheres.centers(q)[:, 2] < 0.0):  # no link below the table
            continue
        if _sigma_min(kinematics, q) < config.min_singular_value:
            continue
        return q
    raise RuntimeError("no feasible configuration found")


def sample_regulation(kinematics, spheres, config: SamplingConfig):
    """Returns (regulation tasks, the same with a midway obstacle)."""
    rng = np.random.default_rng(config.seed)
    targets = [
        _feasible_configuration(kinematics, spheres, rng, config)
        for _ in range(config.num_targets)
    ]
    plain, with_obstacle = [], []
    for i, q_target in enumerate(targets):
        X_target = kinematics.pose(q_target)
        # The start shares the target's elbow and wrist branch (a different
        # branch is not a regulation task any local method can do).
        count = 0
        while count < config.num_starts:
            q_start = _feasible_configuration(kinematics, spheres, rng, config)
            q_start[2] = np.sign(q_target[2]) * abs(q_start[2])
            X_start = kinematics.pose(q_start)
            if (
                X_start[2] < config.z_min
                or _sigma_min(kinematics, q_start) < config.min_singular_value
                or np.any(spheres.centers(q_start)[:, 2] < 0.0)
            ):
                continue
            if np.linalg.norm(X_start[:3] - X_target[:3]) < config.min_distance:
                continue
            if np.linalg.norm(pose_error(X_start, X_target)[3:]) > config.max_rotation:
                continue
            midway = 0.5 * (X_start[:3] + X_target[:3])
            # The obstacle must not touch the arm at the start or the goal.
            radius = [config.obstacle_radius]
            if (
                np.min(spheres.clearances(q_start, [midway], radius)) < 0.02
                or np.min(spheres.clearances(q_target, [midway], radius)) < 0.02
            ):
                continue
            task_id = f"t{i:02d}s{count}"
            plain.append(RegulationTask(task_id, q_start.tolist(), X_target.tolist()))
            with_obstacle.append(
                RegulationTask(
                    task_id,
                    q_start.tolist(),
                    X_target.tolist(),
                    midway.tolist(),
                    config.obstacle_radius,
                )
            )
            count += 1
    return plain, with_obstacle


def _circle_point(center, radius, normal, phi):
    from hjb_drake.geometry.paths import plane_basis

    a, b = plane_basis(normal)
    return np.asarray(center) + radius * (np.cos(phi) * a + np.sin(phi) * b)


def sample_circles(kinematics, spheres, config: SamplingConfig):
    """Returns (slow circles, fast circles), each of the arm reachable all
    around with the singularity margin."""
    rng = np.random.default_rng(config.seed + 1)
    circles = []
    while len(circles) < config.num_circles:
        q_center = _feasible_configuration(kinematics, spheres, rng, config)
        X_center = kinematics.pose(q_center)
        radius = rng.uniform(*config.circle_radius)
        normal = rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        ok, previous = True, q_center
        for phi in np.linspace(0.0, 2 * np.pi, 12, endpoint=False):
            point = _circle_point(X_center[:3], radius, normal, phi)
            X = np.concatenate([point, X_center[3:]])
            solution = solve_pose_ik(kinematics, X, [previous], tolerance=1e-8)
            if (
                solution.residual > 1e-6
                or _sigma_min(kinematics, solution.q) < config.min_singular_value
                or point[2] < config.z_min
                or np.linalg.norm(solution.q - previous) > 0.6
                or np.any(spheres.centers(solution.q)[:, 2] < 0.0)
            ):
                ok = False
                break
            previous = solution.q
        if ok:
            circles.append((q_center, X_center, radius, normal))
    slow, fast = [], []
    half = config.num_circles // 2 + config.num_circles % 2
    for i, (q_center, X_center, radius, normal) in enumerate(circles):
        fast_case = i >= half
        speed = rng.uniform(*(config.fast_speed if fast_case else config.slow_speed))
        task = TrackingTask(
            f"c{i:02d}",
            q_center.tolist(),
            X_center[:3].tolist(),
            float(radius),
            float(speed),
            normal.tolist(),
            X_center[3:].tolist(),
        )
        (fast if fast_case else slow).append(task)
    return slow, fast


def generate_task_set(
    kinematics: ArmKinematics, spheres: ArmSpheres, config: SamplingConfig | None = None
) -> TaskSet:
    """Generates the whole task set from `config.seed`."""
    config = config or SamplingConfig()
    plain, with_obstacle = sample_regulation(kinematics, spheres, config)
    slow, fast = sample_circles(kinematics, spheres, config)
    return TaskSet(config, plain, with_obstacle, slow, fast)
