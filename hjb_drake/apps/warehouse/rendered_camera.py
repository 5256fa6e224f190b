"""The rendered eye-to-hand camera: Drake's RgbdSensor renders the scene
(RenderEngineVtk, headless) and ``RenderedItemCamera`` finds the target
item in its colour and depth images (``item_detector``), giving the same
three outputs as the pose-noise camera, so the Kalman filter and the
supervisor take either.

The sensor is configured by Drake's ``CameraConfig`` (intrinsics, pose,
rate, latency, renderer); ``ApplyCameraConfig`` would also publish every
frame over LCM, so the sensor is built from the same struct
(``CameraConfig.MakeCameras``) and sampled by the detector's own frame
events: one render a frame, at the capture time.

    SceneGraph ──query──▶ RgbdSensor ──color_image, depth_image──▶ RenderedItemCamera
                          (camera.sensor)                          (camera) ──▶ filter
    item source ──target_index──────────────────────────────────────▲
"""

from __future__ import annotations

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.schema import Transform
from pydrake.common.value import AbstractValue
from pydrake.geometry import MakeRenderEngineVtk, RenderEngineVtkParams, SceneGraph
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U, RgbdSensor

from hjb_drake.apps.warehouse import item_detector
from hjb_drake.apps.warehouse.camera import (
    IDENTITY_POSE,
    DelayedFrameCamera,
    frame_is_lost,
)
from hjb_drake.apps.warehouse.config import RenderedCameraConfig, SensorConfig
from hjb_drake.apps.warehouse.item_detector import (
    STATUS_NAMES,
    DetectionSettings,
    Intrinsics,
)
from hjb_drake.apps.warehouse.scene import CAMERA_VIEWS
from hjb_drake.systems.callbacks import weak_method

# The scenes' camera: 320x240, 15 Hz (a frame's render and detection cost
# about 10-25 ms of wall time here), 50 ms from capture to measurement.
DEFAULT_SIZE = (320, 240)
DEFAULT_FOV_Y_DEG = 45.0
DEFAULT_FPS = 15.0
DEFAULT_LATENCY = 0.05


def look_at(eye, target) -> RigidTransform:
    """X_WB of a camera at `eye` looking at `target` (Drake's camera axes:
    z forward, x right, y down; the image's up towards W's +z)."""
    eye = np.asarray(eye, dtype=float)
    z = np.asarray(target, dtype=float) - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return RigidTransform(RotationMatrix(np.column_stack([x, y, z])), eye)


def scene_sensor_config(scene: str) -> SensorConfig:
    """The scene's camera (``CAMERA_VIEWS``) as Drake's CameraConfig."""
    eye, target = CAMERA_VIEWS[scene]
    config = SensorConfig()
    config.name = f"{scene}_camera"
    config.width, config.height = DEFAULT_SIZE
    config.focal = SensorConfig.FovDegrees(y=DEFAULT_FOV_Y_DEG)
    config.fps = DEFAULT_FPS
    config.output_delay = DEFAULT_LATENCY
    config.rgb = config.depth = config.label = True
    config.X_PB = Transform(look_at(eye, target))
    config.renderer_class = RenderEngineVtkParams()
    return config


def sensor_config(config: RenderedCameraConfig, scene: str) -> SensorConfig:
    """The scenario's sensor, or the scene's when it names none."""
    return config.sensor if config.sensor is not None else scene_sensor_config(scene)


def believed_pose(sensor: SensorConfig) -> RigidTransform:
    """X_WB as the scenario states it (what the detector uses)."""
    return sensor.X_PB.GetDeterministicValue()


def true_pose(config: RenderedCameraConfig, sensor: SensorConfig) -> RigidTransform:
    """X_WB where the camera really is: the stated pose moved by the mount
    error (translation in W, rotation about the body's own axes)."""
    X_WB = believed_pose(sensor)
    R = X_WB.rotation() @ RotationMatrix(
        RollPitchYaw(np.radians(config.mount_error_rpy_deg))
    )
    return RigidTransform(R, X_WB.translation() + config.mount_error_translation)


def intrinsics(sensor: SensorConfig) -> Intrinsics:
    info = sensor.MakeCameras()[0].core().intrinsics()
    return Intrinsics(
        info.width(),
        info.height(),
        info.focal_x(),
        info.focal_y(),
        info.center_x(),
        info.center_y(),
    )


def add_rgbd_sensor(
    builder: DiagramBuilder,
    scene_graph: SceneGraph,
    sensor: SensorConfig,
    X_WB: RigidTransform,
) -> RgbdSensor:
    """Adds Drake's RgbdSensor, posed at X_WB in W, and its renderer to
    SceneGraph (a RenderEngineVtk from ``sensor.renderer_class``'s params,
    once per renderer name), named ``camera.sensor``."""
    name = sensor.renderer_name
    if not scene_graph.HasRenderer(name):
        params = sensor.renderer_class
        if not isinstance(params, RenderEngineVtkParams):
            params = RenderEngineVtkParams()
        scene_graph.AddRenderer(name, MakeRenderEngineVtk(params))
    color_camera, depth_camera = sensor.MakeCameras()
    rgbd = RgbdSensor(scene_graph.world_frame_id(), X_WB, color_camera, depth_camera)
    return builder.AddNamedSystem("camera.sensor", rgbd)


class ItemFinder:
    """What a frame's detection needs beside the images: the camera's
    intrinsics and believed pose, the scene's facts, the thresholds and
    the grasp orientation (a measurement's orientation is it turned by
    the seen yaw about W z)."""

    def __init__(
        self,
        K: Intrinsics,
        X_WC: RigidTransform,
        settings: DetectionSettings,
        grasp_quaternion_wxyz,
    ):
        self.K = K
        self.X_WC = X_WC.GetAsMatrix4()
        self.settings = settings
        self.grasp_rotation = rotation_of(grasp_quaternion_wxyz)

    def find(self, rgb, depth, target: int, carried: int = -1):
        """(status, the measured detection or None, every detection) of
        item `target` (-1: none left) while item `carried` is in the cup."""
        if target < 0:
            return item_detector.NOT_IN_VIEW, None, []
        if target == carried:
            return item_detector.CARRIED, None, []
        found = item_detector.detect(
            rgb,
            depth,
            item_detector.item_color(target),
            self.K,
            self.X_WC,
            self.settings,
        )
        status, chosen = item_detector.choose(found)
        return status, chosen, found

    def pose(self, detection) -> np.ndarray:
        R = RotationMatrix.MakeZRotation(detection.yaw) @ self.grasp_rotation
        return np.concatenate([detection.position, R.ToQuaternion().wxyz()])


def rotation_of(quaternion_wxyz) -> RotationMatrix:
    """The rotation of a (not necessarily unit) quaternion [w, x, y, z]."""
    wxyz = np.asarray(quaternion_wxyz, dtype=float)
    return RotationMatrix(Quaternion(wxyz / np.linalg.norm(wxyz)))


class _DetectorInputs:
    """The input ports a system that runs the detector declares (the
    sensor's colour and depth images, the target and the carried item),
    and the detection they give at a context."""

    def __init__(self, system: LeafSystem):
        self.color = system.DeclareAbstractInputPort(
            "color_image", AbstractValue.Make(ImageRgba8U())
        )
        self.depth = system.DeclareAbstractInputPort(
            "depth_image", AbstractValue.Make(ImageDepth32F())
        )
        self.target = system.DeclareVectorInputPort("target_index", 1)
        self.carried = system.DeclareVectorInputPort("carried", 1)

    def find(self, context, finder: ItemFinder):
        """(target index, RGB image, status, the measured detection or
        None, every detection) at `context`."""
        target = round(float(self.target.Eval(context)[0]))
        carried = -1
        if self.carried.HasValue(context):
            carried = round(float(self.carried.Eval(context)[0]))
        rgb = self.color.Eval(context).data[..., :3]
        depth = self.depth.Eval(context).data[..., 0]
        status, chosen, found = finder.find(rgb, depth, target, carried)
        return target, rgb, status, chosen, found


# The frame statistics in the camera's second state group: a count per
# status, then the sum of the measured top faces' height errors and their
# count (seen or off the surface).
_COUNTS = len(STATUS_NAMES)


class RenderedItemCamera(DelayedFrameCamera):
    """Measures the target item's pose from rendered images: each frame
    (``sensor.fps``, first at ``capture_offset``) it finds the target's
    colour blob, back-projects its top face through the depth image and
    the believed camera pose, and, if the face is fully seen on the known
    surface, measures its grasp pose; the measurement is available
    ``output_delay`` after the capture (``DelayedFrameCamera``).

    A frame gives no measurement, and says why in ``frame_status`` (an
    index of ``item_detector.STATUS_NAMES``), when no target is left or it
    is not in the image, when its top face is partly hidden (the arm over
    it) or it is in the cup, when two blobs of its colour are in the pick
    region, when its top
    face is off the known surface height (the camera is not where the
    scenario says), or when the frame is lost (dropouts and blackouts).

    .. pydrake_system::

        name: RenderedItemCamera
        input_ports:
        - color_image
        - depth_image
        - target_index
        - carried (optional)
        output_ports:
        - measured_pose
        - measurement_time
        - measurement_valid
        - frame_status

    Ports:
        color_image, depth_image: the RgbdSensor's (ImageRgba8U,
            ImageDepth32F).
        target_index (1): the item to find (-1: none).
        carried (1): the item in the cup (-1: none; none when unconnected):
            the target in the cup is not looked for (it is off its source).
        measured_pose, measurement_time, measurement_valid: as
            ``DelayedFrameCamera``'s.
        frame_status (1): the newest frame's status (at its capture).

    Args:
        config: dropouts, blackouts, seed (the detector's thresholds are
            in `finder`).
        sensor: Drake's camera configuration (rate and latency).
        finder: the detection's parameters.
    """

    __slots__ = ()

    def __init__(
        self, config: RenderedCameraConfig, sensor: SensorConfig, finder: ItemFinder
    ):
        super().__init__(sensor.fps, sensor.output_delay, sensor.capture_offset)
        self._config = config
        self._finder = finder
        self._inputs = _DetectorInputs(self)
        self._stats_index = self.DeclareDiscreteState(_COUNTS + 3)
        self.DeclareVectorOutputPort(
            "frame_status",
            BasicVector(1),
            weak_method(self._calc_status),
            {self.xd_ticket()},
        )

    @property
    def finder(self) -> ItemFinder:
        return self._finder

    def measure(self, context, k: int, discrete_state) -> tuple[bool, np.ndarray]:
        stats = np.array(context.get_discrete_state(self._stats_index).get_value())
        rng = np.random.default_rng([self._config.random_seed, k])
        t = context.get_time()
        pose = IDENTITY_POSE
        if frame_is_lost(
            t, self._config.blackouts, self._config.dropout_probability, rng
        ):
            status, chosen, found = item_detector.LOST, None, []
        else:
            _, _, status, chosen, found = self._inputs.find(context, self._finder)
        stats[status] += 1
        for d in found:
            if d.status in (item_detector.SEEN, item_detector.OFF_SURFACE):
                stats[_COUNTS] += d.height_error
                stats[_COUNTS + 1] += 1
        stats[_COUNTS + 2] = status
        discrete_state.get_mutable_vector(self._stats_index).SetFromVector(stats)
        if chosen is not None:
            pose = self._finder.pose(chosen)
        return chosen is not None, pose

    def frame_counts(self, context) -> dict[str, int]:
        """Frames so far by status name."""
        stats = context.get_discrete_state(self._stats_index).get_value()
        return {name: int(stats[i]) for i, name in enumerate(STATUS_NAMES)}

    def mean_height_error(self, context) -> float:
        """The mean height (m) of the item top faces seen above the known
        grasp height (nan before any): the extrinsics check's figure."""
        stats = context.get_discrete_state(self._stats_index).get_value()
        n = stats[_COUNTS + 1]
        return float(stats[_COUNTS] / n) if n else float("nan")

    def _calc_status(self, context, output) -> None:
        stats = context.get_discrete_state(self._stats_index).get_value()
        output.SetFromVector([stats[_COUNTS + 2]])


class CameraPictures(LeafSystem):
    """Keeps a picture of what the camera saw every ``period`` seconds: the
    colour image with the target's detections drawn (a publish event;
    pictures are kept in the order taken, by ``pictures()``).

    .. pydrake_system::

        name: CameraPictures
        input_ports:
        - color_image
        - depth_image
        - target_index
        - carried (optional)

    Args:
        finder: the detection's parameters (the camera's).
        period: seconds between pictures (> 0).
    """

    __slots__ = ()

    def __init__(self, finder: ItemFinder, period: float):
        super().__init__()
        self._finder = finder
        self._pictures: list[tuple[float, np.ndarray]] = []
        self._inputs = _DetectorInputs(self)
        self.DeclarePeriodicPublishEvent(
            period_sec=period, offset_sec=0.0, publish=weak_method(self._take)
        )

    def pictures(self) -> list[tuple[float, np.ndarray]]:
        """(time, RGB image with the detections drawn), in time order."""
        return list(self._pictures)

    def _take(self, context) -> None:
        target, rgb, status, _, found = self._inputs.find(context, self._finder)
        caption = f"t={context.get_time():.1f}s item {target}: {STATUS_NAMES[status]}"
        self._pictures.append(
            (context.get_time(), item_detector.draw(rgb, found, caption))
        )
