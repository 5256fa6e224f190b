"""Shared fixtures: the model's kinematics and the scenario file."""

from pathlib import Path

import numpy as np
import pytest

from hjb_drake.kinematics import ArmKinematics
from hjb_drake.station import make_kinematics_plant

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "diagrams" / "scenarios.yaml"


@pytest.fixture(scope="session")
def kinematics() -> ArmKinematics:
    return ArmKinematics(make_kinematics_plant())


@pytest.fixture(scope="session")
def scenarios_file() -> Path:
    return SCENARIOS


def random_configuration(rng: np.random.Generator) -> np.ndarray:
    """A configuration away from the elbow's straight and folded singularities."""
    q = rng.uniform(-np.pi, np.pi, 6)
    q[2] = rng.choice([-1, 1]) * rng.uniform(0.3, 2.8)
    return q
