"""The controller registry's public path: register a controller of your
own and it runs in scenario files (by its config's tag), through
``hjb-drake run`` and ``--set``, and beside ours in every benchmark
(``--methods NAME`` or ``--methods module:attribute``).

    from hjb_drake.controllers import ControllerSpec, register_controller

See `hjb_drake.control.registry` for the names and
``docs/controllers/your_own.md`` for a worked example.
"""

from hjb_drake.control.registry import (
    ENTRY_POINT_GROUP,
    OBSTACLE_KINDS,
    ControllerContext,
    ControllerSpec,
    Handles,
    controller_label,
    controllers,
    make_controller,
    register_controller,
    resolve_controller,
    spec_for,
)
from hjb_drake.systems.velocity_controller import (
    ControllerInput,
    ControllerOutput,
    JointVelocityController,
)

__all__ = [
    "ENTRY_POINT_GROUP",
    "OBSTACLE_KINDS",
    "ControllerContext",
    "ControllerInput",
    "ControllerOutput",
    "ControllerSpec",
    "Handles",
    "JointVelocityController",
    "controller_label",
    "controllers",
    "make_controller",
    "register_controller",
    "resolve_controller",
    "spec_for",
]
