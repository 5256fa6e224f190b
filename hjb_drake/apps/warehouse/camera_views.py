"""Single rendered frames of a warehouse scenario, posed by hand: the arm
at a joint configuration or hovering over a point, the belt at a time;
what the rendered camera sees then and what its detector finds. For the
tests on real rendered images and the camera benchmark
(``hjb_drake.benchmark.drivers.camera``); runs use the diagram as built.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from hjb_drake.apps.warehouse.diagram import (
    WarehouseDiagram,
    build_warehouse_diagram,
    start_positions,
)
from hjb_drake.apps.warehouse.item_geometry import FIRST_ITEM_LABEL
from hjb_drake.apps.warehouse.pick_place import orientation_error_deg
from hjb_drake.apps.warehouse.rendered_camera import RenderedItemCamera, rotation_of
from hjb_drake.apps.warehouse.scenario import (
    WarehouseScenario,
    validate_warehouse_scenario,
)
from hjb_drake.apps.warehouse.scene import DOWNWARD_QUATERNION_WXYZ
from hjb_drake.model.analytic_ik import UrArmIk


@dataclass
class Frame:
    """One rendered frame and what the detector made of it."""

    rgb: np.ndarray
    depth: np.ndarray
    label: np.ndarray
    status: int
    # The measured grasp pose (7) or None; every blob of the target's colour.
    pose: np.ndarray | None
    detections: list
    # Wall time of the colour and depth renders, and of the detection, s.
    render_seconds: float
    detect_seconds: float

    def visible_fraction(self, index: int, full_pixels: int) -> float:
        """The share of item `index`'s pixels in the label image, against
        its count unoccluded (`full_pixels`)."""
        seen = int(np.count_nonzero(self.label == FIRST_ITEM_LABEL + index))
        return seen / full_pixels if full_pixels else 0.0


def measurement_errors(
    pose, true_position, grasp_quaternion_wxyz
) -> tuple[float, float]:
    """A measured grasp pose's (7) errors against the truth: position (m)
    and orientation (deg, against the scene's grasp orientation)."""
    return (
        float(np.linalg.norm(np.asarray(pose[:3]) - np.asarray(true_position))),
        orientation_error_deg(
            rotation_of(pose[3:]).matrix(),
            rotation_of(grasp_quaternion_wxyz).matrix(),
        ),
    )


class CameraView:
    """A built warehouse diagram (rendered camera) and one context of it.

    Args:
        scenario: a warehouse scenario with ``camera_kind: rendered``
            (pictures off: frames are taken by hand here).
    """

    def __init__(self, scenario: WarehouseScenario):
        if not scenario.use_camera or scenario.camera_kind != "rendered":
            raise ValueError("a CameraView needs the rendered camera")
        # (A copy: the caller's scenario keeps its pictures.)
        scenario = replace(
            scenario,
            rendered_camera=replace(scenario.rendered_camera, picture_period=0.0),
        )
        validate_warehouse_scenario(scenario)
        self.scenario = scenario
        self.warehouse: WarehouseDiagram = build_warehouse_diagram(scenario)
        self.context = self.warehouse.diagram.CreateDefaultContext()
        self._ik = UrArmIk.from_kinematics(self.warehouse.kinematics)
        self.pose_arm(start_positions(scenario))

    @property
    def grasp_quaternion_wxyz(self):
        """The scene's grasp orientation (what a measurement's is held to)."""
        scenario = self.scenario
        section = scenario.table if scenario.scene == "table" else scenario.conveyor
        return section.grasp_quaternion_wxyz

    @property
    def camera(self) -> RenderedItemCamera:
        return self.warehouse.camera

    def pose_arm(self, q) -> None:
        """Puts the arm at joint positions q."""
        self.warehouse.station.set_initial_positions(
            self.warehouse.diagram, self.context, q
        )

    def hover(self, point, height: float) -> None:
        """Puts the tool centre point `height` above `point` (W), pointing
        down, on the IK solution nearest the scene's start configuration."""
        X = np.concatenate(
            [np.asarray(point, float) + [0.0, 0.0, height], DOWNWARD_QUATERNION_WXYZ]
        )
        solution = self._ik.nearest(X, start_positions(self.scenario))
        if solution is None:
            raise ValueError(f"cannot hover {height} m over {list(point)}")
        self.pose_arm(solution.q)

    def set_time(self, t: float) -> None:
        """Moves the belt's items to where they are at t."""
        self.context.SetTime(float(t))

    def frame(self, target: int) -> Frame:
        """Renders the camera's images now and finds item `target` in them."""
        sensor = self.warehouse.sensor
        sensor_context = sensor.GetMyContextFromRoot(self.context)
        start = time.perf_counter()
        rgb = np.array(sensor.color_image_output_port().Eval(sensor_context).data)
        depth = np.array(
            sensor.depth_image_32F_output_port().Eval(sensor_context).data
        )[..., 0]
        rendered = time.perf_counter()
        finder = self.camera.finder
        status, chosen, found = finder.find(rgb[..., :3], depth, target)
        done = time.perf_counter()
        # (Not timed: the loop's camera renders no label image.)
        label = np.array(sensor.label_image_output_port().Eval(sensor_context).data)
        return Frame(
            rgb=rgb[..., :3],
            depth=depth,
            label=label[..., 0],
            status=status,
            pose=finder.pose(chosen) if chosen is not None else None,
            detections=found,
            render_seconds=rendered - start,
            detect_seconds=done - rendered,
        )
