"""Static plots of one episode (after the paper's Figure 2), with matplotlib.

Only ``matplotlib.figure.Figure`` is used, never pyplot, so plotting needs no
display and leaves matplotlib's global backend alone.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from hjb_drake.apps.episode.run import EpisodeResult
from hjb_drake.geometry import obstacles as obstacle_geometry
from hjb_drake.model.arm import make_kinematics_plant
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.output_files import write_atomically
from hjb_drake.sim.configs import BoxObstacle, CylinderObstacle

FIGURE_SIZE = (14.0, 9.0)
DPI = 110
_AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")
_JOINT_COLORS = (
    "tab:blue",
    "tab:orange",
    "tab:green",
    "tab:red",
    "tab:purple",
    "tab:brown",
)


def _kinematics(result: EpisodeResult) -> ArmKinematics:
    return ArmKinematics(make_kinematics_plant(), p_TE=result.scenario.tool_offset)


def end_effector_positions(result: EpisodeResult) -> np.ndarray:
    """Returns the end effector's positions in W along the episode.

    Args:
        result: a simulated episode; its joint positions ``result.q`` are used
            with the scenario's tool offset.

    Returns:
        An (N, 3) array of positions, metres.
    """
    kinematics = _kinematics(result)
    positions = [kinematics.pose(q)[:3] for q in np.asarray(result.q, dtype=float)]
    return np.asarray(positions, dtype=float).reshape(-1, 3)


def _title(result: EpisodeResult) -> str:
    scenario = result.scenario
    if result.converged:
        status = f"converged at t = {result.convergence_time:.2f} s"
    else:
        status = f"not converged (final RMS {result.final_rms_error:.2g})"
    parts = [
        f"{scenario.name}",
        f"{scenario.plant.mode} plant",
        status,
        f"ANTC {result.antc:.4g}",
    ]
    if result.collided:
        parts.append(f"COLLISION (min clearance {100.0 * result.min_clearance:.1f} cm)")
    return "  |  ".join(parts)


def _plot_position_error(ax, result: EpisodeResult) -> None:
    t = result.times
    e = result.e[:, :3]
    for i, (label, color) in enumerate(zip("xyz", _AXIS_COLORS)):
        ax.plot(t, e[:, i], color=color, lw=1.2, label=f"$e_{label}$")
    ax.plot(t, np.linalg.norm(e, axis=1), color="k", lw=1.6, label=r"$\|e_p\|$")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_title("(a) position error")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("error (m)")
    ax.legend(loc="upper right", fontsize=8, ncol=2)


def _plot_orientation_error(ax, result: EpisodeResult) -> None:
    t = result.times
    e = result.e[:, 3:]
    for i, (label, color) in enumerate(zip("xyz", _AXIS_COLORS)):
        ax.plot(t, e[:, i], color=color, lw=1.2, label=rf"$e_{{\theta {label}}}$")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_title("(b) orientation error")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("error (rad)")
    ax.legend(loc="upper right", fontsize=8)


def _plot_joint_velocities(ax, result: EpisodeResult, limits: np.ndarray) -> None:
    t = result.times
    for i in range(result.u.shape[1]):
        color = _JOINT_COLORS[i % len(_JOINT_COLORS)]
        ax.plot(t, result.u[:, i], color=color, lw=1.1, label=f"$u_{i + 1}$")
    # Joints sharing a limit share one pair of dashed lines.
    for limit in np.unique(np.round(limits, 6)):
        joints = [
            str(i + 1) for i in range(limits.size) if abs(limits[i] - limit) < 1e-6
        ]
        for sign in (1.0, -1.0):
            ax.axhline(sign * limit, color="0.35", ls="--", lw=0.9)
        ax.annotate(
            f"limit, joints {','.join(joints)}",
            xy=(t[-1] if t.size else 1.0, limit),
            xycoords="data",
            ha="right",
            va="bottom",
            fontsize=7,
            color="0.35",
        )
    peak = float(np.max(np.abs(result.u))) if result.u.size else 1.0
    bound = 1.15 * max(peak, float(np.max(limits)))
    ax.set_ylim(-bound, bound)
    ax.set_title("(c) joint velocity commands")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("velocity (rad/s)")
    ax.legend(loc="lower right", fontsize=8, ncol=3)


def _sphere_surface(center, radius: float, resolution: int = 24):
    theta = np.linspace(0.0, np.pi, resolution)
    phi = np.linspace(0.0, 2.0 * np.pi, 2 * resolution)
    x = center[0] + radius * np.outer(np.sin(theta), np.cos(phi))
    y = center[1] + radius * np.outer(np.sin(theta), np.sin(phi))
    z = center[2] + radius * np.outer(np.cos(theta), np.ones_like(phi))
    return x, y, z


def _in_world(X_WO, points_O: np.ndarray):
    """(3, m, n) grids of points in O, as x, y, z grids in W."""
    R = X_WO.rotation().matrix()
    p = X_WO.translation()
    points_W = np.einsum("ij,jmn->imn", R, points_O) + p[:, None, None]
    return points_W[0], points_W[1], points_W[2]


def _box_surfaces(X_WO, size) -> list:
    """The six faces of a box of full side lengths `size`, posed at X_WO."""
    half = 0.5 * np.asarray(size, dtype=float)
    s = np.array([-1.0, 1.0])
    faces = []
    for axis in range(3):
        u_axis, v_axis = [a for a in range(3) if a != axis]
        u, v = np.meshgrid(s * half[u_axis], s * half[v_axis], indexing="ij")
        for side in s:
            grid = np.zeros((3, 2, 2))
            grid[axis] = side * half[axis]
            grid[u_axis] = u
            grid[v_axis] = v
            faces.append(_in_world(X_WO, grid))
    return faces


def _cylinder_surfaces(X_WO, radius: float, length: float, resolution=32) -> list:
    """A cylinder's side and its two caps, along O's z axis, posed at X_WO."""
    phi = np.linspace(0.0, 2.0 * np.pi, resolution)
    z = np.array([-0.5, 0.5]) * length
    side = np.stack(
        [
            radius * np.outer(np.ones(2), np.cos(phi)),
            radius * np.outer(np.ones(2), np.sin(phi)),
            np.outer(z, np.ones_like(phi)),
        ]
    )
    surfaces = [_in_world(X_WO, side)]
    rho = np.array([0.0, radius])
    for height in z:
        cap = np.stack(
            [
                np.outer(rho, np.cos(phi)),
                np.outer(rho, np.sin(phi)),
                np.full((2, phi.size), height),
            ]
        )
        surfaces.append(_in_world(X_WO, cap))
    return surfaces


def obstacle_surfaces(obstacle, t: float = 0.0) -> list:
    """An obstacle's surface at time t as (x, y, z) grids in W, for
    ``plot_surface``: a sphere, a box's six faces or a cylinder's side and
    caps."""
    X_WO = obstacle_geometry.pose(obstacle, t)
    if isinstance(obstacle, BoxObstacle):
        return _box_surfaces(X_WO, obstacle.size)
    if isinstance(obstacle, CylinderObstacle):
        return _cylinder_surfaces(X_WO, float(obstacle.radius), float(obstacle.length))
    return [_sphere_surface(X_WO.translation(), float(obstacle.radius))]


def _plot_path_3d(ax, result: EpisodeResult, positions: np.ndarray) -> None:
    # Draw in the order given (obstacles, target, path, markers) rather than
    # by depth, so the end-effector path stays visible over the target path.
    ax.computed_zorder = False
    target = np.asarray(result.desired_pose, dtype=float)[:, :3]
    extents = [positions]
    obstacles = result.scenario.obstacles
    many = len(obstacles) > MAX_LEGEND_OBSTACLES
    if many:
        # One legend entry for them all.
        ax.plot(
            [],
            [],
            color="tab:red",
            alpha=0.5,
            lw=6,
            label=f"{len(obstacles)} obstacles",
        )
    end_time = float(result.times[-1]) if len(result.times) else 0.0
    for obstacle in obstacles:
        # A moving obstacle is drawn where it starts and, fainter, where it
        # is at the end, its centre's path dashed between.
        motion = obstacle_geometry.motion(obstacle)
        moving = motion.moving
        if moving:
            # Its centre's path over the run (a script's waypoints bend it).
            times = np.linspace(0.0, end_time, 200)
            centers = np.array([motion.center(t) for t in times])
            ax.plot(*centers.T, color="tab:red", lw=1.0, ls="--", alpha=0.6, zorder=1)
        for t, alpha in [(0.0, 0.25)] + ([(end_time, 0.1)] if moving else []):
            for surface in obstacle_surfaces(obstacle, t):
                ax.plot_surface(
                    *surface, color="tab:red", alpha=alpha, linewidth=0.0, zorder=1
                )
                extents.append(
                    np.array(
                        [
                            [surface[i].min() for i in range(3)],
                            [surface[i].max() for i in range(3)],
                        ]
                    )
                )
        if not many:
            # A proxy artist, as surfaces do not appear in legends.
            ax.plot(
                [],
                [],
                color="tab:red",
                alpha=0.5,
                lw=6,
                label=f"obstacle '{obstacle.name}'",
            )
    fixed_target = bool(target.size) and bool(np.ptp(target, axis=0).max() < 1e-9)
    if target.size and not fixed_target:
        extents.append(target)
        ax.plot(
            *target.T,
            color="tab:green",
            lw=3.0,
            alpha=0.45,
            zorder=2,
            label="target path",
        )
    ax.plot(*positions.T, color="tab:blue", lw=1.4, zorder=3, label="end effector")
    ax.scatter(
        *positions[0], color="tab:blue", marker="o", s=40, zorder=4, label="start"
    )
    ax.scatter(
        *positions[-1], color="tab:blue", marker="x", s=40, zorder=4, label="end"
    )
    if fixed_target:
        extents.append(target[:1])
        ax.scatter(
            *target[0], color="tab:green", marker="*", s=160, zorder=5, label="target"
        )
    elif target.size:
        ax.scatter(
            *target[0],
            color="tab:green",
            marker="*",
            s=100,
            zorder=5,
            label="target at t = 0",
        )
    points = np.vstack(extents)
    low, high = points.min(axis=0), points.max(axis=0)
    middle = 0.5 * (low + high)
    half = 0.5 * max(float(np.max(high - low)), 0.05) * 1.1
    ax.set_xlim(middle[0] - half, middle[0] + half)
    ax.set_ylim(middle[1] - half, middle[1] + half)
    ax.set_zlim(middle[2] - half, middle[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    ax.set_xlabel("x (m)", fontsize=8)
    ax.set_ylabel("y (m)", fontsize=8)
    ax.set_zlabel("z (m)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.set_title("(d) end-effector path in W")
    ax.legend(loc="upper left", fontsize=7)


def _plot_rms_error(ax, result: EpisodeResult) -> None:
    t = result.times
    rms = np.maximum(result.rms_error, 1e-12)
    threshold = result.scenario.convergence_threshold
    ax.semilogy(t, rms, color="k", lw=1.4, label="RMS error")
    ax.axhline(
        threshold, color="tab:red", ls="--", lw=1.0, label=f"threshold {threshold:g}"
    )
    if result.converged:
        ax.axvline(result.convergence_time, color="tab:green", ls=":", lw=1.4)
        ax.annotate(
            f"converged\nt = {result.convergence_time:.2f} s",
            xy=(result.convergence_time, threshold),
            xytext=(6, 10),
            textcoords="offset points",
            fontsize=8,
            color="tab:green",
        )
    ax.set_title("(e) RMS pose error (m and rad mixed)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("RMS error")
    ax.legend(loc="upper right", fontsize=8)


# Obstacles drawn one line each in the clearance panel; past this, the
# nearest one at each instant.
MAX_LEGEND_OBSTACLES = 6


def _plot_clearance(ax, result: EpisodeResult) -> None:
    t = result.times
    ax.plot(t, 100.0 * result.clearance, color="k", lw=1.5, label="whole arm")
    ee = np.asarray(result.end_effector_clearance, dtype=float).reshape(t.size, -1)
    names = [obstacle.name for obstacle in result.scenario.obstacles]
    if ee.shape[1] <= MAX_LEGEND_OBSTACLES:
        for j in range(ee.shape[1]):
            name = names[j] if j < len(names) else str(j)
            ax.plot(
                t, 100.0 * ee[:, j], lw=1.2, ls="-.", label=f"end effector to '{name}'"
            )
    else:
        # Past a few obstacles, one line per obstacle is noise: the nearest.
        ax.plot(
            t,
            100.0 * ee.min(axis=1),
            lw=1.2,
            ls="-.",
            label=f"end effector to the nearest of {ee.shape[1]} obstacles",
        )
    ax.axhline(0.0, color="tab:red", lw=1.0)
    if result.clearance.size:
        k = int(np.argmin(result.clearance))
        ax.scatter(
            [t[k]],
            [100.0 * result.clearance[k]],
            color="tab:red",
            zorder=3,
            s=20,
            label=f"min {100.0 * result.clearance[k]:.1f} cm",
        )
    ax.set_title("(f) clearance to obstacles (signed)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("clearance (cm)")
    ax.legend(loc="upper right", fontsize=8)


def make_episode_figure(
    result: EpisodeResult, positions: np.ndarray | None = None
) -> Figure:
    """Builds the episode figure (see ``plot_episode``) without saving it.

    Args:
        result: a simulated episode.
        positions: its end-effector positions (N, 3), when already computed;
            by default from ``end_effector_positions``.

    Returns:
        The figure, not attached to pyplot.
    """
    kinematics = _kinematics(result)
    if positions is None:
        positions = end_effector_positions(result)
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    limits = np.asarray(kinematics.velocity_limits(), dtype=float)
    has_obstacles = len(result.scenario.obstacles) > 0

    fig = Figure(figsize=FIGURE_SIZE, dpi=DPI, layout="constrained")
    grid = fig.add_gridspec(2, 3)
    _plot_position_error(fig.add_subplot(grid[0, 0]), result)
    _plot_orientation_error(fig.add_subplot(grid[0, 1]), result)
    _plot_joint_velocities(fig.add_subplot(grid[0, 2]), result, limits)
    _plot_path_3d(fig.add_subplot(grid[1, 0], projection="3d"), result, positions)
    if has_obstacles:
        _plot_rms_error(fig.add_subplot(grid[1, 1]), result)
        _plot_clearance(fig.add_subplot(grid[1, 2]), result)
    else:
        _plot_rms_error(fig.add_subplot(grid[1, 1:]), result)
    fig.suptitle(_title(result), fontsize=12)
    return fig


def plot_episode(
    result: EpisodeResult, path, *, positions: np.ndarray | None = None
) -> Path:
    """Writes a PNG summarizing one episode.

    Panels: (a) position error and its norm, (b) orientation error, (c) joint
    velocity commands with their limits, (d) the end-effector path with the
    target and the obstacles, (e) the RMS error against the convergence
    threshold and, with obstacles, (f) the whole-arm and end-effector
    clearances.

    Args:
        result: a simulated episode.
        path: where to write the PNG (parent folders are created).
        positions: the end-effector positions (N, 3), when already computed.

    Returns:
        The path written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = make_episode_figure(result, positions)
    write_atomically(
        path, lambda temporary: fig.savefig(temporary, format="png", dpi=DPI)
    )
    return path


def plot_law_comparison(results: dict, path) -> Path:
    """Writes a PNG comparing episodes of one scenario under different laws:
    the 3-D end-effector paths with the target and obstacles, the whole-arm
    clearance and the RMS error against time.

    Args:
        results: label -> EpisodeResult (same scenario, e.g. "paper" and
            "hjb_avoid").
        path: the PNG to write.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure = Figure(figsize=(15, 5), dpi=110)
    axes_path = figure.add_subplot(1, 3, 1, projection="3d")
    axes_clearance = figure.add_subplot(1, 3, 2)
    axes_error = figure.add_subplot(1, 3, 3)
    first = next(iter(results.values()))
    for label, result in results.items():
        p = end_effector_positions(result)
        axes_path.plot(p[:, 0], p[:, 1], p[:, 2], label=label)
        axes_clearance.plot(result.times, 100 * result.clearance, label=label)
        axes_error.semilogy(
            result.times, np.maximum(result.rms_error, 1e-12), label=label
        )
    target = first.desired_pose[0, :3]
    axes_path.scatter(*target, marker="*", s=120, color="tab:green", label="target")
    for obstacle in first.scenario.obstacles:
        u, v = np.mgrid[0 : 2 * np.pi : 24j, 0 : np.pi : 12j]
        c, r = np.asarray(obstacle.center), obstacle.radius
        axes_path.plot_surface(
            c[0] + r * np.cos(u) * np.sin(v),
            c[1] + r * np.sin(u) * np.sin(v),
            c[2] + r * np.cos(v),
            color="tab:red",
            alpha=0.3,
        )
    axes_path.set_title("end-effector paths in W")
    axes_path.set_xlabel("x (m)")
    axes_path.set_ylabel("y (m)")
    axes_path.set_zlabel("z (m)")
    axes_path.legend(loc="upper left", fontsize=8)
    axes_clearance.axhline(0.0, color="tab:red", linewidth=1)
    axes_clearance.set_title("whole-arm clearance to the obstacle (signed)")
    axes_clearance.set_xlabel("time (s)")
    axes_clearance.set_ylabel("clearance (cm)")
    axes_clearance.legend()
    axes_error.axhline(
        first.scenario.convergence_threshold, color="gray", linestyle="--"
    )
    axes_error.set_title("RMS pose error")
    axes_error.set_xlabel("time (s)")
    axes_error.legend()
    figure.suptitle(f"{first.scenario.name}: the paper's law against hjb_avoid")
    figure.tight_layout()
    write_atomically(path, figure.savefig)
    return path
