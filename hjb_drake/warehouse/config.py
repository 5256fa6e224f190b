"""Configuration of the warehouse systems: the conveyor, the camera and the
estimator, as dataclasses a scenario can name (read by ``pydrake.common.yaml``,
which needs the field types at run time: no postponed annotations here).

The conveyor's defaults match ``models/conveyor_scene.dmd.yaml``.
"""

from dataclasses import dataclass, field


@dataclass
class ConveyorConfig:
    """Items on the conveyor belt (``hjb_drake.systems.conveyor``)."""

    # Upstream end of the belt: its top surface on the centre line, m in W.
    start: list[float] = field(default_factory=lambda: [-0.80, -1.0, 0.0])
    # Direction of travel (normalized; horizontal in the scenes), in W.
    direction: list[float] = field(default_factory=lambda: [0.0, 1.0, 0.0])
    # Belt length, m: an item leaves the belt past start + length·direction.
    length: float = 2.0
    # Belt speed, m/s.
    speed: float = 0.2
    # Items appearing at the start per second; the spacing is speed / rate.
    item_rate: float = 0.5
    # Time the first item (index 0) appears, s.
    first_spawn_time: float = 0.0
    # How many items in all; 0 for an endless stream.
    max_items: int = 0
    # Offsets across the belt (m, along up × direction), used in turn by
    # items 0, 1, 2, ...; [0] keeps every item on the centre line.
    lateral_offsets: list[float] = field(default_factory=lambda: [0.0])
    # Height of an item: its grasp point is the centre of its top face, m.
    item_height: float = 0.05
    # The reachable window, [from, to] in m along the belt from its start.
    reach_window: list[float] = field(default_factory=lambda: [0.5, 1.5])
    # Default height of the target above the grasp point, m (the approach);
    # the system's approach_height input overrides it when connected.
    approach_height: float = 0.10
    # Orientation of the tool at the grasp, [w, x, y, z] (default: pointing
    # down, a 180° roll).
    grasp_quaternion_wxyz: list[float] = field(
        default_factory=lambda: [0.0, 1.0, 0.0, 0.0]
    )


@dataclass
class Blackout:
    """An interval of time in which the camera sees nothing, [start, end)."""

    start: float = 0.0
    end: float = 0.0


@dataclass
class CameraConfig:
    """The simulated eye-to-hand camera (``hjb_drake.systems.camera``)."""

    # Frame rate, Hz.
    rate_hz: float = 30.0
    # Time from a frame's capture to its measurement being available, s.
    latency: float = 0.05
    # Standard deviation of the position noise, per axis, m.
    position_noise_std: float = 0.002
    # Probability that a frame is lost (independently per frame).
    dropout_probability: float = 0.0
    # Scripted intervals (of capture time) in which every frame is lost.
    blackouts: list[Blackout] = field(default_factory=list)
    # Seed of the noise and the dropouts (deterministic per seed).
    random_seed: int = 0


@dataclass
class EstimatorConfig:
    """The constant-velocity Kalman filter on the camera's measurements
    (``hjb_drake.systems.camera.ConstantVelocityKalmanFilter``)."""

    # Update period, s (the controller's, 125 Hz).
    period: float = 0.008
    # Measurement noise (std per axis, m); match the camera's.
    measurement_noise_std: float = 0.002
    # Process noise of the constant-velocity model: a white acceleration of
    # spectral density acceleration_noise_std², (m/s²)²/Hz, per axis. Small
    # for a constant-speed belt: with the default camera, 0.002 gives a
    # velocity error below 3 mm/s after 1 s (0.01: 9 mm/s, but follows
    # changes of speed faster).
    acceleration_noise_std: float = 0.002
    # Prior std of the velocity at the first measurement, m/s.
    initial_velocity_std: float = 0.5
    # No new measurement for this long (s) sets the stale flag.
    stale_timeout: float = 0.2
    # A measurement this far (m) from the prediction re-initializes the
    # position (a new item was targeted); the velocity is kept.
    reset_distance: float = 0.1
