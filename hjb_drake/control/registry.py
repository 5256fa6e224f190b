"""One way to build any controller: its config's type names its factory.

``make_controller(config, context)`` returns the joint-velocity controller
system a scenario's ``controller`` entry describes: the paper's HJB law,
``hjb_avoid`` or any baseline, each with the same ports. Every application
(episodes, the benchmark, the warehouse) builds its controller here.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from hjb_drake.control.baselines import BASELINE_CONFIGS
from hjb_drake.control.configs import (
    AvoidLawConfig,
    HjbAvoidConfig,
    HjbConfig,
    HjbReachConfig,
)
from hjb_drake.control.gains import resolve_gains
from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.geometry.arm_spheres import ArmSpheres
from hjb_drake.geometry.obstacles import law_obstacle
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.sim.configs import CollisionCostConfig
from hjb_drake.systems.avoid_controller import HjbAvoidController
from hjb_drake.systems.controller import HjbController
from hjb_drake.systems.hybrid_controller import HybridReachController
from hjb_drake.systems.reach_controller import HjbReachController
from hjb_drake.systems.velocity_controller import JointVelocityController


@dataclass(frozen=True)
class ControllerContext:
    """What a controller is built against besides its config."""

    # The end effector's pose and Jacobian.
    kinematics: ArmKinematics
    # The scenario's obstacles (sim.configs obstacle entries).
    obstacles: Sequence
    # The paper's collision-cost weights (hjb_avoid uses them on the
    # clearance of every arm sphere).
    collision_cost: CollisionCostConfig
    # Builds the arm's collision-sphere cover (for the controllers that use
    # it; built on first use).
    make_spheres: Callable[[], ArmSpheres]
    # The control period, s (the scenario's control_period).
    period: float = DEFAULT_CONTROL_PERIOD

    @functools.cached_property
    def spheres(self) -> ArmSpheres:
        return self.make_spheres()


def make_hjb_controller(
    config: HjbConfig,
    kinematics: ArmKinematics,
    period: float = DEFAULT_CONTROL_PERIOD,
) -> HjbController:
    """The paper's law (eq. 16/17) with its guards."""
    Q, R = resolve_gains(config.gains, config.q_diag, config.r_diag)
    return HjbController(
        kinematics,
        Q * config.gain**2,
        R,
        period=period,
        feedback_threshold=config.feedback_threshold,
        singular_value_threshold=config.singular_value_threshold,
        max_damping=config.max_damping,
        step_fraction=config.step_fraction or None,
    )


def make_hjb_avoid_controller(
    config: HjbAvoidConfig, context: ControllerContext
) -> HjbAvoidController:
    """The obstacle-aware closed-form law (``!HjbAvoidConfig``)."""
    Q, R = resolve_gains(config.gains, config.q_diag, config.r_diag)
    return HjbAvoidController(
        context.kinematics,
        Q * config.gain**2,
        R,
        [law_obstacle(o) for o in context.obstacles],
        context.spheres,
        **_avoid_law_options(config, context),
    )


def _avoid_law_options(config: AvoidLawConfig, context: ControllerContext) -> dict:
    """The keyword arguments both obstacle-aware controllers take from their
    config's shared fields and the context."""
    return {
        "w": context.collision_cost.w,
        "k": context.collision_cost.k,
        "influence_distance": config.influence_distance,
        "joint_limit_margin": config.joint_limit_margin,
        "period": context.period,
        "step_fraction": config.step_fraction or None,
        "escape": config.escape,
        "clearance_margin": config.clearance_margin,
        "goal_fade_radius": config.goal_fade_radius,
        "approach_speed_limit": config.approach_speed_limit or None,
    }


def make_hjb_reach_controller(
    config: HjbReachConfig, context: ControllerContext
) -> HjbReachController:
    """``hjb_avoid`` with the closed-form IK joint goal (``!HjbReachConfig``)."""
    Q, R = resolve_gains(config.gains, config.q_diag, config.r_diag)
    joint_weights = (
        np.asarray(config.joint_q_diag, dtype=float)
        if config.joint_q_diag is not None
        else np.full(context.kinematics.num_positions, config.joint_weight)
    )
    if config.planner is not None:
        reach_type = functools.partial(
            HybridReachController,
            planner=config.planner,
            self_pairs=context.spheres.self_pairs(),
        )
    else:
        reach_type = HjbReachController
    return reach_type(
        context.kinematics,
        Q * config.gain**2,
        R,
        [law_obstacle(o) for o in context.obstacles],
        context.spheres,
        joint_weights=joint_weights * config.gain**2,
        pose_weight=config.pose_weight,
        switch_branches=config.switch_branches,
        switch_ramp_time=config.switch_ramp_time,
        proximity_distance=config.proximity_distance,
        proximity_floor=config.proximity_floor,
        singular_value_threshold=config.singular_value_threshold,
        max_damping=config.max_damping,
        **_avoid_law_options(config, context),
    )


def _make_hjb(config: HjbConfig, context: ControllerContext):
    return make_hjb_controller(config, context.kinematics, context.period)


def _baseline_factory(name: str):
    """The factory of baseline `name` (its module is imported on first use:
    the planners pull in OMPL)."""

    def make(config, context: ControllerContext):
        module = importlib.import_module(f"hjb_drake.control.baselines.{name}")
        return module.make_controller(
            config,
            context.kinematics,
            list(context.obstacles),
            context.spheres,
            period=context.period,
        )

    return make


# Config type -> factory(config, context).
FACTORIES: dict[type, Callable] = {
    HjbConfig: _make_hjb,
    HjbAvoidConfig: make_hjb_avoid_controller,
    HjbReachConfig: make_hjb_reach_controller,
    **{
        config_type: _baseline_factory(name)
        for name, config_type in BASELINE_CONFIGS.items()
    },
}


def make_controller(config, context: ControllerContext) -> JointVelocityController:
    """The controller system `config` describes."""
    try:
        factory = FACTORIES[type(config)]
    except KeyError:
        known = ", ".join(t.__name__ for t in FACTORIES)
        raise TypeError(
            f"no controller for a {type(config).__name__} (known: {known})"
        ) from None
    return factory(config, context)
