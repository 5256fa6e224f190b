"""Shared fixtures: the model's kinematics and the scenario file."""

from pathlib import Path

import pytest

from hjb_drake.geometry.arm_spheres import ArmSpheres, make_arm_spheres
from hjb_drake.model.arm import make_kinematics_plant
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.resources import EPISODE_SCENARIOS

# The repository checkout the tests run in (its docs/, diagrams/, examples/).
ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = EPISODE_SCENARIOS


@pytest.fixture(scope="session")
def kinematics() -> ArmKinematics:
    return ArmKinematics(make_kinematics_plant())


@pytest.fixture(scope="session")
def scenarios_file() -> Path:
    return SCENARIOS


@pytest.fixture(scope="session")
def spheres() -> ArmSpheres:
    return make_arm_spheres()
