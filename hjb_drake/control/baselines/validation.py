"""The ranges of the baselines' scenario fields.

``validate_baseline`` refuses a baseline's ``controller`` entry with a
ScenarioError naming the first field out of its range, before anything is
built: a value the algorithm cannot run with (OMPL's edge resolution, a STOMP
of two waypoints, a negative seed) would otherwise surface as a traceback
from deep inside the controller, and a meaningless one (a negative planning
time, a safety distance beyond the influence distance) would run silently.
Every field of every baseline config has a rule here (a test checks it), so a
field added without one is noticed.
"""

import functools

import numpy as np
from pydrake.multibody.tree import BodyIndex, FrameIndex

from hjb_drake.control.baselines.configs import (
    AdpConfig,
    DrakeDiffIkCollisionConfig,
    DrakeDiffIkConfig,
    RnnConfig,
    RrtKdlConfig,
    StompConfig,
    SvfClikConfig,
)
from hjb_drake.loading import (
    ScenarioError,
    check_count,
    check_nonnegative,
    check_positive,
    check_vector,
)


def _path(name: str) -> str:
    return f"controller.{name}"


def _positive(config, name: str) -> None:
    check_positive(getattr(config, name), _path(name))


def _nonnegative(config, name: str) -> None:
    check_nonnegative(getattr(config, name), _path(name))


def _fraction(config, name: str) -> None:
    """In (0, 1]."""
    value = getattr(config, name)
    check_positive(value, _path(name))
    if value > 1.0:
        raise ScenarioError(f"{_path(name)}: must be in (0, 1], got {value!r}")


def _count(config, name: str, minimum: int) -> None:
    check_count(getattr(config, name), _path(name), minimum)


def _per_joint(config, name: str, *, allow_empty: bool, nonnegative: bool) -> None:
    """One value per joint (6) or one for all; empty where allowed."""
    value = getattr(config, name)
    size = len(value) if isinstance(value, (list, tuple, np.ndarray)) else -1
    if size == 0 and allow_empty:
        return
    if size not in (1, 6):
        raise ScenarioError(
            f"{_path(name)}: expected 1 or 6 numbers"
            + (" (or none)" if allow_empty else "")
            + f", got {value!r}"
        )
    check = check_nonnegative if nonnegative else check_positive
    for i, element in enumerate(value):
        check(element, f"{_path(name)}[{i}]")


def _less(config, smaller: str, larger: str) -> None:
    if not getattr(config, smaller) < getattr(config, larger):
        raise ScenarioError(
            f"{_path(smaller)}: must be less than {_path(larger)} "
            f"({getattr(config, larger)!r}), got {getattr(config, smaller)!r}"
        )


def _flag(config, name: str) -> None:
    # (A YAML file's flags are typed on loading; one set from Python is not.)
    value = getattr(config, name)
    if not isinstance(value, bool):
        raise ScenarioError(f"{_path(name)}: must be true or false, got {value!r}")


def _one_of(config, name: str, choices: tuple[str, ...]) -> None:
    value = getattr(config, name)
    if value not in choices:
        raise ScenarioError(
            f"{_path(name)}: must be one of {list(choices)}, got {value!r}"
        )


@functools.cache
def _arm_frames() -> tuple[frozenset[str], tuple[str, ...]]:
    """Every frame of the arm model the controllers look their end effector
    up in, and its links' names (built once: a few ms)."""
    from hjb_drake.model.arm import make_kinematics_plant

    plant = make_kinematics_plant()
    frames = frozenset(
        plant.get_frame(FrameIndex(i)).name() for i in range(plant.num_frames())
    )
    links = tuple(
        plant.get_body(BodyIndex(i)).name() for i in range(plant.num_bodies())
    )
    return frames, links


def _arm_frame(config, name: str) -> None:
    value = getattr(config, name)
    frames, links = _arm_frames()
    if value not in frames:
        raise ScenarioError(
            f"{_path(name)}: no frame {value!r} in the arm model "
            f"(its links: {', '.join(links)})"
        )


def _planned_motion(config) -> None:
    """The fields RRT+KDL and STOMP share (the timed path, its feedback,
    the goal IK)."""
    _count(config, "seed", 0)
    _fraction(config, "velocity_fraction")
    for name in ("acceleration", "feedback_gain", "tracking_gain", "path_step"):
        _positive(config, name)
    _count(config, "ik_attempts", 0)
    _nonnegative(config, "ik_perturbation")
    _nonnegative(config, "replan_tolerance")


def _rrt_kdl(config: RrtKdlConfig) -> None:
    _planned_motion(config)
    for name in ("clearance_margin", "endpoint_relaxation_slope", "sampling_margin"):
        _nonnegative(config, name)
    # (At most a radian: edges are checked every few millimetres of motion.)
    _fraction(config, "edge_resolution")
    _positive(config, "planning_time")
    _count(config, "planning_checks", 0)
    _nonnegative(config, "planner_range")


def _stomp(config: StompConfig) -> None:
    _planned_motion(config)
    _count(config, "num_waypoints", 3)
    _count(config, "num_rollouts", 1)
    _count(config, "max_iterations", 0)
    _count(config, "min_iterations", 0)
    _count(config, "patience", 1)
    _nonnegative(config, "relative_tolerance")
    _per_joint(config, "noise_std", allow_empty=False, nonnegative=True)
    _positive(config, "h")
    for name in ("obstacle_margin", "obstacle_weight", "smoothness_weight"):
        _nonnegative(config, name)
    _count(config, "upsampling", 1)


def _adp(config: AdpConfig) -> None:
    check_vector(config.q_diag, 6, _path("q_diag"), positive=True)
    check_vector(config.r_diag, 6, _path("r_diag"), positive=True)
    for name in (
        "initial_p",
        "substep_fraction",
        "obstacle_k",
        "singular_value_threshold",
        "max_damping",
    ):
        _positive(config, name)
    _nonnegative(config, "learning_rate")
    _nonnegative(config, "obstacle_initial_weight")
    _count(config, "max_substeps", 1)


def _diffik_gains(config) -> None:
    _positive(config, "position_gain")
    _positive(config, "orientation_gain")
    _arm_frame(config, "end_effector_frame")


def _drake_diffik(config: DrakeDiffIkConfig) -> None:
    _diffik_gains(config)
    _per_joint(config, "acceleration_limits", allow_empty=True, nonnegative=False)
    _flag(config, "use_position_limits")
    _flag(config, "command_stuck_solution")
    stuck = config.stuck_scaling
    check_nonnegative(stuck, _path("stuck_scaling"))
    if stuck >= 1.0:
        raise ScenarioError(
            f"{_path('stuck_scaling')}: must be in [0, 1), got {stuck!r}"
        )
    _one_of(config, "velocity_reference", ("command", "measured"))


def _drake_diffik_collision(config: DrakeDiffIkCollisionConfig) -> None:
    _diffik_gains(config)
    _per_joint(config, "acceleration_limits", allow_empty=True, nonnegative=False)
    _positive(config, "influence_distance")
    _nonnegative(config, "safety_distance")
    _less(config, "safety_distance", "influence_distance")
    _nonnegative(config, "collision_horizon")
    _positive(config, "cartesian_qp_weight")
    _nonnegative(config, "joint_limit_min_margin")
    _positive(config, "joint_limit_influence_margin")
    _less(config, "joint_limit_min_margin", "joint_limit_influence_margin")
    _flag(config, "silence_solver_output")


def _obstacle_pairs(config) -> None:
    """The fields SVF-CLIK and the RNN share (the feedback rate and the
    obstacle pairs they keep)."""
    _positive(config, "feedback_rate")
    _positive(config, "influence_distance")
    _positive(config, "max_escape_speed")
    _count(config, "max_pairs_per_obstacle", 1)
    _nonnegative(config, "min_pair_separation")


def _svf_clik(config: SvfClikConfig) -> None:
    _obstacle_pairs(config)
    for name in ("filter_shape", "min_singular_value", "rank_tolerance"):
        _positive(config, name)
    _nonnegative(config, "priority_distance")
    _less(config, "priority_distance", "influence_distance")
    _nonnegative(config, "escape_gain")


def _rnn(config: RnnConfig) -> None:
    _obstacle_pairs(config)
    for name in ("task_weight", "limit_gain", "time_constant", "network_tolerance"):
        _positive(config, name)
    _nonnegative(config, "safety_distance")
    _less(config, "safety_distance", "influence_distance")
    _nonnegative(config, "obstacle_gain")
    _count(config, "substeps", 1)


_RULES = {
    RrtKdlConfig: _rrt_kdl,
    StompConfig: _stomp,
    AdpConfig: _adp,
    DrakeDiffIkConfig: _drake_diffik,
    DrakeDiffIkCollisionConfig: _drake_diffik_collision,
    SvfClikConfig: _svf_clik,
    RnnConfig: _rnn,
}


def validate_baseline(controller) -> None:
    """Raises ScenarioError naming the first field of a baseline's
    controller entry out of its range (``gain`` is checked by the caller,
    as for every controller). Other entries pass unchecked."""
    rule = _RULES.get(type(controller))
    if rule is not None:
        rule(controller)
