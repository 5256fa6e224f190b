"""Public path of the closed-form laws (they live in `hjb_drake.control.laws`)."""

from hjb_drake.control.laws import (
    collision_cost,
    damped_pseudoinverse,
    hjb_command,
    hjb_regulation_velocity,
    hjb_residual,
    hjb_tracking_velocity,
    potential,
    sampled_data_scale,
    saturate_velocity,
)

__all__ = [
    "collision_cost",
    "damped_pseudoinverse",
    "hjb_command",
    "hjb_regulation_velocity",
    "hjb_residual",
    "hjb_tracking_velocity",
    "potential",
    "sampled_data_scale",
    "saturate_velocity",
]
