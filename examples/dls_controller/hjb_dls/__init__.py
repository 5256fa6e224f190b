"""A damped-least-squares resolved-rate controller, as an hjb-drake
plug-in: its config (the scenario tag ``!DlsConfig``), its pure law, its
system and the ControllerSpec its package's entry point names.

    u = Jᵀ (J Jᵀ + λ² I)⁻¹ (Ẋ_r − K e),   K = gain · feedback_rate

It ignores obstacles (its Handles say so: a scenario with one gets a
warning), and follows a moving target through the feed-forward Ẋ_r.

(No ``from __future__ import annotations``: pydrake's YAML reads the
config's field types at run time.)
"""

from dataclasses import dataclass

import numpy as np

from hjb_drake.controllers import (
    ControllerContext,
    ControllerInput,
    ControllerOutput,
    ControllerSpec,
    Handles,
    JointVelocityController,
)
from hjb_drake.loading import ScenarioError


@dataclass
class DlsConfig:
    """The DLS law's parameters (a scenario's ``controller: !DlsConfig``)."""

    # Speed scale, the one the benchmark's calibration sets: K = gain ·
    # feedback_rate.
    gain: float = 1.0
    # Pose feedback rate at gain 1, 1/s: the error decays as exp(−K t).
    feedback_rate: float = 2.5
    # Damping λ of the least-squares inverse (0: the plain pseudo-inverse).
    damping: float = 0.05


def dls_velocity(J, e, twist, rate: float, damping: float) -> np.ndarray:
    """The damped-least-squares joint velocity Jᵀ(JJᵀ + λ²I)⁻¹(Ẋ_r − K e)."""
    J = np.asarray(J, dtype=float)
    task = np.asarray(twist, dtype=float) - rate * np.asarray(e, dtype=float)
    normal = J @ J.T + damping**2 * np.eye(J.shape[0])
    return J.T @ np.linalg.solve(normal, task)


class DlsController(JointVelocityController):
    """The DLS law behind hjb-drake's controller ports (see
    JointVelocityController for them)."""

    # (Every system class declares __slots__: on drake 1.51 with Python
    # 3.11 a system class without it keeps each diagram alive.)
    __slots__ = ()
    carries_memory = False

    def __init__(self, kinematics, config: DlsConfig, *, period: float):
        super().__init__(kinematics, period=period)
        self._rate = config.gain * config.feedback_rate
        self._damping = config.damping

    def compute(self, step: ControllerInput, memory) -> ControllerOutput:
        velocity = dls_velocity(step.J, step.e, step.twist, self._rate, self._damping)
        return ControllerOutput(velocity=velocity)


def make_dls(config: DlsConfig, context: ControllerContext) -> DlsController:
    return DlsController(context.kinematics, config, period=context.period)


def validate_dls(config: DlsConfig) -> None:
    if not config.feedback_rate > 0.0:
        raise ScenarioError(
            f"controller.feedback_rate: must be > 0, got {config.feedback_rate}"
        )
    if not config.damping >= 0.0:
        raise ScenarioError(f"controller.damping: must be >= 0, got {config.damping}")


SPEC = ControllerSpec(
    name="dls",
    config_type=DlsConfig,
    factory=make_dls,
    display_name="damped least squares",
    handles=Handles(obstacle_kinds=frozenset(), moving_obstacles=False),
    validate=validate_dls,
)
