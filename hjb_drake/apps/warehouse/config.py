"""Configuration of the warehouse systems: the conveyor, the camera and the
estimator, as dataclasses a scenario can name (read by ``pydrake.common.yaml``,
which needs the field types at run time: no postponed annotations here).

The conveyor's defaults match ``models/conveyor_scene.dmd.yaml``.
"""

from dataclasses import dataclass, field

from pydrake.systems.sensors import CameraConfig as SensorConfig


@dataclass
class ConveyorConfig:
    """Items on the conveyor belt (``hjb_drake.apps.warehouse.conveyor``)."""

    # Upstream end of the belt: its top surface on the centre line, m in W.
    # Range: each coordinate in [-10, 10].
    start: list[float] = field(default_factory=lambda: [-0.80, -1.0, 0.0])
    # Direction of travel (normalized; horizontal in the scenes), in W.
    # Range: each element in [-1e3, 1e3], not all zero.
    direction: list[float] = field(default_factory=lambda: [0.0, 1.0, 0.0])
    # Belt length, m: an item leaves the belt past start + length·direction.
    # Range: [1e-3, 10] m.
    length: float = 2.0
    # Belt speed, m/s.
    # Range: [1e-3, 5] m/s.
    speed: float = 0.2
    # Items appearing at the start per second; the spacing is speed / rate.
    # Range: [1e-3, 100] 1/s.
    item_rate: float = 0.5
    # Time the first item (index 0) appears, s.
    # Range: [0, 1e6] s.
    first_spawn_time: float = 0.0
    # How many items in all; 0 for an endless stream.
    # Range: a whole number in [0, 10000].
    max_items: int = 0
    # Offsets across the belt (m, along up × direction), used in turn by
    # items 0, 1, 2, ...; [0] keeps every item on the centre line (an item
    # beyond the arm's reach is skipped, saying so).
    # Range: 1 to 100 numbers, each in [-3, 3] m.
    lateral_offsets: list[float] = field(default_factory=lambda: [0.0])
    # Height of an item: its grasp point is the centre of its top face, m.
    # Range: [1e-3, 1] m.
    item_height: float = 0.05
    # The reachable window, [from, to] in m along the belt from its start.
    # Range: 0 <= from <= to <= length.
    reach_window: list[float] = field(default_factory=lambda: [0.5, 1.5])
    # Default height of the target above the grasp point, m (the approach);
    # the system's approach_height input overrides it when connected.
    # Range: [0, 1] m.
    approach_height: float = 0.10
    # Orientation of the tool at the grasp, [w, x, y, z] (default: pointing
    # down, a 180° roll).
    # Range: each element in [-2, 2], not all zero.
    grasp_quaternion_wxyz: list[float] = field(
        default_factory=lambda: [0.0, 1.0, 0.0, 0.0]
    )


@dataclass
class Blackout:
    """An interval of time in which the camera sees nothing, [start, end)."""

    # Range: [0, 1e6] s, end in [start, 1e6] s.
    start: float = 0.0
    end: float = 0.0


@dataclass
class CameraConfig:
    """The pose-noise eye-to-hand camera (``camera_kind: pose_noise``,
    ``hjb_drake.apps.warehouse.camera``): the item's true pose plus noise,
    late and with dropouts; nothing rendered. Its defaults are the rendered
    camera's, measured (``hjb-drake benchmark camera``,
    docs/results/camera.md): its frame rate and latency, and its position error at the
    packaged camera distance (0.81 mm RMS per axis, rounded up to 1 mm)."""

    # Frame rate, Hz.
    # Range: [0.1, 1000].
    rate_hz: float = 15.0
    # Time from a frame's capture to its measurement being available, s.
    # Range: [0, 10] s.
    latency: float = 0.05
    # Standard deviation of the position noise, per axis, m.
    # Range: [0, 1] m.
    position_noise_std: float = 0.001
    # Probability that a frame is lost (independently per frame).
    # Range: [0, 1].
    dropout_probability: float = 0.0
    # Scripted intervals (of capture time) in which every frame is lost; at
    # most 1000.
    blackouts: list[Blackout] = field(default_factory=list)
    # Seed of the noise and the dropouts (deterministic per seed).
    # Range: a whole number in [0, 2147483646].
    random_seed: int = 0


@dataclass
class RenderedCameraConfig:
    """The rendered eye-to-hand camera
    (``hjb_drake.apps.warehouse.rendered_camera``): Drake's RgbdSensor
    rendering colour, depth and label images with RenderEngineVtk, and an
    OpenCV detector finding the target item in them."""

    # Drake's camera configuration (pydrake.systems.sensors.CameraConfig):
    # image size, focal length (or field of view), pose X_PB in W, frame
    # rate (fps), first frame (capture_offset), latency from capture to
    # measurement (output_delay), renderer (renderer_class: a
    # !RenderEngineVtkParams with its lights) and clipping; null for the
    # scene's camera (hjb_drake.apps.warehouse.scene.CAMERA_VIEWS, 320x240
    # at 15 Hz, 50 ms late).
    # Range: width and height whole numbers in [16, 4096] px; fps in
    # [0.1, 1000] Hz; output_delay in [0, 10] s; capture_offset in [0, 1e6]
    # s; the focal length or field of view positive (fov below 180 deg);
    # 0 < clipping_near < clipping_far, 0 < z_near < z_far.
    sensor: SensorConfig | None = None
    # Where the camera really is, differing from what ``sensor`` says by
    # this offset (a calibration fault: the detector believes the sensor's
    # pose, the images are rendered from the true one), m in W.
    # Range: each coordinate in [-1, 1] m.
    mount_error_translation: list[float] = field(
        default_factory=lambda: [0.0, 0.0, 0.0]
    )
    # And this rotation (roll, pitch, yaw about the camera body's own axes),
    # deg.
    # Range: each angle in [-45, 45] deg.
    mount_error_rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Probability that a frame is lost (independently per frame).
    # Range: [0, 1].
    dropout_probability: float = 0.0
    # Scripted intervals (of capture time) in which every frame is lost; at
    # most 1000.
    blackouts: list[Blackout] = field(default_factory=list)
    # Seed of the dropouts.
    # Range: a whole number in [0, 2147483646].
    random_seed: int = 0
    # A pixel's hue within this of the item's colour is the item's, deg.
    # Range: [1, 90] deg.
    hue_tolerance_deg: float = 12.0
    # A top face shorter than the item's footprint by more than this (each
    # side) is partly hidden and gives no measurement, m.
    # Range: [1e-3, 0.1] m.
    footprint_tolerance: float = 0.008
    # A top face farther than this from the items' known grasp height gives
    # no measurement and is reported (the camera is not where ``sensor``
    # says), m.
    # Range: [1e-3, 1] m.
    surface_tolerance: float = 0.015
    # Frames kept for the run's pictures (with the detections drawn): one
    # every this many seconds of simulated time; 0 for none.
    # Range: [0, 1e6] s.
    picture_period: float = 2.0


@dataclass
class EstimatorConfig:
    """The constant-velocity Kalman filter on the camera's measurements
    (``hjb_drake.apps.warehouse.camera.ConstantVelocityKalmanFilter``)."""

    # Update period, s (the controller's, 125 Hz).
    # Range: [0.001, 1] s.
    period: float = 0.008
    # Measurement noise (std per axis, m); match the camera's.
    # Range: [1e-6, 1] m.
    measurement_noise_std: float = 0.002
    # Process noise of the constant-velocity model: a white acceleration of
    # spectral density acceleration_noise_std², (m/s²)²/Hz, per axis. Small
    # for a constant-speed belt: with the default camera, 0.002 gives a
    # velocity error below 3 mm/s after 1 s (0.01: 9 mm/s, but follows
    # changes of speed faster).
    # Range: [0, 100].
    acceleration_noise_std: float = 0.002
    # Prior std of the velocity at the first measurement, m/s.
    # Range: [0, 10] m/s.
    initial_velocity_std: float = 0.5
    # No new measurement arriving for this long (s) sets the stale flag.
    # Range: [1e-3, 1e6] s.
    stale_timeout: float = 0.2
    # A measurement this far (m) from the prediction re-initializes the
    # position (a new item was targeted); the velocity is kept.
    # Range: [1e-3, 10] m.
    reset_distance: float = 0.1


@dataclass
class TableItem:
    """An item waiting on the table."""

    name: str = "item"
    # Its grasp point (the centre of its top face) in W, m.
    # Range: each coordinate in [-10, 10] m.
    position: list[float] = field(default_factory=lambda: [-0.75, 0.10, 0.05])


def _default_table_items() -> list:
    # On the table top (z = 0), clear of the clutter box (at [-0.62, 0.12])
    # and the cylinder (at [-0.90, 0.30]), 5 cm tall.
    return [
        TableItem("item_0", [-0.85, 0.05, 0.05]),
        TableItem("item_1", [-0.70, 0.30, 0.05]),
        TableItem("item_2", [-0.95, 0.16, 0.05]),
        TableItem("item_3", [-0.60, -0.05, 0.05]),
    ]


@dataclass
class TableConfig:
    """The table case's items (static targets, picked in order)."""

    # The items, picked in order; at most 1000.
    items: list[TableItem] = field(default_factory=_default_table_items)
    # Height of every item (its top face is its grasp point), m.
    # Range: [1e-3, 1] m.
    item_height: float = 0.05
    # Orientation of the tool at the grasp, [w, x, y, z] (pointing down).
    # Range: each element in [-2, 2], not all zero.
    grasp_quaternion_wxyz: list[float] = field(
        default_factory=lambda: [0.0, 1.0, 0.0, 0.0]
    )


@dataclass
class SupervisorConfig:
    """The pick-and-place state machine
    (``hjb_drake.apps.warehouse.supervisor.PickPlaceSupervisor``)."""

    # Height of the approach pose above the grasp point, m: the arm tracks
    # the item there before descending.
    # Range: [0, 1] m.
    approach_height: float = 0.10
    # Height (z in W) of the tool centre point while lifting off and
    # carrying, m: above every obstacle of the scene with an item hanging.
    # Range: [0, 2] m.
    carry_height: float = 0.30
    # Peak speed of the straight-line reference moves (approach blend, lift,
    # carry, place, retreat, home), m/s.
    # Range: [1e-3, 5] m/s.
    move_speed: float = 0.8
    # Speed of the final descent onto the item, m/s.
    # Range: [1e-3, 5] m/s.
    descend_speed: float = 0.10
    # Start the descent once the tool is this close to the approach pose, m.
    # Range: [1e-4, 1] m.
    approach_tolerance: float = 0.02
    # Grasp tolerances (the defaults): tool centre point to the
    # (estimated) grasp point, m; tool axis to the grasp orientation, deg;
    # tool velocity relative to the item's, m/s.
    # Range: [1e-4, 1] m.
    position_tolerance: float = 0.01
    # Range: [1e-3, 180] deg.
    orientation_tolerance_deg: float = 5.0
    # Range: [1e-4, 5] m/s.
    relative_speed_tolerance: float = 0.02
    # The suction cup holds the item only if the true grasp point is this
    # close to the cup's centre when it closes, m (else the grasp is missed
    # and retried).
    # Range: [1e-4, 1] m.
    capture_radius: float = 0.02
    # Grasp attempts per item before it is skipped.
    # Range: a whole number in [1, 100].
    max_grasp_attempts: int = 3
    # An item not grasped this long after it was first seen, or in reach
    # and not seen for this long, is skipped, s.
    # Range: [1e-3, 1e6] s.
    max_item_time: float = 15.0
    # An item whose estimate has been stale this long is skipped, s.
    # Range: [1e-3, 1e6] s.
    max_stale_time: float = 1.0
    # An item farther than this from the shoulder (joint 2's axis at the
    # base's height) is out of the arm's reach and skipped, m.
    # Range: [1e-3, 10] m.
    reach_radius: float = 1.20
    # Where items go: the storage box's floor centre (top face) in W, m;
    # null for the scene's box (hjb_drake.apps.warehouse.scene.BOX_FLOORS).
    # Range: null or each coordinate in [-10, 10] m.
    box_floor: list[float] | None = None
    # Offsets (x, y, in W, m) of the places in the box, used in turn; items
    # beyond them stack a layer higher.
    # Range: 1 to 1000 places, each offset in [-2, 2] m.
    box_slots: list[list[float]] = field(
        default_factory=lambda: [
            [-0.10, -0.07],
            [0.10, -0.07],
            [-0.10, 0.07],
            [0.10, 0.07],
            [0.0, 0.0],
        ]
    )
    # The cup releases the item this high above its resting place, m.
    # Range: [0, 1] m.
    release_gap: float = 0.02
    # Where the tool waits for the next item (W, m); null for the scene's
    # nominal position.
    # Range: null or each coordinate in [-10, 10] m.
    home: list[float] | None = None
