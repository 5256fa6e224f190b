"""A probe, not product code: what a compiled HJB law would buy.

The product's law is ``hjb_drake.control.laws.HjbLaw`` (numpy). Issue 15's
per-update targets are not met with it, and trimming it further buys little:
its ~15 small numpy calls are few microseconds each, and taken together they
also slow the Drake calls around them (stubbing the law out of the update
saves about twice the law's own time). This probe writes the same
arithmetic (eq. 16, the sampled-data guard with a Jacobi eigenvalue, the
saturation and the HJB residual; no feed-forward, so regulation only) as
one numba kernel, checks that it agrees with ``HjbLaw`` to rounding, and
times, in one run and alternated:

- the HJB controller update with either law, against the minimal loop's
  update (the yardstick) and the DiffIK controller's update;
- a 10 s kinematic regulation episode with either law, against the
  minimal pydrake loop.

It needs numba (``pip install numba``), which hjb-drake does not depend on.
The two laws round differently (the kernel sums in loop order, numpy in
BLAS order), so putting the kernel in the product moves the reference set
at the rounding level: it means recording the reference again and
re-running Table I and the avoidance benchmark.

Usage: ``python benchmarks/compiled_law_probe.py [--rounds 5]``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

try:
    import numba
except ImportError:
    numba = None


def _kernels():
    @numba.njit(cache=True)
    def largest_eigenvalue(M):
        # Cyclic Jacobi rotations on a small symmetric matrix.
        A = M.copy()
        n = A.shape[0]
        for _ in range(50):
            off = 0.0
            for p in range(n):
                for q in range(p + 1, n):
                    off += A[p, q] * A[p, q]
            if off < 1e-30:
                break
            for p in range(n):
                for q in range(p + 1, n):
                    if abs(A[p, q]) < 1e-300:
                        continue
                    theta = (A[q, q] - A[p, p]) / (2.0 * A[p, q])
                    sign = 1.0 if theta >= 0.0 else -1.0
                    t = sign / (abs(theta) + math.sqrt(theta * theta + 1.0))
                    c = 1.0 / math.sqrt(t * t + 1.0)
                    s = t * c
                    for k in range(n):
                        a_kp, a_kq = A[k, p], A[k, q]
                        A[k, p] = c * a_kp - s * a_kq
                        A[k, q] = s * a_kp + c * a_kq
                    for k in range(n):
                        a_pk, a_qk = A[p, k], A[q, k]
                        A[p, k] = c * a_pk - s * a_qk
                        A[q, k] = s * a_pk + c * a_qk
        largest = A[0, 0]
        for i in range(1, n):
            largest = max(largest, A[i, i])
        return largest

    @numba.njit(cache=True)
    def hjb_feedback(J, e, C_o, Q, R, limits, period, step_fraction, threshold):
        n = J.shape[1]
        gradient = np.zeros(n)
        for j in range(n):
            for i in range(6):
                gradient[j] += J[i, j] * e[i]
        gradient_norm = math.sqrt(np.sum(gradient * gradient))
        error_cost = 0.0
        for i in range(6):
            error_cost += e[i] * Q[i] * e[i]
        magnitude_squared = max(error_cost + C_o, 0.0)
        feedback = np.zeros(n)
        if gradient_norm > threshold:
            magnitude = math.sqrt(magnitude_squared)
            for j in range(n):
                feedback[j] = -gradient[j] * magnitude / gradient_norm / math.sqrt(R[j])
        if step_fraction > 0.0 and gradient_norm > 0.0:
            gain = period * math.sqrt(magnitude_squared) / gradient_norm
            weighted = np.empty((6, n))
            trace = 0.0
            for i in range(6):
                for j in range(n):
                    weighted[i, j] = J[i, j] * R[j] ** -0.25
                    trace += weighted[i, j] * weighted[i, j]
            if gain * trace > step_fraction:
                M = np.zeros((6, 6))
                for a in range(6):
                    for b in range(6):
                        for j in range(n):
                            M[a, b] += weighted[a, j] * weighted[b, j]
                loop_gain = gain * largest_eigenvalue(M)
                if loop_gain > step_fraction:
                    feedback *= step_fraction / loop_gain
        peak = 0.0
        for j in range(n):
            peak = max(peak, abs(feedback[j]) / limits[j])
        scale = 1.0 if peak <= 1.0 else 1.0 / peak
        feedback *= scale
        residual = 0.0
        if magnitude_squared > 0.0:
            residual = (np.sum(feedback * R * feedback) - magnitude_squared) / (
                magnitude_squared
            )
        return feedback, scale, 0.5 * error_cost + C_o, residual

    return hjb_feedback


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--states", type=int, default=200)
    args = parser.parse_args(argv)
    if numba is None:
        print("error: the probe needs numba (pip install numba)", file=sys.stderr)
        return 2

    from hjb_drake.apps.episode.preflight import run_preflight
    from hjb_drake.apps.episode.run import run_scenario
    from hjb_drake.apps.episode.scenario import load_scenario
    from hjb_drake.apps.episode.targets import target_path
    from hjb_drake.benchmark.drivers.performance import (
        PERIOD,
        controller_pass,
        minimal_update_pass,
        sample_states,
    )
    from hjb_drake.benchmark.minimal_loop import run_minimal_loop
    from hjb_drake.control.baselines import BASELINE_CONFIGS
    from hjb_drake.control.configs import HjbConfig
    from hjb_drake.control.gains import resolve_gains
    from hjb_drake.control.registry import (
        ControllerContext,
        make_controller,
        make_hjb_controller,
    )
    from hjb_drake.model.arm import make_kinematics_plant
    from hjb_drake.model.kinematics import ArmKinematics
    from hjb_drake.resources import EPISODE_SCENARIOS
    from hjb_drake.sim.configs import CollisionCostConfig
    from hjb_drake.systems.controller import HjbController
    from hjb_drake.systems.velocity_controller import ControllerInput, ControllerOutput
    from hjb_drake.task_space import pose_error, rigid_transform_from_pose

    hjb_feedback = _kernels()

    class CompiledHjbController(HjbController):
        """The HJB controller with the probe's kernel as its law."""

        def compute(self, step, memory):
            law = self.law
            velocity, scale, value, residual = hjb_feedback(
                step.J,
                step.e,
                step.collision_cost,
                law.Q,
                law.R,
                law.velocity_limits,
                law.period,
                law.step_fraction or 0.0,
                law.feedback_threshold,
            )
            return ControllerOutput(velocity, None, value, residual, scale < 1.0)

    def compiled(controller: HjbController) -> CompiledHjbController:
        law = controller.law
        return CompiledHjbController(
            controller.kinematics,
            law.Q,
            law.R,
            period=law.period,
            velocity_limits=law.velocity_limits,
            feedback_threshold=law.feedback_threshold,
            singular_value_threshold=law.singular_value_threshold,
            max_damping=law.max_damping,
            step_fraction=law.step_fraction,
        )

    kinematics = ArmKinematics(make_kinematics_plant())
    states = sample_states(kinematics, args.states)
    numpy_law = make_hjb_controller(HjbConfig(), kinematics)
    compiled_law = compiled(numpy_law)
    start = time.perf_counter()
    worst = 0.0
    for q, X_r in states:
        X, J = kinematics.pose_and_jacobian(q)
        e = pose_error(X, X_r)
        expected = numpy_law.law.command_from_finite(J, e, 0.0, None)
        zeros = np.zeros(6)
        step = ControllerInput(0.0, q, zeros, X, J, X_r, zeros, e, 0.0)
        got = compiled_law.compute(step, None)
        worst = max(
            worst,
            float(np.abs(got.velocity - expected.velocity).max()),
            abs(got.residual - expected.residual),
        )
    compile_time = time.perf_counter() - start
    diffik = make_controller(
        BASELINE_CONFIGS["drake_diffik"](),
        ControllerContext(kinematics, [], CollisionCostConfig(), lambda: None),
    )

    passes = {
        "numpy law": controller_pass(numpy_law, states),
        "compiled law": controller_pass(compiled_law, states),
        "yardstick": minimal_update_pass(kinematics, states),
        "diffik": controller_pass(diffik, states),
    }
    updates = {name: [] for name in passes}
    for _ in range(args.rounds):
        for name, run in passes.items():
            updates[name].append(1e6 * float(np.median(run())))

    scenario = load_scenario(EPISODE_SCENARIOS, "regulation")
    scenario.plant.mode = "kinematic"
    scenario.duration = 10.0
    scenario.controller = HjbConfig()
    scenario.command_stage.enabled = False
    preflight = run_preflight(scenario)
    Q, R = resolve_gains("default")
    X_WR = rigid_transform_from_pose(target_path(scenario.target).pose())

    def episode(factory):
        begin = time.perf_counter()
        run_scenario(scenario, preflight=preflight, controller_factory=factory)
        return time.perf_counter() - begin

    loops = {"numpy law": [], "compiled law": [], "minimal loop": []}
    for _ in range(args.rounds):
        loops["numpy law"].append(episode(None))
        loops["compiled law"].append(
            episode(lambda k, o, s: compiled(make_hjb_controller(HjbConfig(), k)))
        )
        begin = time.perf_counter()
        run_minimal_loop("kinematic", preflight.q0, X_WR, Q, R, PERIOD, 10.0)
        loops["minimal loop"].append(time.perf_counter() - begin)

    median = {name: float(np.median(v)) for name, v in updates.items()}
    best = {name: min(v) for name, v in loops.items()}
    print(
        f"The kernel against HjbLaw on {len(states)} states: largest difference "
        f"{worst:.2g} (its first calls, compiling or loading numba's cache: "
        f"{compile_time:.2f} s).\n"
    )
    print("| | numpy law (product) | compiled law (probe) |")
    print("|---|---|---|")
    print(
        f"| HJB update, median (µs) | {median['numpy law']:.0f} | "
        f"{median['compiled law']:.0f} |"
    )
    for label, other in (("yardstick", "yardstick"), ("DiffIK update", "diffik")):
        print(
            f"| {label} ({median[other]:.0f} µs) / HJB update | "
            f"{median[other] / median['numpy law']:.2f} | "
            f"{median[other] / median['compiled law']:.2f} |"
        )
    print(
        f"| 10 s kinematic regulation, best wall (s) | {best['numpy law']:.3f} | "
        f"{best['compiled law']:.3f} |"
    )
    print(
        f"| minimal loop ({best['minimal loop']:.3f} s) / ours | "
        f"{best['minimal loop'] / best['numpy law']:.2f} | "
        f"{best['minimal loop'] / best['compiled law']:.2f} |"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
