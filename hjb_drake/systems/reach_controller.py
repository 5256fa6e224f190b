"""``hjb_reach`` as a discrete Drake system: ``hjb_avoid`` with a joint-space
goal from closed-form IK (see ``hjb_drake.control.reach``)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hjb_drake.control import laws
from hjb_drake.control.reach import (
    ReachMemory,
    choose_goal,
    fresh_escape,
    reach_velocity,
)
from hjb_drake.geometry.arm_spheres import ArmSpheres
from hjb_drake.model.analytic_ik import UrArmIk
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.systems.avoid_controller import HjbAvoidController
from hjb_drake.systems.velocity_controller import ControllerInput, ControllerOutput


class HjbReachController(HjbAvoidController):
    """HJB regulation and tracking that reaches every reachable pose.

    ``u = −R^{-1/2}Φ·sqrt(eᵀQe + e_qᵀQ_q e_q + C) + u_ff + J⁺Ẋ_r``: the
    ``hjb_avoid`` law with ½e_qᵀQ_q e_q added to its potential, e_q = q − q*
    and q* the closed-form IK solution of the target chosen by the
    supervisor (``hjb_drake.control.reach.choose_goal``), plus the target's
    feed-forward. Ports as ``HjbAvoidController``'s, except that
    ``desired_twist`` is used (the feed-forward).

    .. pydrake_system::

        name: HjbReachController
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

    Args:
        kinematics, Q, R, obstacles, spheres: as ``HjbAvoidController``'s.
        joint_weights: diag(Q_q) (n,), positive.
        pose_weight: β in [0, 1], the weight of ½eᵀQe in the potential
            beside the joint goal (``control.avoid.law.JointGoal``).
        ik: the arm's closed-form IK (read off `kinematics` by default;
            raises ValueError for an arm that is not UR-type).
        singular_value_threshold, max_damping: the feed-forward's damped
            pseudo-inverse (``laws.damped_pseudoinverse``).
        **options: ``HjbAvoidController``'s keyword arguments.
    """

    __slots__ = ()

    law_name = "hjb_reach"

    def __init__(
        self,
        kinematics: ArmKinematics,
        Q,
        R,
        obstacles: Sequence,
        spheres: ArmSpheres,
        *,
        joint_weights,
        pose_weight: float = 1.0,
        switch_branches: bool = True,
        switch_ramp_time: float = 0.5,
        proximity_floor: float = 1.0,
        proximity_distance: float = 0.2,
        ik: UrArmIk | None = None,
        singular_value_threshold: float = laws.DEFAULT_SINGULAR_VALUE_THRESHOLD,
        max_damping: float = laws.DEFAULT_MAX_DAMPING,
        **options,
    ):
        self._ik = UrArmIk.from_kinematics(kinematics) if ik is None else ik
        super().__init__(kinematics, Q, R, obstacles, spheres, **options)
        self._joint_weights = np.asarray(joint_weights, dtype=float).reshape(
            kinematics.num_positions
        )
        self._pose_weight = float(pose_weight)
        self._switch_branches = bool(switch_branches)
        self._switch_ramp_time = float(switch_ramp_time)
        self._proximity_floor = float(proximity_floor)
        self._proximity_distance = float(proximity_distance)
        self._singular_value_threshold = float(singular_value_threshold)
        self._max_damping = float(max_damping)

    def _goal_clearance(self, t: float):
        """The minimum clearance of the arm's spheres at a configuration to
        the obstacles at time t, m (for the goal's choice)."""

        def clearance(q) -> float:
            spheres = self._spheres.at(q, compiled=True)
            distances = self._obstacle_arrays.distances(spheres.centers, t)
            return float(np.min(distances.values - spheres.radii))

        return clearance

    def _initial_memory(self):
        return ReachMemory()

    @property
    def joint_weights(self) -> np.ndarray:
        return self._joint_weights.copy()

    @property
    def ik(self) -> UrArmIk:
        return self._ik

    def reach_memory(self, context) -> ReachMemory:
        """The law's memory in this system's `context`."""
        memory = self.memory(context)
        return memory if isinstance(memory, ReachMemory) else ReachMemory()

    def escape_memory(self, context):
        return self.reach_memory(context).escape

    def status_text(self, context) -> str:
        goal = self.reach_memory(context).goal
        text = super().status_text(context)
        if goal.target is None:
            return text
        if goal.q is None:
            return text + "; no joint solution of the target (task-space descent)"
        text += f"; joint goal on branch {goal.branch}"
        if goal.switches:
            text += f" (after {goal.switches} branch switch(es) at stalls)"
        return text

    def compute(self, step: ControllerInput, memory) -> ControllerOutput:
        memory = memory if isinstance(memory, ReachMemory) else ReachMemory()
        goal, escape = self.next_goal(step, memory, memory.stalled_at_static_obstacle())
        return self.command(step, memory, goal, escape)

    def next_goal(self, step: ControllerInput, memory: ReachMemory, stalled: bool):
        """The supervisor's goal memory after this tick and the escape
        memory the law starts from (afresh after a branch switch); a stall
        at a static obstacle (`stalled`) switches the branch when the config
        says so."""
        escape = memory.escape
        goal = choose_goal(
            self._ik,
            step.X_r,
            step.q,
            memory.goal,
            self._R,
            stalled=stalled and self._switch_branches,
            t=step.t,
            clearance=self._goal_clearance(step.t) if self._obstacles else None,
            clear_distance=self._config.influence_distance,
        )
        if goal.switches != memory.goal.switches:
            # A new goal: the stall logic starts afresh (its P history is
            # of the old potential); its counts are kept.
            escape = fresh_escape(escape)
        return goal, escape

    def command(
        self,
        step: ControllerInput,
        memory: ReachMemory,
        goal,
        escape,
        *,
        pull=None,
        joint_feedforward=None,
        config=None,
    ) -> ControllerOutput:
        """One tick of the law towards `goal` (or, given, the joint goal
        `pull` with the feed-forward `joint_feedforward`; with `config`, the
        law's parameters), its memory ``memory`` with the goal and escape
        memory replaced."""
        config = self._config if config is None else config
        law_goal = goal if pull is None else goal._replace(q=pull, origin=None)
        reach = reach_velocity(
            step.J,
            step.e,
            self._Q,
            self._R,
            q=step.q,
            spheres=self._spheres.at(step.q, compiled=True),
            obstacles=self._obstacle_arrays,
            joint_weights=self._joint_weights,
            goal=law_goal,
            pose_weight=self._pose_weight,
            switch_ramp_time=self._switch_ramp_time,
            proximity_floor=self._proximity_floor,
            proximity_distance=self._proximity_distance,
            braking_acceleration=(
                None
                if self.command_stage is None
                else float(np.min(self.command_stage.acceleration))
            ),
            position_limits=self._position_limits,
            config=config,
            period=self.period,
            t=step.t,
            escape=escape,
            twist=step.twist,
            singular_value_threshold=self._singular_value_threshold,
            max_damping=self._max_damping,
            joint_feedforward=joint_feedforward,
        )
        command = reach.avoid
        velocity, scale, sent = reach.velocity(self._velocity_limits)
        target = command.magnitude_squared
        residual = (
            (float(sent @ (self._R * sent)) - target) / target if target > 0 else 0.0
        )
        return ControllerOutput(
            velocity=velocity,
            memory=memory._replace(
                escape=command.memory,
                goal=goal,
                moving_nearby=bool(command.moving_cost_gradient.any()),
            ),
            value=command.value,
            residual=residual,
            saturated=scale < 1.0,
        )
