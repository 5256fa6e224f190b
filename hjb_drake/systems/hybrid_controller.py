"""``hjb_reach`` with a global planner when it is stuck: the hybrid reach
controller (see ``hjb_drake.control.hybrid``)."""

from __future__ import annotations

import dataclasses

import numpy as np

from hjb_drake.control.hybrid import (
    GlobalPlannerConfig,
    PlanMemory,
    ValidityCheck,
    goal_and_feedforward,
    path_blocked,
    plan_to,
)
from hjb_drake.control.reach import ReachMemory, fresh_escape
from hjb_drake.systems.reach_controller import HjbReachController
from hjb_drake.systems.velocity_controller import ControllerInput, ControllerOutput


class HybridReachController(HjbReachController):
    """``hjb_reach`` every tick; a joint-space planner when it stalls.

    The supervisor (per tick, in this order):
        1. While a planned path leads the law and obstacles move, every
           ``recheck_period`` s the rest of the path (``recheck_horizon`` s
           of it) is checked against the obstacles where they are now; a
           blocked path is replanned.
        2. A stall at a static obstacle (``ReachMemory.stalled_at_static_
           obstacle``) with no path leading: the planner is called from the
           arm's configuration to the law's joint goal, against the
           obstacles at the time the plan takes effect. Found: the path
           starts ``latency`` s after the call (the law keeps commanding
           towards its goal meanwhile) and no branch is switched. Not
           found: ``hjb_reach``'s branch switch, the law alone.
        3. The law's joint goal is the path's q*(t) with its feed-forward
           q̇*(t) while the path leads, then the IK goal (the path's end).
    While the path leads, the law's stall logic is off; an arm that lags
    the path's goal by more than ``lag_limit`` for ``stall_grace`` s is
    replanned. At most ``max_calls``
    calls an episode. Until the first call, every tick is ``hjb_reach``'s
    to the last bit.

    Ports: ``HjbReachController``'s; ``avoidance_status`` ends with the
    planner's calls (``PlanMemory.summary``).

    Args:
        planner: the ``GlobalPlannerConfig``.
        self_pairs: the arm's sphere pairs of non-adjacent links
            (``ArmSpheres.self_pairs``), for the planner's check; None: not
            checked.
        *args, **options: ``HjbReachController``'s.
    """

    __slots__ = ()

    law_name = "hjb_reach"

    def __init__(self, *args, planner: GlobalPlannerConfig, self_pairs=None, **options):
        super().__init__(*args, **options)
        self._planner = planner
        self._self_pairs = self_pairs
        # The spheres a joint moves (not the base's, nor those on the
        # shoulder's axis): the ones kept above the floor.
        q_ref = np.array([0.3, -1.2, 1.4, -1.0, 1.2, 0.2])
        jacobians = self._spheres.at(q_ref, compiled=True).jacobians
        self._movable = np.linalg.norm(jacobians, axis=(1, 2)) > 0.05
        influence = planner.path_influence_distance
        self._path_config = (
            self._config
            if influence is None
            else dataclasses.replace(
                self._config,
                influence_distance=max(influence, 1.5 * self._config.clearance_margin),
            )
        )

    @property
    def planner(self) -> GlobalPlannerConfig:
        return self._planner

    def plan_memory(self, context) -> PlanMemory:
        plan = self.reach_memory(context).plan
        return plan if isinstance(plan, PlanMemory) else PlanMemory()

    def status_text(self, context) -> str:
        return super().status_text(context) + "; " + self.plan_memory(context).summary()

    def _acceleration(self) -> float:
        acceleration = self._planner.acceleration
        if self.command_stage is not None:
            acceleration = min(
                acceleration, float(np.min(self.command_stage.acceleration))
            )
        return acceleration

    def validity(self, q_start, t: float, q_goal=None) -> ValidityCheck:
        """The planner's check for a path from `q_start` (to `q_goal`),
        obstacles at t."""
        lower, upper = self._position_limits
        config = self._planner
        return ValidityCheck(
            self._spheres,
            self._obstacle_arrays,
            lower,
            upper,
            t=t,
            margin=config.clearance_margin,
            q_start=q_start,
            q_goal=q_goal,
            self_pairs=None if config.self_margin is None else self._self_pairs,
            self_margin=config.self_margin or 0.0,
            floor=None
            if config.floor_height is None
            else (self._movable, config.floor_height),
        )

    def _goal_candidates(self, step: ControllerInput, goal, t: float):
        """The joint goals a plan may end at, with their checks: the
        target's IK solutions that the check allows, those not in contact
        with an obstacle or the arm itself first, each group nearest the
        arm (weighted by R; a far branch makes a long path)."""
        found = [(goal.q, goal.branch)] + [
            (c.q, c.branch)
            for c in self._ik.candidates(step.X_r, step.q)
            if not np.allclose(c.q, goal.q)
        ]
        ranked = []
        for order, (q_goal, branch) in enumerate(found):
            check = self.validity(step.q, t, q_goal)
            if not check(q_goal):
                continue
            contact = (
                check.clearance(q_goal) < 0.0 or check.self_clearance(q_goal) < 0.0
            )
            distance = float(self._R @ (q_goal - step.q) ** 2)
            ranked.append(((contact, distance, order), q_goal, branch, check))
        ranked.sort(key=lambda item: item[0])
        return [item[1:] for item in ranked]

    def _plan(self, step: ControllerInput, goal, plan: PlanMemory, reason: str):
        """Calls the planner to the first joint goal the check allows
        (``_goal_candidates``); returns the plan memory and the goal memory
        (its goal moved to the plan's end when that is another solution)."""
        config = self._planner
        t_effect = step.t + config.latency
        lower, upper = self._position_limits
        candidates = self._goal_candidates(step, goal, t_effect)
        if candidates:
            q_goal, branch, check = candidates[0]
        else:
            q_goal, branch = goal.q, goal.branch
            check = self.validity(step.q, t_effect, q_goal)
        result = plan_to(
            step.q,
            q_goal,
            check,
            lower,
            upper,
            config=config,
            velocity_limits=self._velocity_limits,
            acceleration=self._acceleration(),
            period=self.period,
            t=step.t,
            reason=reason,
        )
        calls = plan.calls + (result.call,)
        if result.path is None:
            return plan._replace(calls=calls, path=None), goal
        if q_goal is not goal.q:
            goal = goal._replace(q=q_goal, branch=branch, origin=None)
        return PlanMemory(calls, result.path, t_effect, step.t), goal

    def compute(self, step: ControllerInput, memory) -> ControllerOutput:
        memory = memory if isinstance(memory, ReachMemory) else ReachMemory()
        plan = memory.plan if isinstance(memory.plan, PlanMemory) else PlanMemory()
        config = self._planner
        t = step.t
        stalled = memory.stalled_at_static_obstacle()
        reason = None
        if plan.following(t):
            if (
                self._obstacle_arrays.any_moving
                and config.recheck_period > 0.0
                and t - plan.checked_at >= config.recheck_period
                and plan.active(t)
            ):
                plan = plan._replace(checked_at=t)
                if path_blocked(
                    plan, t, self.validity(step.q, t), config.recheck_horizon
                ):
                    reason = "invalidated"
            if plan.active(t):
                q_path = plan.path.sample(t - plan.start_time)
                lag = float(np.sqrt(np.sum((step.q - q_path) ** 2)))
                if lag <= config.lag_limit:
                    plan = plan._replace(lagging_since=np.inf)
                elif not np.isfinite(plan.lagging_since):
                    plan = plan._replace(lagging_since=t)
                elif reason is None and t - plan.lagging_since >= config.stall_grace:
                    reason = "lag"
            stalled = False  # a path leads: no branch switch
        elif stalled:
            reason = "stall"
        escape_reset = False
        if (
            reason is not None
            and len(plan.calls) < config.max_calls
            and memory.goal.q is not None
        ):
            was_leading = plan.active(t)
            plan, planned_goal = self._plan(step, memory.goal, plan, reason)
            memory = memory._replace(goal=planned_goal)
            if plan.path is not None:
                stalled = False
                escape_reset = True
            elif was_leading:
                escape_reset = True  # the law alone again, afresh
        goal, escape = self.next_goal(step, memory, stalled)
        leading = goal_and_feedforward(plan, t, self.period)
        previously = goal_and_feedforward(plan, t - self.period, self.period)
        if leading is not None:
            escape = fresh_escape(escape)  # no stall logic along a path
        if escape_reset or (leading is None) != (previously is None):
            # The law's potential changes (a path starts or ends): the stall
            # logic starts afresh.
            escape = fresh_escape(escape)
        # Once a path was found, the law's obstacle cost reaches only as far
        # as the planner's (path_influence_distance).
        law = self._path_config if plan.found() else None
        if leading is None:
            output = self.command(step, memory, goal, escape, config=law)
        else:
            output = self.command(
                step,
                memory,
                goal,
                escape,
                pull=leading[0],
                joint_feedforward=leading[1],
                config=law,
            )
        if not plan.calls:
            return output
        return output._replace(memory=output.memory._replace(plan=plan))
