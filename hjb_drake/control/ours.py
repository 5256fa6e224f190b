"""Our controllers, registered as anyone's are (`hjb_drake.controllers`):
the closed-form HJB laws, then the paper's baselines and Drake's
differential IK. The registry imports this module on its first use; the
factories import their systems on first call (the planners pull in OMPL).

The first registered, ``hjb_reach``, is the default law and what an
untagged ``controller`` entry is.
"""

from __future__ import annotations

import functools
import importlib

import numpy as np

from hjb_drake import __version__
from hjb_drake.control.baselines import BASELINE_CONFIGS
from hjb_drake.control.configs import (
    AvoidLawConfig,
    HjbAvoidConfig,
    HjbConfig,
    HjbReachConfig,
    validate_any_controller,
)
from hjb_drake.control.gains import resolve_gains
from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.control.registry import (
    ControllerContext,
    ControllerSpec,
    Handles,
    register_controller,
)


def make_hjb_controller(
    config: HjbConfig,
    kinematics,
    period: float = DEFAULT_CONTROL_PERIOD,
):
    """The paper's law (eq. 16/17) with its guards."""
    from hjb_drake.systems.controller import HjbController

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


def _make_hjb(config: HjbConfig, context: ControllerContext):
    return make_hjb_controller(config, context.kinematics, context.period)


def _make_hjb_avoid(config: HjbAvoidConfig, context: ControllerContext):
    """The obstacle-aware closed-form law (``!HjbAvoidConfig``)."""
    from hjb_drake.geometry.obstacles import law_obstacle
    from hjb_drake.systems.avoid_controller import HjbAvoidController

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


def _make_hjb_reach(config: HjbReachConfig, context: ControllerContext):
    """``hjb_avoid`` with the closed-form IK joint goal (``!HjbReachConfig``)."""
    from hjb_drake.geometry.obstacles import law_obstacle
    from hjb_drake.systems.hybrid_controller import HybridReachController
    from hjb_drake.systems.reach_controller import HjbReachController

    Q, R = resolve_gains(config.gains, config.q_diag, config.r_diag)
    joint_weights = (
        np.asarray(config.joint_q_diag, dtype=float)
        if config.joint_q_diag is not None
        else np.full(context.kinematics.num_positions, config.joint_weight)
    )
    # With a planner, the hybrid: the same law, and a global planner when
    # it stalls (hjb_drake.control.hybrid).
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


def _make_baseline(module_name: str, config, context: ControllerContext):
    """A baseline's controller, by its module's ``make_controller`` (a
    module-level function: a spec pickles, for worker processes)."""
    module = importlib.import_module(f"hjb_drake.control.baselines.{module_name}")
    return module.make_controller(
        config,
        context.kinematics,
        list(context.obstacles),
        context.spheres,
        period=context.period,
    )


# The baselines that handle static spheres only: a scenario with another
# obstacle is refused (their obstacle terms are sphere-to-sphere).
_STATIC_SPHERES = Handles(
    obstacle_kinds=frozenset({"SphereObstacle"}),
    moving_obstacles=False,
    refuses_unhandled_obstacles=True,
)
# Drake's DiffIK without collision rows: it runs anywhere and ignores
# obstacles.
_NO_OBSTACLES = Handles(obstacle_kinds=frozenset(), moving_obstacles=False)
# The HJB laws and Drake's DiffIK with collision rows: any obstacle.
_ALL = Handles()
_ORIGIN = f"hjb-drake {__version__} (built in)"


def _ours(name, config_type, factory, display_name="", handles=_ALL):
    return register_controller(
        ControllerSpec(
            name,
            config_type,
            factory,
            display_name,
            handles,
            validate_any_controller,
            origin=_ORIGIN,
        )
    )


_ours("hjb_reach", HjbReachConfig, _make_hjb_reach)
_ours("hjb", HjbConfig, _make_hjb, "hjb, the paper's law")
_ours("hjb_avoid", HjbAvoidConfig, _make_hjb_avoid)
# What each baseline handles (Drake's two take any obstacle; the
# collision-free one ignores them).
_BASELINE_HANDLES = {
    "drake_diffik": _NO_OBSTACLES,
    "drake_diffik_collision": _ALL,
}
for _name, _config_type in BASELINE_CONFIGS.items():
    _ours(
        _name,
        _config_type,
        functools.partial(_make_baseline, _name),
        handles=_BASELINE_HANDLES.get(_name, _STATIC_SPHERES),
    )
