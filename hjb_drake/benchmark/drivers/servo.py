"""The visual servoing laws of ``hjb_drake.control.servo`` on a free-flying
camera (no arm yet: the commanded twist is the camera's; issue 40's first
measurement), servoing onto four points of a 20 cm square 1 m ahead.

    hjb-drake benchmark servo --output-dir docs/results

(``python benchmarks/servo.py`` runs the same.) Writes ``servo.md`` under
``outputs/servo`` unless told where. Tasks: starts sampled from the goal
by a rotation about a uniform random axis of up to ``--max-angle`` degrees
and a shift uniform in a box (this page's own sampler), and the classical
hard cases, rotations about the optical axis. Per law: converged (the
feature error below 1e-3 within the run), the frames with every feature
in a 60° x 45° view, the camera's path length against the straight line.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from hjb_drake.benchmark.options import invocation
from hjb_drake.control import servo
from hjb_drake.output_files import OUTPUTS, write_text_atomically
from hjb_drake.versions import provenance_line

# Four points of a 20 cm square in W, 1 m in front of the goal camera.
SQUARE_W = np.array(
    [[-0.1, -0.1, 1.0], [0.1, -0.1, 1.0], [0.1, 0.1, 1.0], [-0.1, 0.1, 1.0]]
)
# The goal camera X_WC*: at the origin, looking along +z (W = C*).
GOAL = RigidTransform()
# The view: 60° x 45° (half-extents in normalized coordinates).
HALF_WIDTH = math.tan(math.radians(30.0))
HALF_HEIGHT = math.tan(math.radians(22.5))
# A run has converged when ‖s − s*‖ is below this.
CONVERGED = 1e-3
# The laws compared: (name, law, IBVS estimate, metric damping).
LAWS = (
    ("HJB, the paper's structure (constant diagonal R)", "hjb", None, None),
    ("HJB, image metric R = J_sᵀQJ_s + 0.01 I", "hjb", None, 0.01),
    ("IBVS, L̂ at the current features", "ibvs", "current", None),
    ("IBVS, L̂ at the desired features", "ibvs", "desired", None),
    ("IBVS, L̂ their mean", "ibvs", "mean", None),
    ("PBVS", "pbvs", None, None),
)


def points_in(X_WC: RigidTransform, points_W=SQUARE_W) -> np.ndarray:
    """The points (N, 3) in the camera frame C."""
    return X_WC.inverse().multiply(np.asarray(points_W, dtype=float).T).T


def _rotation_step(omega, dt) -> np.ndarray:
    angle = float(np.linalg.norm(omega)) * dt
    if angle == 0.0:
        return np.eye(3)
    return AngleAxis(angle, omega / np.linalg.norm(omega)).rotation()


def move(X_WC: RigidTransform, twist_W, dt) -> RigidTransform:
    """The camera moved by its twist [v ; ω] in W for dt."""
    v, omega = np.asarray(twist_W[:3]), np.asarray(twist_W[3:])
    R = _rotation_step(omega, dt) @ X_WC.rotation().matrix()
    return RigidTransform(RotationMatrix(R), X_WC.translation() + v * dt)


@dataclass
class ServoRun:
    """One run of a law from a start."""

    # ‖s − s*‖ at the start and the end.
    initial_error: float
    final_error: float
    # The share of frames with every feature in view.
    in_view: float
    # The camera's path length, m; the straight line's.
    path_length: float
    straight_line: float
    # The HJB law's potential at each step (empty for the others).
    potentials: np.ndarray
    # Whether the points stayed in front of the camera.
    in_front: bool

    @property
    def converged(self) -> bool:
        return self.in_front and self.final_error < CONVERGED


def run_servo(
    X_WC: RigidTransform,
    law: str,
    *,
    seconds: float = 8.0,
    dt: float = 0.004,
    estimate: str = "current",
    damping: float | None = None,
    gain: float = 1.0,
    q_weight: float = 4.0,
) -> ServoRun:
    """Servos the free-flying camera from X_WC onto the goal's features
    with `law` ("hjb", "ibvs" with `estimate`, "pbvs"); the HJB law with
    diag(Q) = `q_weight`, R = I or, given `damping`, ``image_metric``."""
    s_star = servo.project(points_in(GOAL)).reshape(-1)
    L_star = servo.interaction_matrix(s_star, points_in(GOAL)[:, 2])
    initial = float(np.linalg.norm(servo.project(points_in(X_WC)).reshape(-1) - s_star))
    straight = float(np.linalg.norm(X_WC.translation() - GOAL.translation()))
    in_view = 0
    length = 0.0
    potentials = []
    steps = round(seconds / dt)
    for _ in range(steps):
        points = points_in(X_WC)
        if not np.all(points[:, 2] > 0.0):
            return ServoRun(
                initial,
                math.inf,
                in_view / steps,
                length,
                straight,
                np.array(potentials),
                False,
            )
        s = servo.project(points).reshape(-1)
        e = s - s_star
        in_view += bool(
            np.all(np.abs(s[0::2]) <= HALF_WIDTH)
            and np.all(np.abs(s[1::2]) <= HALF_HEIGHT)
        )
        L = servo.interaction_matrix(s, points[:, 2])
        M = servo.camera_twist_map(X_WC.rotation().matrix(), np.zeros(3))
        if law == "hjb":
            border = servo.border_cost(
                s, HALF_WIDTH, HALF_HEIGHT, w=0.05, k=30.0, margin=0.08
            )
            J_s = servo.feature_jacobian(L, M, np.eye(6))
            Q = np.full(len(e), q_weight)
            R = np.ones(6) if damping is None else servo.image_metric(J_s, Q, damping)
            command = servo.hjb_servo_velocity(J_s, e, Q, R, border=border)
            u = command.velocity
            potentials.append(command.potential)
        elif law == "ibvs":
            v_C = servo.ibvs_camera_twist(e, L, L_star, gain, estimate)
            u = np.linalg.solve(M, v_C)
        elif law == "pbvs":
            X_DC = GOAL.inverse() @ X_WC
            v_C = servo.pbvs_camera_twist(
                X_DC.rotation().matrix(), X_DC.translation(), gain
            )
            u = np.linalg.solve(M, v_C)
        else:
            raise ValueError(f"law: one of hjb, ibvs, pbvs, got {law!r}")
        moved = move(X_WC, u, dt)
        length += float(np.linalg.norm(moved.translation() - X_WC.translation()))
        X_WC = moved
    final = servo.project(points_in(X_WC)).reshape(-1) - s_star
    return ServoRun(
        initial,
        float(np.linalg.norm(final)),
        in_view / steps,
        length,
        straight,
        np.array(potentials),
        True,
    )


def sample_starts(count: int, max_angle_deg: float, seed: int) -> list[RigidTransform]:
    """Starts: a rotation about a uniform random axis, angle uniform in
    [0, max_angle], and a shift uniform in ±15 cm sideways, −40..+10 cm
    along the optical axis."""
    rng = np.random.default_rng(seed)
    starts = []
    for _ in range(count):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = math.radians(rng.uniform(0.0, max_angle_deg))
        p = rng.uniform([-0.15, -0.15, -0.4], [0.15, 0.15, 0.1])
        starts.append(RigidTransform(RotationMatrix(AngleAxis(angle, axis)), p))
    return starts


def hard_cases() -> dict[str, RigidTransform]:
    """Rotations about the optical axis, 10 cm back."""
    return {
        f"{deg}° about the optical axis": RigidTransform(
            RollPitchYaw([0.0, 0.0, math.radians(deg)]), [0.0, 0.0, -0.1]
        )
        for deg in (90, 150)
    }


def write_page(path: Path, results: dict, hard: dict, args, command: str, wall: float):
    lines = [
        "# Visual servoing laws on a free-flying camera",
        "",
        (
            "The laws of `hjb_drake.control.servo` (issue 40) commanding a "
            "camera's twist directly, no arm yet, onto four points of a 20 cm "
            "square 1 m ahead (the goal view: the square centred). Measured by"
        ),
        "",
        f"    {command}",
        "",
        f"in {wall:.0f} s.",
        "",
        provenance_line(),
        "",
        (
            f"{args.tasks} starts from this page's sampler (a rotation about a "
            f"random axis of up to {args.max_angle:g}°, a shift of ±15 cm "
            f"sideways and −40..+10 cm along the axis; seed {args.seed}), "
            f"{args.seconds:g} s each at 250 Hz. Converged: ‖s − s*‖ < "
            f"{CONVERGED:g} at the end. In view: the frames with all four "
            "features in a 60° x 45° image. The HJB law: diag(Q) = 4, the "
            "border cost C_vis (w 0.05, k 30, margin 0.08); IBVS and PBVS at "
            "gain 1."
        ),
        "",
        "| law | converged | features in view (mean of frames) | path / straight line (median) | final ‖s − s*‖ (median) |",
        "|---|---|---|---|---|",
    ]
    for name, runs in results.items():
        converged = sum(r.converged for r in runs)
        ratio = [r.path_length / r.straight_line for r in runs if r.straight_line > 0]
        lines.append(
            f"| {name} | {converged}/{len(runs)} | "
            f"{100 * np.mean([r.in_view for r in runs]):.1f} % | "
            f"{np.median(ratio):.2f} | {np.median([r.final_error for r in runs]):.1e} |"
        )
    lines += [
        "",
        "The classical hard cases (path length in m; the straight line is 0.10 m):",
        "",
        "| law | " + " | ".join(hard_cases()) + " |",
        "|---|" + "---|" * len(hard_cases()),
    ]
    for name, runs in hard.items():
        cells = []
        for run in runs:
            if not run.in_front:
                cells.append("the points went behind the camera")
            else:
                cells.append(
                    f"{'converged' if run.converged else 'not converged'}, "
                    f"path {run.path_length:.2f} m, in view {100 * run.in_view:.0f} %"
                )
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += [
        "",
        (
            "With the paper's constant diagonal R the HJB law's direction is "
            "J_sᵀQe, the gradient of P, whose speed along J_s's weak "
            "directions is small. `image_metric`, the state-dependent control "
            "weight R(q) = J_sᵀQJ_s + μI, keeps the closed form and its HJB "
            "identity "
            "(uᵀRu = eᵀQe + C) and takes the damped Gauss-Newton direction."
        ),
        "",
    ]
    return write_text_atomically(path, "\n".join(lines))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--output-dir",
        type=Path,
        default=OUTPUTS / "servo",
        help="where servo.md goes; default: outputs/servo (the committed "
        "page: docs/results)",
    )
    parser.add_argument("--tasks", type=int, default=16, help="sampled starts")
    parser.add_argument("--seed", type=int, default=40, help="the sampler's seed")
    parser.add_argument(
        "--max-angle", type=float, default=45.0, help="largest start rotation, deg"
    )
    parser.add_argument("--seconds", type=float, default=10.0, help="per run")
    args = parser.parse_args(argv)
    if args.tasks < 1:
        parser.error(f"--tasks: must be >= 1, got {args.tasks}")
    if not 0.0 <= args.max_angle <= 180.0:
        parser.error(f"--max-angle: must be in [0, 180], got {args.max_angle}")
    if not args.seconds > 0.0:
        parser.error(f"--seconds: must be > 0, got {args.seconds}")
    start = time.perf_counter()
    starts = sample_starts(args.tasks, args.max_angle, args.seed)
    results, hard = {}, {}
    for name, law, estimate, damping in LAWS:
        options = {"seconds": args.seconds, "damping": damping}
        if estimate is not None:
            options["estimate"] = estimate
        results[name] = [run_servo(X, law, **options) for X in starts]
        hard[name] = [run_servo(X, law, **options) for X in hard_cases().values()]
        print(
            f"{name}: {sum(r.converged for r in results[name])}/{args.tasks}",
            flush=True,
        )
    wall = time.perf_counter() - start
    command = invocation(list(sys.argv[1:] if argv is None else argv))
    page = write_page(args.output_dir / "servo.md", results, hard, args, command, wall)
    print(f"wrote {page} ({wall:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
