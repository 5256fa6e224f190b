"""The controller configs a scenario names, and their validation: the HJB
laws' configs here, the baselines' in `hjb_drake.control.baselines.configs`.
Each config's type is its tag in a scenario file (``controller:
!HjbAvoidConfig {...}``; untagged: `HjbReachConfig`, the first registered
in `hjb_drake.control.ours`); the control period is the scenario's own
(``control_period``), not a controller's.

(No ``from __future__ import annotations``: pydrake.common.yaml reads the
dataclass field types at run time.)"""

from dataclasses import dataclass
from typing import ClassVar

from hjb_drake.control.baselines.validation import validate_baseline
from hjb_drake.control.gains import GAIN_PRESETS
from hjb_drake.control.hybrid import GlobalPlannerConfig, validate_planner
from hjb_drake.loading import ScenarioError, check_range, check_vector

# Fields the HJB config had before 0.2, and where they went (the loader says
# so when a file still names them).
_MOVED_HJB_FIELDS = {
    "law": "the law is the config's tag: !HjbConfig (the paper's, the "
    "default) or !HjbAvoidConfig",
    "period": "the control period is the scenario's control_period",
}


# No config type of a scenario's controller union is a subclass of
# another: pydrake's YAML loader keeps a default that is an instance of the
# tagged type (so a default HjbReachConfig would stay one under
# ``!HjbConfig`` if it were a subclass). The laws share their fields through
# bases that are no scenario type themselves.


@dataclass
class HjbLawConfig:
    """The fields every closed-form HJB law has (the base of HjbConfig,
    HjbAvoidConfig and HjbReachConfig; not a scenario tag itself)."""

    moved_fields: ClassVar[dict] = _MOVED_HJB_FIELDS

    # Named gain preset (see hjb_drake.control.gains.GAIN_PRESETS): "default",
    # "paper" or "paper_obstacle".
    gains: str = "default"
    # Explicit diag(Q) (6) and diag(R) (6); each overrides the preset's.
    # Range: each of q_diag in (0, 1e7], of r_diag in [1e-3, 1e3].
    q_diag: list[float] | None = None
    r_diag: list[float] | None = None
    # Speed scale: Q is multiplied by gain², so the feedback speed
    # sqrt(eᵀQe/R) by gain (the benchmark's calibration sets it). Range:
    # (0, 1000] (every controller's gain).
    gain: float = 1.0
    # Sampled-data guard: the feedback is scaled so that one control period
    # removes at most this fraction of any error mode (see
    # hjb_drake.control.laws.sampled_data_scale); 0 turns it off (the paper's
    # law as written, which chatters at 125 Hz with large gains or near
    # singularities). Range: [0, 1].
    step_fraction: float = 0.9
    # Below this ‖Jᵀe‖ the feedback term is zero (no 0/0). Range:
    # [1e-15, 1].
    feedback_threshold: float = 1e-9
    # Damped pseudo-inverse of the tracking feed-forward. Range: each in
    # [1e-6, 1].
    singular_value_threshold: float = 0.05
    max_damping: float = 0.05


@dataclass
class HjbConfig(HjbLawConfig):
    """The paper's closed-form law (eq. 16/17: C_o changes only the speed),
    with the guards the paper leaves out."""


@dataclass
class AvoidLawConfig(HjbLawConfig):
    """The fields of the obstacle-aware laws (the base of HjbAvoidConfig
    and HjbReachConfig; not a scenario tag itself). They use
    collision_cost.w and .k on the clearance of every arm sphere."""

    # Clearance beyond which the collision cost is exactly zero, m. Range:
    # [1e-3, 1].
    influence_distance: float = 0.1
    # Distance to a joint limit where its cost starts, rad. Range:
    # [1e-3, 3.1].
    joint_limit_margin: float = 0.2
    # Escape local minima tangentially (else stall and say so).
    escape: bool = True
    # Safety margin, m: the cost treats every obstacle as inflated by it (0:
    # the bare geometry). Range: [0, influence_distance).
    clearance_margin: float = 0.01
    # Goal fade, m: the cost of static obstacles and joint limits fades out
    # within about this position error of the goal, so the arm rests at a
    # goal inside an obstacle's influence zone (0: off, the arm stops short
    # of such a goal). Range: [0, 1].
    goal_fade_radius: float = 0.03
    # Approach-speed limit, m/s: no part of the arm closes on an obstacle
    # faster than this times (clearance - margin)/influence_distance (0: off).
    # Range: [0, 10].
    approach_speed_limit: float = 1.0


@dataclass
class HjbAvoidConfig(AvoidLawConfig):
    """``hjb_avoid``: the same closed-form magnitude, the direction from the
    gradient of ½eᵀQe + a whole-arm collision cost + a joint-limit cost, with
    local-minimum escape (see hjb_drake.control.avoid)."""


@dataclass
class HjbReachConfig(AvoidLawConfig):
    """``hjb_reach``: ``hjb_avoid`` with a joint-space goal from closed-form
    IK added to its potential (P = ½eᵀQe + ½e_qᵀQ_q e_q + C, e_q = q − q*),
    and the target's feed-forward for moving targets (see
    hjb_drake.control.reach). It reaches poses the paper's law and
    hjb_avoid crawl towards or stall short of (near-singular directions,
    kinematic local minima). Needs a UR-type arm."""

    # diag(Q_q) (6), the joint goal's weights; None: joint_weight on every
    # joint. Scaled by gain², as Q is. Range: each in (0, 1e7].
    joint_q_diag: list[float] | None = None
    # The weight of every joint when joint_q_diag is null. Range: (0, 1e7].
    joint_weight: float = 10.0
    # (hjb_avoid's, with other defaults: a stall switches the goal's branch
    # instead of escaping tangentially; the arm moves faster in free space,
    # so the approach budget at the zone's edge is higher, m/s; [0, 10].)
    escape: bool = False
    approach_speed_limit: float = 2.0
    # β in [0, 1]: the weight of ½eᵀQe in the potential beside the joint
    # goal (1: both steer; 0: the joint goal steers, eᵀQe sets the speed).
    # Range: [0, 1].
    pose_weight: float = 0.0
    # On a stall at an obstacle, give up the goal's IK branch and take the
    # nearest solution on another; the goal moves there over
    # switch_ramp_time, s (a smoothstep: no jump in the command).
    switch_branches: bool = True
    # The goal's ramp to another branch, s. Range: [0, 10].
    switch_ramp_time: float = 0.5
    # Proximity slow-down: within proximity_distance (m) of an obstacle the
    # feedback is slowed smoothly, to proximity_floor at the inflated
    # surface (1: off). Range: the distance [1e-3, 1] m, the floor (0, 1].
    proximity_distance: float = 0.2
    proximity_floor: float = 0.3
    # The hybrid: a global joint-space planner the supervisor calls when the
    # law stalls at an obstacle, its path fed to the law as a moving joint
    # goal (hjb_drake.control.hybrid; ``planner: {}`` for its defaults).
    # None: the law alone.
    planner: GlobalPlannerConfig | None = None


# Every controller's speed scale: at most 1000 times its default speed, the
# range the benchmark's calibration searches (the gains grow as gain or
# gain²; the sampled loop and the arm's limits bind long before). With
# q_diag (and joint_q_diag) at most 1e7, Q gain² stays below 1e13, and
# sqrt(eᵀQe/R) with R >= 1e-3 far from overflow.
MAX_GAIN = 1000.0
MAX_Q = 1e7
MIN_R, MAX_R = 1e-3, 1e3


def validate_hjb(controller: HjbLawConfig) -> None:
    """Raises ScenarioError naming the first invalid field of an HJB
    controller entry (either law)."""
    if controller.gains not in GAIN_PRESETS:
        raise ScenarioError(
            f"controller.gains: unknown preset {controller.gains!r} "
            f"(known: {', '.join(GAIN_PRESETS)})"
        )
    if controller.q_diag is not None:
        check_vector(
            controller.q_diag, 6, "controller.q_diag", lo=0.0, hi=MAX_Q, lo_open=True
        )
    if controller.r_diag is not None:
        check_vector(controller.r_diag, 6, "controller.r_diag", lo=MIN_R, hi=MAX_R)
    check_range(controller.step_fraction, 0.0, 1.0, "controller.step_fraction")
    check_range(
        controller.feedback_threshold, 1e-15, 1.0, "controller.feedback_threshold"
    )
    check_range(
        controller.singular_value_threshold,
        1e-6,
        1.0,
        "controller.singular_value_threshold",
    )
    check_range(controller.max_damping, 1e-6, 1.0, "controller.max_damping")
    if isinstance(controller, AvoidLawConfig):
        _validate_avoid(controller)
    if isinstance(controller, HjbReachConfig):
        check_range(
            controller.joint_weight, 0.0, MAX_Q, "controller.joint_weight", lo_open=True
        )
        check_range(
            controller.switch_ramp_time,
            0.0,
            10.0,
            "controller.switch_ramp_time",
            unit="s",
        )
        check_range(
            controller.proximity_distance,
            1e-3,
            1.0,
            "controller.proximity_distance",
            unit="m",
        )
        check_range(
            controller.proximity_floor,
            0.0,
            1.0,
            "controller.proximity_floor",
            lo_open=True,
        )
        check_range(controller.pose_weight, 0.0, 1.0, "controller.pose_weight")
        if controller.joint_q_diag is not None:
            check_vector(
                controller.joint_q_diag,
                6,
                "controller.joint_q_diag",
                lo=0.0,
                hi=MAX_Q,
                lo_open=True,
            )
        validate_planner(controller.planner, "controller.planner")


def _validate_avoid(controller: AvoidLawConfig) -> None:
    check_range(
        controller.influence_distance,
        1e-3,
        1.0,
        "controller.influence_distance",
        unit="m",
    )
    check_range(
        controller.joint_limit_margin,
        1e-3,
        3.1,
        "controller.joint_limit_margin",
        unit="rad",
    )
    check_range(
        controller.goal_fade_radius, 0.0, 1.0, "controller.goal_fade_radius", unit="m"
    )
    check_range(
        controller.approach_speed_limit,
        0.0,
        10.0,
        "controller.approach_speed_limit",
        unit="m/s",
    )
    check_range(
        controller.clearance_margin,
        0.0,
        controller.influence_distance,
        "controller.clearance_margin",
        hi_open=True,
        unit="m (less than controller.influence_distance)",
    )


def validate_any_controller(controller) -> None:
    """Raises ScenarioError naming the first invalid field of one of this
    package's controller entries (the HJB configs' own fields, or a
    baseline's; the gain, which every controller has, is checked by
    `hjb_drake.control.registry.validate_controller`)."""
    if isinstance(controller, HjbLawConfig):
        validate_hjb(controller)
    else:
        validate_baseline(controller)
