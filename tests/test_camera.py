"""Tests of the simulated camera and the constant-velocity Kalman filter, on
items riding the default belt (0.2 m/s along +y)."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from hjb_drake.apps.warehouse.camera import ConstantVelocityKalmanFilter, ItemCamera
from hjb_drake.apps.warehouse.config import (
    Blackout,
    CameraConfig,
    ConveyorConfig,
    EstimatorConfig,
)
from hjb_drake.apps.warehouse.conveyor import ConveyorTargetSource

SPEED = 0.2
LATENCY = 0.05
PERIOD = 0.008


def _run(camera_config, duration=3.0, estimator_config=None):
    """Belt → camera → filter; returns logs sampled at the control period."""
    builder = DiagramBuilder()
    # One item on the belt from t = 0 and in the window for the whole run.
    conveyor = builder.AddSystem(
        ConveyorTargetSource(ConveyorConfig(speed=SPEED, reach_window=[0.0, 2.0]))
    )
    camera = builder.AddSystem(ItemCamera(camera_config))
    estimator = builder.AddSystem(
        ConstantVelocityKalmanFilter(estimator_config or EstimatorConfig())
    )
    builder.Connect(
        conveyor.GetOutputPort("item_pose"), camera.GetInputPort("true_pose")
    )
    for name in ["measured_pose", "measurement_time", "measurement_valid"]:
        builder.Connect(camera.GetOutputPort(name), estimator.GetInputPort(name))
    logs = {
        "true": LogVectorOutput(conveyor.GetOutputPort("item_pose"), builder, PERIOD),
        "pose": LogVectorOutput(
            estimator.GetOutputPort("desired_pose"), builder, PERIOD
        ),
        "twist": LogVectorOutput(
            estimator.GetOutputPort("desired_twist"), builder, PERIOD
        ),
        "stale": LogVectorOutput(estimator.GetOutputPort("stale"), builder, PERIOD),
        "trace": LogVectorOutput(
            estimator.GetOutputPort("covariance_trace"), builder, PERIOD
        ),
        "time": LogVectorOutput(
            camera.GetOutputPort("measurement_time"), builder, PERIOD
        ),
        "measured": LogVectorOutput(
            camera.GetOutputPort("measured_pose"), builder, PERIOD
        ),
    }
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    out = {name: log.FindLog(context).data().T for name, log in logs.items()}
    out["t"] = logs["true"].FindLog(context).sample_times()
    return out


@pytest.fixture(scope="module")
def nominal():
    return _run(CameraConfig(latency=LATENCY, position_noise_std=0.002))


def test_camera_measures_the_pose_at_its_timestamp_after_the_latency():
    out = _run(CameraConfig(latency=LATENCY, position_noise_std=0.0), duration=1.0)
    t, t_m = out["t"], out["time"][:, 0]
    seen = t_m >= 0
    age = t[seen] - t_m[seen]
    period = 1.0 / CameraConfig().rate_hz
    assert age.min() >= LATENCY - 1e-9
    assert age.max() <= LATENCY + period + PERIOD + 1e-9
    # Without noise the measurement is the true position at its capture time.
    expected_y = -1.0 + SPEED * t_m[seen]
    assert np.allclose(out["measured"][seen, 1], expected_y, atol=1e-9)
    # Nothing is seen before the latency has passed.
    assert not seen[t < LATENCY - 1e-9].any()


def test_camera_is_deterministic_per_seed():
    a = _run(CameraConfig(random_seed=3, dropout_probability=0.2), duration=0.5)
    b = _run(CameraConfig(random_seed=3, dropout_probability=0.2), duration=0.5)
    c = _run(CameraConfig(random_seed=4, dropout_probability=0.2), duration=0.5)
    assert np.array_equal(a["measured"], b["measured"])
    assert not np.array_equal(a["measured"], c["measured"])


def test_estimated_velocity_converges_to_the_belt_speed(nominal):
    late = nominal["t"] >= 1.0
    error = np.linalg.norm(nominal["twist"][late, :3] - [0.0, SPEED, 0.0], axis=1)
    assert error.max() < 0.005
    assert np.all(nominal["twist"][:, 3:] == 0.0)
    assert np.all(nominal["stale"][late] == 0.0)
    # The covariance has settled well below its prior.
    trace = nominal["trace"][:, 0]
    first = trace[trace > 0][0]
    assert trace[-1] < 0.01 * first


def test_latency_is_compensated(nominal):
    late = nominal["t"] >= 1.0
    error = np.linalg.norm(
        nominal["pose"][late, :3] - nominal["true"][late, :3], axis=1
    )
    # Far below what an uncompensated estimate lags by: speed × latency = 1 cm.
    assert np.sqrt(np.mean(error**2)) < 0.2 * SPEED * LATENCY
    assert error.max() < 0.5 * SPEED * LATENCY


def test_blackout_coasts_sets_stale_and_reacquires():
    blackout = Blackout(start=1.5, end=2.0)
    out = _run(CameraConfig(latency=LATENCY, blackouts=[blackout]), duration=3.0)
    t, stale = out["t"], out["stale"][:, 0]
    timeout = EstimatorConfig().stale_timeout
    rate = CameraConfig().rate_hz
    last_frame = np.floor(1.5 * rate - 1e-9) / rate  # the last frame before it
    arrival = last_frame + LATENCY
    # Stale exactly once no measurement has arrived for the timeout.
    assert np.all(stale[(t > 1.2) & (t < arrival + timeout - 0.01)] == 0.0)
    assert np.all(stale[(t > arrival + timeout + 0.01) & (t < 2.0 + LATENCY)] == 1.0)
    # Re-acquired with the first frame after it (captured at 2.0).
    assert np.all(stale[t > 2.0 + LATENCY + 0.01] == 0.0)
    # Coasting: no jump, the position keeps advancing at the belt speed.
    window = (t > 1.4) & (t < 2.3)
    steps = np.diff(out["pose"][window, 1])
    assert np.all(np.abs(steps - SPEED * PERIOD) < 0.002)
    error = np.linalg.norm(out["pose"][window, :3] - out["true"][window, :3], axis=1)
    assert error.max() < 0.005


def test_a_latency_longer_than_the_stale_timeout_is_not_stale():
    out = _run(CameraConfig(latency=0.3), duration=2.0)
    t, stale = out["t"], out["stale"][:, 0]
    assert EstimatorConfig().stale_timeout < 0.3
    assert np.all(stale[t > 0.3 + 0.05] == 0.0)
