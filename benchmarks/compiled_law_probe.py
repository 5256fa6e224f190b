"""A probe, not product code: what a compiled HJB law, and a compiled HJB
tick, would buy.

The product's law is ``hjb_drake.control.laws.HjbLaw`` (numpy). Issue 15's
per-update targets are not met with it, and trimming it further buys little:
its ~15 small numpy calls are few microseconds each, and taken together they
also slow the Drake calls around them (stubbing the law out of the update
saves about twice the law's own time). This probe writes the same
arithmetic (eq. 16, the sampled-data guard with a Jacobi eigenvalue, the
saturation and the HJB residual; no feed-forward, so regulation only) as
one numba kernel. A second kernel is the whole tick after the ports are
read: the finiteness check, the forward kinematics and geometric Jacobian
of the arm's serial chain (read from the plant's joints), the pose error
(``task_space.pose_error``'s arithmetic), the law; the controller's update
is then the port reads, that one call and the three state writes
(regulation without a command stage or latency, as Table I runs it). The
probe checks both against the product (the law's command, and everything
an update leaves on the output ports) to rounding, and times, in one run
and alternated:

- the HJB controller update with the product's numpy law, the compiled
  law and the compiled tick, against the minimal loop's update (the
  yardstick) and the DiffIK controller's update;
- a 10 s kinematic regulation episode with each, against the minimal
  pydrake loop.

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

    @numba.njit(cache=True)
    def times(A, B):
        # A @ B for 4 x 4 transforms (numba's `@` needs scipy's BLAS).
        C = np.empty((4, 4))
        for i in range(4):
            for j in range(4):
                C[i, j] = (
                    A[i, 0] * B[0, j]
                    + A[i, 1] * B[1, j]
                    + (A[i, 2] * B[2, j] + A[i, 3] * B[3, j])
                )
        return C

    @numba.njit(cache=True)
    def tick(x, X_r, C_o, chain, axes, kinds, X_BE, Q, R, limits, options, out):
        # The whole HJB tick from the inputs: the finiteness check, forward
        # kinematics and the geometric Jacobian of a serial chain, the pose
        # error, the law. Writes [u (n), e (6), value, residual, saturated]
        # into `out`; returns False at a non-finite input (nothing written).
        n = x.shape[0] // 2
        total = C_o
        for i in range(x.shape[0]):
            total += x[i]
        for i in range(7):
            total += X_r[i]
        qw, qx, qy, qz = X_r[3], X_r[4], X_r[5], X_r[6]
        norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        if not (math.isfinite(total) and norm > 1e-9):
            return False
        qw, qx, qy, qz = qw / norm, qx / norm, qy / norm, qz / norm
        # X_WB along the chain: X = X @ X_PF @ Rot(axis, q) @ X_MC.
        X = np.eye(4)
        J = np.zeros((6, n))
        origins = np.empty((n, 3))
        step = np.empty((4, 4))
        for j in range(chain.shape[0]):
            X = times(X, chain[j, 0])
            v = kinds[j]
            if v >= 0:
                for i in range(3):
                    J[3 + i, v] = (
                        X[i, 0] * axes[j, 0]
                        + X[i, 1] * axes[j, 1]
                        + X[i, 2] * axes[j, 2]
                    )
                    origins[v, i] = X[i, 3]
                c, s = math.cos(x[v]), math.sin(x[v])
                ax, ay, az = axes[j, 0], axes[j, 1], axes[j, 2]
                t = 1.0 - c
                step[0, 0] = c + ax * ax * t
                step[0, 1] = ax * ay * t - az * s
                step[0, 2] = ax * az * t + ay * s
                step[1, 0] = ay * ax * t + az * s
                step[1, 1] = c + ay * ay * t
                step[1, 2] = ay * az * t - ax * s
                step[2, 0] = az * ax * t - ay * s
                step[2, 1] = az * ay * t + ax * s
                step[2, 2] = c + az * az * t
                step[0, 3] = step[1, 3] = step[2, 3] = 0.0
                step[3, 0] = step[3, 1] = step[3, 2] = 0.0
                step[3, 3] = 1.0
                X = times(X, step)
            X = times(X, chain[j, 1])
        X = times(X, X_BE)
        p = X[:3, 3]
        for v in range(n):
            w = J[3:, v]
            r = p - origins[v]
            J[0, v] = w[1] * r[2] - w[2] * r[1]
            J[1, v] = w[2] * r[0] - w[0] * r[2]
            J[2, v] = w[0] * r[1] - w[1] * r[0]
        # The rotation's quaternion (Shepperd), then e = [p - p_r ;
        # rotvec(q ⊗ q_r*)] as ``task_space.pose_error``.
        M = X  # (its rotation block)
        trace = M[0, 0] + M[1, 1] + M[2, 2]
        if trace > 0.0:
            s = 2.0 * math.sqrt(1.0 + trace)
            ew, ex, ey, ez = (
                0.25 * s,
                (M[2, 1] - M[1, 2]) / s,
                (M[0, 2] - M[2, 0]) / s,
                (M[1, 0] - M[0, 1]) / s,
            )
        elif M[0, 0] > M[1, 1] and M[0, 0] > M[2, 2]:
            s = 2.0 * math.sqrt(1.0 + M[0, 0] - M[1, 1] - M[2, 2])
            ew, ex, ey, ez = (
                (M[2, 1] - M[1, 2]) / s,
                0.25 * s,
                (M[0, 1] + M[1, 0]) / s,
                (M[0, 2] + M[2, 0]) / s,
            )
        elif M[1, 1] > M[2, 2]:
            s = 2.0 * math.sqrt(1.0 + M[1, 1] - M[0, 0] - M[2, 2])
            ew, ex, ey, ez = (
                (M[0, 2] - M[2, 0]) / s,
                (M[0, 1] + M[1, 0]) / s,
                0.25 * s,
                (M[1, 2] + M[2, 1]) / s,
            )
        else:
            s = 2.0 * math.sqrt(1.0 + M[2, 2] - M[0, 0] - M[1, 1])
            ew, ex, ey, ez = (
                (M[1, 0] - M[0, 1]) / s,
                (M[0, 2] + M[2, 0]) / s,
                (M[1, 2] + M[2, 1]) / s,
                0.25 * s,
            )
        rw = ew * qw + ex * qx + ey * qy + ez * qz
        rx = -ew * qx + ex * qw - ey * qz + ez * qy
        ry = -ew * qy + ex * qz + ey * qw - ez * qx
        rz = -ew * qz - ex * qy + ey * qx + ez * qw
        if rw < 0.0:
            rw, rx, ry, rz = -rw, -rx, -ry, -rz
        sn = math.sqrt(rx * rx + ry * ry + rz * rz)
        factor = 2.0 if sn < 1e-12 else 2.0 * math.atan2(sn, rw) / sn
        e = np.empty(6)
        e[0], e[1], e[2] = p[0] - X_r[0], p[1] - X_r[1], p[2] - X_r[2]
        e[3], e[4], e[5] = rx * factor, ry * factor, rz * factor
        feedback, scale, value, residual = hjb_feedback(
            J, e, C_o, Q, R, limits, options[0], options[1], options[2]
        )
        out[:n] = feedback
        out[n : n + 6] = e
        out[n + 6] = value
        out[n + 7] = residual
        out[n + 8] = 1.0 if scale < 1.0 else 0.0
        return True

    return hjb_feedback, tick


def serial_chain(plant, end_frame, p_TE):
    """The chain from the world to `end_frame` as the tick kernel takes it:
    per joint its fixed transforms (X_PF, X_MC) (J, 2, 4, 4), its axis
    (J, 3) and its velocity index (-1 for a weld), and X_BE (4, 4)."""
    from pydrake.multibody.tree import JointIndex

    joint_of = {}
    for index in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(index))
        joint_of[joint.child_body().index()] = joint
    joints = []
    body = end_frame.body()
    while body.index() in joint_of:
        joint = joint_of[body.index()]
        joints.append(joint)
        body = joint.parent_body()
    joints.reverse()
    chain = np.empty((len(joints), 2, 4, 4))
    axes = np.zeros((len(joints), 3))
    kinds = np.full(len(joints), -1, dtype=np.int64)
    for j, joint in enumerate(joints):
        X_PF = joint.frame_on_parent().GetFixedPoseInBodyFrame()
        X_CM = joint.frame_on_child().GetFixedPoseInBodyFrame()
        chain[j, 0] = X_PF.GetAsMatrix4()
        chain[j, 1] = X_CM.inverse().GetAsMatrix4()
        if joint.type_name() == "revolute":
            axes[j] = joint.revolute_axis()
            kinds[j] = joint.velocity_start()
        elif joint.num_velocities() != 0:
            raise ValueError(f"the probe's chain takes revolute joints: {joint.name()}")
    X_BE = end_frame.GetFixedPoseInBodyFrame().GetAsMatrix4()
    X_BE[:3, 3] += X_BE[:3, :3] @ np.asarray(p_TE, dtype=float)
    return chain, axes, kinds, X_BE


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

    hjb_feedback, tick = _kernels()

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

    class CompiledTickController(HjbController):
        """The HJB controller whose update is the probe's tick kernel: the
        ports read, one compiled call, the three state writes (regulation
        without a command stage or latency, as Table I runs it)."""

        def __init__(self, kinematics, law):
            super().__init__(
                kinematics,
                law.Q,
                law.R,
                period=law.period,
                velocity_limits=law.velocity_limits,
                feedback_threshold=law.feedback_threshold,
                singular_value_threshold=law.singular_value_threshold,
                max_damping=law.max_damping,
                step_fraction=law.step_fraction,
            )
            self._chain = serial_chain(
                kinematics.plant,
                kinematics.plant.GetFrameByName("tool0"),
                kinematics.p_TE,
            )
            self._law_arrays = (
                law.Q,
                law.R,
                law.velocity_limits,
                np.array(
                    [law.period, law.step_fraction or 0.0, law.feedback_threshold]
                ),
            )
            self._out = np.empty(self._n + 9)

        def _update(self, context, state):
            x = self._state_port.Eval(context)
            X_r = self._pose_port.Eval(context)
            cost = (
                self._cost_port.Eval(context)[0]
                if self._cost_port.HasValue(context)
                else 0.0
            )
            out, n = self._out, self._n
            discrete = state.get_mutable_discrete_state()
            start = time.perf_counter()
            finite = tick(x, X_r, cost, *self._chain, *self._law_arrays, out)
            elapsed = time.perf_counter() - start
            if not finite:
                u, limited = self._fault_command(context, discrete)
                self._write(discrete, u, np.zeros(6), (0, 0, 0, 1, 0, limited))
                return
            discrete.set_value(self._u_index, out[:n])
            discrete.set_value(self._e_index, out[n : n + 6])
            discrete.set_value(
                self._diagnostics_index,
                np.array([out[n + 6], out[n + 7], out[n + 8], 0.0, elapsed, 0.0]),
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
    compiled_tick = CompiledTickController(kinematics, numpy_law.law)

    def held_after_update(controller, q, X_r):
        # What an update leaves on the output ports (fresh context).
        context = controller.CreateDefaultContext()
        n = kinematics.num_positions
        controller.GetInputPort("estimated_state").FixValue(
            context, np.concatenate([q, np.zeros(n)])
        )
        controller.GetInputPort("desired_pose").FixValue(context, X_r)
        controller.GetInputPort("desired_twist").FixValue(context, np.zeros(6))
        controller.GetInputPort("collision_cost").FixValue(context, [0.0])
        controller._update(context, context.get_mutable_state())
        return np.concatenate(
            [
                controller.GetOutputPort(name).Eval(context)
                for name in (
                    "velocity_command",
                    "pose_error",
                    "value",
                    "hjb_residual",
                    "saturated",
                    "fault",
                )
            ]
        )

    tick_worst = max(
        float(
            np.abs(
                held_after_update(numpy_law, q, X_r)
                - held_after_update(compiled_tick, q, X_r)
            ).max()
        )
        for q, X_r in states
    )
    compile_time = time.perf_counter() - start
    diffik = make_controller(
        BASELINE_CONFIGS["drake_diffik"](),
        ControllerContext(kinematics, [], CollisionCostConfig(), lambda: None),
    )

    columns = ("numpy law", "compiled law", "compiled tick")
    passes = {
        "numpy law": controller_pass(numpy_law, states),
        "compiled law": controller_pass(compiled_law, states),
        "compiled tick": controller_pass(compiled_tick, states),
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

    factories = {
        "numpy law": None,
        "compiled law": lambda k, o, s: compiled(make_hjb_controller(HjbConfig(), k)),
        "compiled tick": lambda k, o, s: CompiledTickController(
            k, make_hjb_controller(HjbConfig(), k).law
        ),
    }
    loops = {name: [] for name in (*columns, "minimal loop")}
    for _ in range(args.rounds):
        for name, factory in factories.items():
            loops[name].append(episode(factory))
        begin = time.perf_counter()
        run_minimal_loop("kinematic", preflight.q0, X_WR, Q, R, PERIOD, 10.0)
        loops["minimal loop"].append(time.perf_counter() - begin)

    median = {name: float(np.median(v)) for name, v in updates.items()}
    best = {name: min(v) for name, v in loops.items()}
    print(
        f"On {len(states)} states, largest difference from the product: the "
        f"law kernel's command {worst:.2g}; the tick kernel's update (command, "
        f"pose error, value, residual, saturated, fault) {tick_worst:.2g} "
        f"(the first calls, compiling or loading numba's cache: "
        f"{compile_time:.2f} s).\n"
    )

    def row(label, values):
        print(f"| {label} | " + " | ".join(values) + " |")

    row("", ("numpy law (product)", "compiled law (probe)", "compiled tick (probe)"))
    row("---", ("---",) * 3)
    row("HJB update, median (µs)", (f"{median[c]:.0f}" for c in columns))
    for label, other in (("yardstick", "yardstick"), ("DiffIK update", "diffik")):
        row(
            f"{label} ({median[other]:.0f} µs) / HJB update",
            (f"{median[other] / median[c]:.2f}" for c in columns),
        )
    row("10 s kinematic regulation, best wall (s)", (f"{best[c]:.3f}" for c in columns))
    row("real-time factor", (f"{10.0 / best[c]:.0f}×" for c in columns))
    row(
        f"minimal loop ({best['minimal loop']:.3f} s, "
        f"{10.0 / best['minimal loop']:.0f}×) / ours",
        (f"{best['minimal loop'] / best[c]:.2f}" for c in columns),
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
