"""The obstacle-aware HJB controller (``hjb_avoid``) as a discrete Drake
system."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pydrake.systems.framework import AbstractStateIndex, BasicVector

from hjb_drake.control import laws
from hjb_drake.control.avoid import (
    STATUS_ESCAPING,
    STATUS_FREE,
    AvoidanceConfig,
    EscapeMemory,
    hjb_avoid_velocity,
)
from hjb_drake.control.gains import resolve_gains
from hjb_drake.geometry.arm_spheres import ArmSpheres
from hjb_drake.geometry.shapes import pack_obstacles
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.systems.callbacks import weak_method
from hjb_drake.systems.velocity_controller import (
    ControllerInput,
    ControllerOutput,
    JointVelocityController,
)

# Layout of the avoidance_status output.
AVOIDANCE_STATUS_FIELDS = (
    "status",
    "cost",
    "min_clearance",
    "opposition",
    "stall_ratio",
    "escape_onsets",
)


class HjbAvoidController(JointVelocityController):
    """HJB regulation that steers around obstacles, sampled at a fixed rate.

    The law (``hjb_drake.control.avoid``): with P = ½eᵀQe + C(q), C the
    whole-arm collision cost of the arm's spheres against the obstacles plus
    the joint-limit cost,

        u = −R^{-1/2} Φ sqrt(eᵀQe + C) + u_ff,   Φ = R^{-1/2}∇P/‖R^{-1/2}∇P‖,

    so the paper's HJB magnitude is kept (uᵀRu = eᵀQe + C) and dP/dt ≤ 0;
    the obstacles are inflated by a 1 cm margin, the static ones' cost
    fades out at the goal, the feedback is scaled by the sampled-data guard
    and by the approach-speed limit, u_ff cancels the approach of moving
    obstacles, and a tangential term is faded in while escaping a local
    minimum. The common saturation (base class) scales the
    whole command to the joint-velocity limits (done in ``compute``, so that
    the reported HJB residual is that of the command sent).

    The controller ignores its ``collision_cost`` input (the observer's
    end-effector C_o): it computes its own whole-arm cost from ``spheres``
    and ``obstacles``. Moving obstacles are evaluated at the tick's time:
    centre = c0 + v·t.

    .. pydrake_system::

        name: HjbAvoidController
        input_ports:
        - estimated_state
        - desired_pose
        - desired_twist
        - collision_cost
        output_ports:
        - velocity_command
        - pose_error
        - value
        - hjb_residual
        - saturated
        - fault
        - compute_time
        - avoidance_status

    Ports (the first eleven as in ``JointVelocityController``):
        estimated_state (2n), desired_pose (7), desired_twist (6, unused: a
            regulation law), collision_cost (1, unused).
        velocity_command (n): the saturated command, rad/s.
        pose_error (6): e at the last update.
        value (1): P = ½eᵀQe + C at the last update.
        hjb_residual (1): (uᵀRu − (eᵀQe + C))/(eᵀQe + C) of the feedback
            sent: 0 unless the guard or the saturation slowed it.
        saturated (1), fault (1), compute_time (1): as in the base class.
        avoidance_status (6): [status, C, min clearance (m), opposition
            cosine κ, stall ratio ρ, number of escapes started], from the
            memory at the last update. status: 0 free, 1 escaping a local
            minimum, 2 stalled at one (detected, not escaping). The same
            values are in the memory (``EscapeMemory``), which a user reads
            from a context with ``controller.escape_memory(context)``.

    Args:
        kinematics: pose and Jacobian of the end effector.
        Q: diag(Q), 6-vector.
        R: diag(R), n-vector.
        obstacles: spheres with ``center``, ``radius`` and optionally a
            constant ``velocity`` (e.g. ``scenario.SphereObstacle``,
            ``shapes.SphereShape``), or ``shapes.BoxShape`` /
            ``CylinderShape`` (``hjb_drake.geometry.shapes``).
        spheres: the arm's collision spheres.
        w, k: collision cost weight and fall-off rate (1/m).
        influence_distance: d_inf, m: no cost beyond this clearance.
        joint_limit_margin: rad from a limit at which its cost starts.
        period: control period, s.
        step_fraction: sampled-data guard fraction (None: no guard).
        escape: escape local minima (else only detect and report them).
        **options: any other field of ``AvoidanceConfig``: the
            safety terms ``clearance_margin``, ``goal_fade_radius``,
            ``approach_speed_limit`` (None: off) and
            ``approach_release_time``; the joint-limit cost's
            ``joint_limit_w``/``joint_limit_k``, ``guard_floor``, the
            moving-obstacle ``obstacle_feedforward``,
            ``feedforward_lookahead`` and ``feedforward_damping``, and the
            escape parameters ``escape_gain``, ``escape_side_follow_rate``,
            ``escape_ramp_time``, ``escape_on_angle_deg``,
            ``escape_off_angle_deg``, ``stall_ratio``, ``escape_min_error``,
            ``escape_max_rise``, ``escape_max_attempts``,
            ``progress_window``, ``progress_fraction``,
            ``stall_persistence``.
        velocity_limits: joint-velocity limits (n,), the plant's by default.
    """

    __slots__ = ()

    saturates_itself = True
    compiled_kinematics = True
    # (EscapeMemory is a NamedTuple, replaced at each tick; hjb_reach's
    # ReachMemory and GoalMemory are NamedTuples.)
    memory_is_immutable = True
    # The law's name in the run summary.
    law_name = "hjb_avoid"

    def __init__(
        self,
        kinematics: ArmKinematics,
        Q,
        R,
        obstacles: Sequence,
        spheres: ArmSpheres,
        *,
        w: float = AvoidanceConfig.w,
        k: float = AvoidanceConfig.k,
        influence_distance: float = AvoidanceConfig.influence_distance,
        joint_limit_margin: float = AvoidanceConfig.joint_limit_margin,
        period: float = laws.DEFAULT_CONTROL_PERIOD,
        step_fraction: float | None = AvoidanceConfig.step_fraction,
        escape: bool = AvoidanceConfig.escape,
        velocity_limits=None,
        **options,
    ):
        super().__init__(
            kinematics,
            period=period,
            velocity_limits=velocity_limits,
            initial_memory=self._initial_memory(),
        )
        n = kinematics.num_positions
        self._Q = np.asarray(Q, dtype=float).reshape(6)
        self._R = np.asarray(R, dtype=float).reshape(n)
        self._obstacles = list(obstacles)
        # Packed once: the law's pair arrays need no per-tick repacking.
        self._obstacle_arrays = pack_obstacles(self._obstacles)
        self._spheres = spheres
        self._position_limits = kinematics.position_limits()
        self._config = AvoidanceConfig(
            w=w,
            k=k,
            influence_distance=influence_distance,
            joint_limit_margin=joint_limit_margin,
            step_fraction=step_fraction,
            escape=escape,
            **options,
        )
        self._memory_state_index = AbstractStateIndex(self.num_abstract_states() - 1)
        self.DeclareVectorOutputPort(
            "avoidance_status",
            BasicVector(len(AVOIDANCE_STATUS_FIELDS)),
            weak_method(self._calc_status),
            prerequisites_of_calc={
                self.abstract_state_ticket(self._memory_state_index)
            },
        )

    def _initial_memory(self):
        """The memory the first tick gets (a subclass with more memory
        overrides it, and ``escape_memory``)."""
        return EscapeMemory()

    @property
    def Q(self) -> np.ndarray:
        return self._Q.copy()

    @property
    def R(self) -> np.ndarray:
        return self._R.copy()

    @property
    def config(self) -> AvoidanceConfig:
        return self._config

    @property
    def obstacles(self) -> list:
        return list(self._obstacles)

    def escape_memory(self, context) -> EscapeMemory:
        """The local-minimum memory in this system's `context` (use
        ``GetMyContextFromRoot`` on a diagram context)."""
        memory = self.memory(context)
        return EscapeMemory() if memory is None else memory

    def status_text(self, context) -> str:
        """``hjb_avoid: ended <free|escaping|stalled>``, with the escapes
        and the first stall."""
        memory = self.escape_memory(context)
        names = {STATUS_FREE: "free", STATUS_ESCAPING: "escaping"}
        parts = [f"{self.law_name}: ended {names.get(memory.status, 'stalled')}"]
        if memory.escape_onsets:
            parts.append(
                f"{memory.escape_onsets} escape(s), the first at t = "
                f"{memory.first_escape_time:.2f} s"
            )
        if math.isfinite(memory.first_stall_time):
            parts.append(f"stalled first at t = {memory.first_stall_time:.2f} s")
        return "; ".join(parts)

    def _calc_status(self, context, output) -> None:
        memory = self.escape_memory(context)
        output.SetFromVector(
            [
                float(memory.status),
                memory.cost,
                memory.min_clearance,
                memory.opposition,
                memory.stall_ratio,
                float(memory.escape_onsets),
            ]
        )

    def compute(self, step: ControllerInput, memory) -> ControllerOutput:
        spheres = self._spheres.at(step.q, compiled=True)
        command = hjb_avoid_velocity(
            step.J,
            step.e,
            self._Q,
            self._R,
            q=step.q,
            spheres=spheres,
            obstacles=self._obstacle_arrays,
            position_limits=self._position_limits,
            config=self._config,
            period=self.period,
            t=step.t,
            memory=memory if isinstance(memory, EscapeMemory) else None,
        )
        # Saturate here (so the base class does not: saturates_itself) so
        # the HJB residual reports the feedback actually sent.
        velocity, scale = laws.saturate_velocity(
            command.velocity, self._velocity_limits
        )
        target = command.magnitude_squared
        sent = command.feedback * scale
        residual = (
            (float(sent @ (self._R * sent)) - target) / target if target > 0 else 0.0
        )
        return ControllerOutput(
            velocity=velocity,
            memory=command.memory,
            value=command.value,
            residual=residual,
            saturated=scale < 1.0,
        )


def make_hjb_avoid_controller(
    kinematics: ArmKinematics,
    obstacles: Sequence,
    spheres: ArmSpheres,
    *,
    gains: str = "default",
    Q=None,
    R=None,
    **options,
) -> HjbAvoidController:
    """Returns an ``HjbAvoidController`` from the gain preset's Q and R
    (``run_scenario(..., controller_factory=lambda context:
    make_hjb_avoid_controller(context.kinematics, context.obstacles,
    context.spheres, period=context.period))`` runs one no scenario entry
    describes).

    Args:
        kinematics: pose and Jacobian of the end effector.
        obstacles: the obstacles (see ``HjbAvoidController``).
        spheres: the arm's collision spheres.
        gains: gain preset for Q and R (``hjb_drake.control.gains``).
        Q, R: explicit diag(Q) (6,) and diag(R) (n,), overriding the preset.
        **options: the controller's keyword arguments.
    """
    Q_preset, R_preset = resolve_gains(gains, Q, R)
    return HjbAvoidController(
        kinematics, Q_preset, R_preset, obstacles, spheres, **options
    )
