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
from hjb_drake.loading import ScenarioError, check_range, check_vector


def _path(name: str) -> str:
    return f"controller.{name}"


def _range(config, name: str, lo, hi, **kwargs) -> None:
    """In [lo, hi] (``lo_open``, ``hi_open``, ``integer``, ``unit`` as
    `check_range` takes them)."""
    check_range(getattr(config, name), lo, hi, _path(name), **kwargs)


def _fraction(config, name: str) -> None:
    """In (0, 1]."""
    _range(config, name, 0.0, 1.0, lo_open=True)


def _count(config, name: str, minimum: int, maximum: int) -> None:
    _range(config, name, minimum, maximum, integer=True)


def _per_joint(config, name: str, lo: float, hi: float, *, allow_empty: bool) -> None:
    """One value per joint (6) or one for all, each in [lo, hi]; empty
    where allowed."""
    value = getattr(config, name)
    if allow_empty and isinstance(value, (list, tuple, np.ndarray)) and len(value) == 0:
        return
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) not in (1, 6):
        raise ScenarioError(
            f"{_path(name)}: expected 1 or 6 numbers"
            + (" (or none)" if allow_empty else "")
            + f", got {value!r}"
        )
    for i, element in enumerate(value):
        check_range(element, lo, hi, f"{_path(name)}[{i}]")


def _less(config, smaller: str, larger: str) -> None:
    """`smaller` in [0, `larger`) (`larger` already checked)."""
    _range(
        config,
        smaller,
        0.0,
        getattr(config, larger),
        hi_open=True,
        unit=f"(less than {_path(larger)})",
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
    if not isinstance(value, str) or value not in frames:
        raise ScenarioError(
            f"{_path(name)}: no frame {value!r} in the arm model "
            f"(its links: {', '.join(links)})"
        )


# The ranges the baselines share: a feedback rate or gain, 1/s; a joint
# acceleration, rad/s²; a distance of the arm to an obstacle, m; a seed.
RATE = (1e-3, 1e3)
ACCELERATION = (1e-3, 1e3)
DISTANCE = (1e-3, 1.0)
MAX_SEED = 2**31 - 2


def _planned_motion(config) -> None:
    """The fields RRT+KDL and STOMP share (the timed path, its feedback,
    the goal IK)."""
    _count(config, "seed", 0, MAX_SEED)
    _fraction(config, "velocity_fraction")
    _range(config, "acceleration", *ACCELERATION)
    _range(config, "feedback_gain", *RATE)
    _range(config, "tracking_gain", *RATE)
    _range(config, "path_step", 1e-4, 1.0)
    _count(config, "ik_attempts", 0, 1000)
    _range(config, "ik_perturbation", 0.0, 3.2)
    _range(config, "replan_tolerance", 0.0, 1.0)


def _rrt_kdl(config: RrtKdlConfig) -> None:
    _planned_motion(config)
    _range(config, "clearance_margin", 0.0, 1.0)
    _range(config, "endpoint_relaxation_slope", 0.0, 10.0)
    _range(config, "sampling_margin", 0.0, 6.3)
    # (At most a radian: edges are checked every few millimetres of motion.)
    _range(config, "edge_resolution", 1e-4, 1.0)
    _range(config, "planning_time", 0.0, 3600.0, lo_open=True)
    _count(config, "planning_checks", 0, 100_000_000)
    _range(config, "planner_range", 0.0, 10.0)


def _stomp(config: StompConfig) -> None:
    _planned_motion(config)
    _count(config, "num_waypoints", 3, 1000)
    _count(config, "num_rollouts", 1, 1000)
    _count(config, "max_iterations", 0, 10_000)
    _count(config, "min_iterations", 0, 10_000)
    _count(config, "patience", 1, 10_000)
    _range(config, "relative_tolerance", 0.0, 1.0)
    _per_joint(config, "noise_std", 0.0, 3.2, allow_empty=False)
    _range(config, "h", 1e-3, 1e3)
    _range(config, "obstacle_margin", 0.0, 1.0)
    _range(config, "obstacle_weight", 0.0, 1e6)
    _range(config, "smoothness_weight", 0.0, 1e6)
    _count(config, "upsampling", 1, 100)


def _adp(config: AdpConfig) -> None:
    check_vector(config.q_diag, 6, _path("q_diag"), lo=0.0, hi=1e7, lo_open=True)
    check_vector(config.r_diag, 6, _path("r_diag"), lo=1e-3, hi=1e3)
    _range(config, "initial_p", 0.0, 1e6, lo_open=True)
    _range(config, "substep_fraction", 1e-3, 1.0)
    _range(config, "obstacle_k", 1e-3, 1e3)
    _range(config, "singular_value_threshold", 1e-6, 1.0)
    _range(config, "max_damping", 1e-6, 1.0)
    _range(config, "learning_rate", 0.0, 1e4)
    _range(config, "obstacle_initial_weight", 0.0, 1e6)
    _count(config, "max_substeps", 1, 10_000)


def _diffik_gains(config) -> None:
    _range(config, "position_gain", *RATE)
    _range(config, "orientation_gain", *RATE)
    _arm_frame(config, "end_effector_frame")


def _drake_diffik(config: DrakeDiffIkConfig) -> None:
    _diffik_gains(config)
    _per_joint(config, "acceleration_limits", *ACCELERATION, allow_empty=True)
    _flag(config, "use_position_limits")
    _flag(config, "command_stuck_solution")
    _range(config, "stuck_scaling", 0.0, 1.0, hi_open=True)
    _one_of(config, "velocity_reference", ("command", "measured"))


def _drake_diffik_collision(config: DrakeDiffIkCollisionConfig) -> None:
    _diffik_gains(config)
    _per_joint(config, "acceleration_limits", *ACCELERATION, allow_empty=True)
    _range(config, "influence_distance", *DISTANCE)
    _less(config, "safety_distance", "influence_distance")
    _range(config, "collision_horizon", 0.0, 10.0)
    if 0.0 < config.collision_horizon < 1e-3:
        raise ScenarioError(
            f"{_path('collision_horizon')}: must be 0 (the control period) or in "
            f"[0.001, 10] s, got {config.collision_horizon!r}"
        )
    _range(config, "cartesian_qp_weight", 1e-6, 1e6)
    _range(config, "joint_limit_influence_margin", 1e-3, 3.2)
    _less(config, "joint_limit_min_margin", "joint_limit_influence_margin")
    _flag(config, "silence_solver_output")


def _obstacle_pairs(config) -> None:
    """The fields SVF-CLIK and the RNN share (the feedback rate and the
    obstacle pairs they keep)."""
    _range(config, "feedback_rate", *RATE)
    _range(config, "influence_distance", *DISTANCE)
    _range(config, "max_escape_speed", 1e-3, 10.0)
    _count(config, "max_pairs_per_obstacle", 1, 100)
    _range(config, "min_pair_separation", 0.0, 1.0)


def _svf_clik(config: SvfClikConfig) -> None:
    _obstacle_pairs(config)
    _range(config, "filter_shape", 1e-3, 100.0)
    _range(config, "min_singular_value", 1e-6, 1.0)
    _range(config, "rank_tolerance", 1e-12, 1.0)
    _less(config, "priority_distance", "influence_distance")
    _range(config, "escape_gain", 0.0, 10.0)


def _rnn(config: RnnConfig) -> None:
    _obstacle_pairs(config)
    _range(config, "task_weight", 1e-6, 1e8)
    _range(config, "limit_gain", *RATE)
    _range(config, "time_constant", 1e-9, 1.0)
    _range(config, "network_tolerance", 1e-15, 1.0)
    _less(config, "safety_distance", "influence_distance")
    _range(config, "obstacle_gain", 0.0, 1e3)
    _count(config, "substeps", 1, 100_000)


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
