"""Helpers the test files share (imported as `helpers`: pytest puts tests/
on the path)."""

from hjb_drake.baselines import make_baseline_controller
from hjb_drake.scenario import Scenario, load_scenario


def kinematic_scenario(
    scenarios_file, name, duration=None, *, angular_speed=None, **fields
) -> Scenario:
    """A scenario of the file on the kinematic plant (the fast one), with its
    duration, its circle's angular speed and any top-level field replaced."""
    scenario = load_scenario(scenarios_file, name)
    scenario.plant.mode = "kinematic"
    if duration is not None:
        scenario.duration = duration
    if angular_speed is not None:
        scenario.target.angular_speed = angular_speed
    for key, value in fields.items():
        setattr(scenario, key, value)
    return scenario


def baseline_factory(config):
    """A `controller_factory` building the baseline a config names."""
    return lambda kinematics, obstacles, spheres: make_baseline_controller(
        config, kinematics, obstacles, spheres
    )
