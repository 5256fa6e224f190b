"""Running a warehouse scenario: simulate, then count what was picked,
placed and skipped, and how long and how close it came."""

from __future__ import annotations

import math
import warnings
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.framework import EventStatus

from hjb_drake.apps.episode import metrics
from hjb_drake.apps.warehouse.diagram import (
    CLEARANCE_CUTOFF,
    WarehouseDiagram,
    build_warehouse_diagram,
    start_positions,
)
from hjb_drake.apps.warehouse.item_detector import SEEN
from hjb_drake.apps.warehouse.pick_place import ItemRecord, phase_code
from hjb_drake.apps.warehouse.rendered_camera import (
    RenderedItemCamera,
    sensor_config,
)
from hjb_drake.apps.warehouse.scenario import (
    WarehouseScenario,
    validate_warehouse_scenario,
)
from hjb_drake.sim.logs import StepLogs
from hjb_drake.sim.loop import random_seed
from hjb_drake.sim.run import simulate


@dataclass
class WarehouseResult:
    """One warehouse run: what happened to every item, and the logs."""

    scenario: WarehouseScenario
    num_items: int
    records: list[ItemRecord]
    # Items that entered the reachable window (the conveyor) or were on the
    # table, by the end of the run.
    num_seen: int
    # Logs at the control period (row k: time k·T).
    times: np.ndarray
    phase: np.ndarray
    target_index: np.ndarray
    pose_error: np.ndarray
    velocity_command: np.ndarray
    q: np.ndarray
    clearance: np.ndarray
    true_item_position: np.ndarray
    # 1 while the source's next item is in the camera's view.
    in_view: np.ndarray
    estimated_item_position: np.ndarray | None
    stale: np.ndarray | None
    # The rendered camera's newest frame status at each step (an index of
    # item_detector.STATUS_NAMES; None with another camera).
    frame_status: np.ndarray | None
    velocity_limits: np.ndarray
    wall_time: float
    # Where Ctrl-C stopped the run, s (None: it ran to the end).
    interrupted_at: float | None = None
    # What perceived the items, one line (which camera, its frames).
    camera_line: str = ""
    # The rendered camera's frames by status (item_detector.STATUS_NAMES).
    frame_counts: dict[str, int] | None = None
    # What the camera saw: (time, RGB image with the detections drawn).
    pictures: list = field(default_factory=list)

    @property
    def placed(self) -> list[ItemRecord]:
        return [r for r in self.records if r.outcome == "placed"]

    @property
    def picked(self) -> list[ItemRecord]:
        return [r for r in self.records if math.isfinite(r.grasped)]

    @property
    def skipped(self) -> list[ItemRecord]:
        return [r for r in self.records if r.outcome == "skipped"]

    @property
    def skip_reasons(self) -> Counter:
        return Counter(r.reason for r in self.skipped)

    @property
    def cycle_times(self) -> np.ndarray:
        """Per placed item, from starting on it to placing it, s."""
        return np.array([r.cycle_time for r in self.placed])

    @property
    def finished(self) -> bool:
        """Every item placed or skipped before the run ended."""
        return len(self.records) == self.num_items

    @property
    def min_clearance(self) -> float:
        """The arm's smallest clearance to the scene, m (capped at the
        observer's cut-off)."""
        return float(self.clearance.min()) if self.clearance.size else math.inf

    @property
    def collided(self) -> bool:
        return bool(self.min_clearance < 0.0)

    @property
    def peak_velocity_ratio(self) -> float:
        return metrics.peak_velocity_ratio(self.velocity_command, self.velocity_limits)

    def estimate_errors(self) -> tuple[np.ndarray, np.ndarray]:
        """(times, ‖p̂ − p‖ in m) of the camera + filter's estimate of the
        item in view, at the steps where it is that item's estimate: in
        view and not stale, and a measurement of it has arrived since the
        source moved on to it (until then the filter still holds the last
        item), until it is grasped. With the rendered camera, a frame that measured it (status
        ``seen``) delivered ``latency`` later; steps coasting between such
        frames (the arm hiding the item) count. Empty without a camera."""
        if self.estimated_item_position is None:
            return np.zeros(0), np.zeros(0)
        error = np.linalg.norm(
            self.estimated_item_position - self.true_item_position, axis=1
        )
        rate_hz, latency = self.scenario.camera_timing()
        switch = np.concatenate([[True], np.diff(self.target_index) != 0])
        last_switch = np.maximum.accumulate(np.where(switch, self.times, -np.inf))
        if self.frame_status is not None:
            seen = self.frame_status == SEEN
            arrived = np.where(seen, self.times + latency, -np.inf)
            # The newest measured frame delivered by each step.
            order = np.searchsorted(self.times, arrived[seen], side="left")
            delivered = np.full(self.times.shape, -np.inf)
            np.maximum.at(
                delivered, np.minimum(order, len(self.times) - 1), self.times[seen]
            )
            newest = np.maximum.accumulate(delivered)
            same_item = newest > last_switch
        else:
            # Every in-view frame measures: the first arrives within a frame
            # and the latency of the switch.
            same_item = self.times - last_switch >= latency + 1.5 / rate_hz
        # (Once grasped the item rides in the cup: its estimate is done.)
        before_grasp = np.isin(
            self.phase,
            [phase_code(p) for p in ("wait", "approach", "descend", "reacquire")],
        )
        fresh = (self.stale < 0.5) & (self.in_view > 0.5) & same_item & before_grasp
        return self.times[fresh], error[fresh]

    def approach_errors(self) -> list[tuple[int, np.ndarray, np.ndarray]]:
        """Per item worked on: (index, time since the approach began,
        position tracking error ‖e_p‖) over its approach and descent."""
        picking = np.isin(
            self.phase, [phase_code(p) for p in ("approach", "descend", "reacquire")]
        )
        out = []
        for record in self.records:
            if not math.isfinite(record.started):
                continue
            end = record.grasped if math.isfinite(record.grasped) else record.ended
            mask = picking & (self.times >= record.started) & (self.times <= end)
            if mask.any():
                out.append(
                    (
                        record.index,
                        self.times[mask] - record.started,
                        np.linalg.norm(self.pose_error[mask, :3], axis=1),
                    )
                )
        return out

    def summary(self) -> str:
        """A few lines a person reads at the end of a run."""
        cycle = self.cycle_times
        lines = [
            f"{self.scenario.name}: {self.num_items} items, {self.num_seen} seen, "
            f"{len(self.picked)} picked, {len(self.placed)} placed, "
            f"{len(self.skipped)} skipped"
            + (
                ""
                if self.finished
                else f", {self.num_items - len(self.records)} not reached"
            ),
        ]
        if self.interrupted_at is not None:
            lines.append(
                f"interrupted (Ctrl-C) at t = {self.interrupted_at:.2f} s of "
                f"{self.scenario.duration:g} s"
            )
        if self.camera_line:
            lines.append(f"  {self.camera_line}")
        for reason, count in self.skip_reasons.items():
            lines.append(f"  skipped ×{count}: {reason}")
        if cycle.size:
            lines.append(
                f"  cycle time per item: mean {cycle.mean():.2f} s, "
                f"min {cycle.min():.2f} s, max {cycle.max():.2f} s"
            )
        clearance = self.min_clearance
        shown = (
            f">= {CLEARANCE_CUTOFF:.2f} m"
            if clearance >= CLEARANCE_CUTOFF
            else f"{100 * clearance:+.1f} cm"
        )
        lines.append(
            f"  min clearance to the scene {shown}"
            + (" (COLLISION)" if self.collided else "")
            + f"; peak |u|/limit {self.peak_velocity_ratio:.2f}; "
            f"simulated {self.times[-1]:.1f} s in {self.wall_time:.1f} s wall"
        )
        return "\n".join(lines)


def _done_monitor(warehouse: WarehouseDiagram):
    supervisor = warehouse.supervisor

    def monitor(root_context):
        state = supervisor.state(supervisor.GetMyContextFromRoot(root_context))
        if state.phase == "done":
            return EventStatus.ReachedTermination(supervisor, "every item done")
        return EventStatus.Succeeded()

    return monitor


def run_warehouse(
    scenario: WarehouseScenario,
    *,
    meshcat: Meshcat | None = None,
    stop_when_done: bool = True,
    progress: bool = False,
) -> WarehouseResult:
    """Simulates a warehouse scenario for ``scenario.duration`` seconds (or
    until every item is placed or skipped) and collects the result. With a
    `meshcat`, the run is recorded and published (keep it with
    ``hjb_drake.sim.viz.write_html_replay``). The scenario is validated
    first, however it was built (``ScenarioError`` naming the field)."""
    validate_warehouse_scenario(scenario)
    warehouse = build_warehouse_diagram(scenario, meshcat=meshcat)
    simulator, wall_time, interrupted_at, _ = simulate(
        warehouse.diagram,
        warehouse.station,
        start_positions(scenario),
        duration=scenario.duration,
        period=scenario.control_period,
        random_seed=random_seed(scenario.plant, scenario.faults, scenario.random_seed),
        monitor=_done_monitor(warehouse) if stop_when_done else None,
        meshcat=meshcat,
        progress=progress,
        controller=warehouse.controller,
    )
    result = _collect(warehouse, simulator.get_context(), scenario, wall_time)
    result.interrupted_at = interrupted_at
    return result


def _camera_report(warehouse: WarehouseDiagram, context, scenario):
    """(the summary's camera line, frame counts or None); warns when the
    rendered camera's view contradicts the scenario's camera pose."""
    if not scenario.use_camera:
        return "camera: none (the supervisor is given the true item poses)", None
    camera = warehouse.camera
    if not isinstance(camera, RenderedItemCamera):
        c = scenario.camera
        line = (
            f"camera: pose_noise (true pose + {1000 * c.position_noise_std:g} mm "
            f"noise, {c.rate_hz:g} Hz, {1000 * c.latency:g} ms late; nothing "
            "rendered)"
        )
        return line, None
    camera_context = camera.GetMyContextFromRoot(context)
    counts = camera.frame_counts(camera_context)
    sensor = sensor_config(scenario.rendered_camera, scenario.scene)
    shown = ", ".join(f"{n} {name}" for name, n in counts.items() if n)
    height = camera.mean_height_error(camera_context)
    line = (
        f"camera: rendered (RgbdSensor {sensor.width}x{sensor.height} at "
        f"{sensor.fps:g} Hz, {1000 * sensor.output_delay:g} ms late, "
        f"RenderEngineVtk; OpenCV colour + depth detector): "
        f"{sum(counts.values())} frames: {shown}"
    )
    off = counts["off the known surface height"]
    if off:
        message = (
            f"the rendered camera saw the item's top face {1000 * height:+.0f} mm "
            f"off its known height in {off} frames (no measurement from them): "
            "the camera is not where rendered_camera.sensor.X_PB says"
        )
        warnings.warn(message, stacklevel=2)
        line += f"; CAMERA POSE WRONG? {message}"
    return line, counts


def _num_seen(warehouse: WarehouseDiagram, scenario, t_end: float) -> int:
    if scenario.scene == "table":
        return len(scenario.table.items)
    belt = warehouse.source.belt
    window_start = scenario.conveyor.reach_window[0]
    return sum(
        1
        for i in range(scenario.conveyor.max_items)
        if belt.arc_length(i, t_end) >= window_start
    )


def _collect(warehouse: WarehouseDiagram, context, scenario, wall_time):
    supervisor = warehouse.supervisor
    state = supervisor.state(supervisor.GetMyContextFromRoot(context))
    logs = StepLogs(warehouse.loggers, context)
    times = logs.times
    now, after = logs.at, logs.computed
    n = warehouse.kinematics.num_positions
    estimated = stale = None
    if "estimated_item_pose" in warehouse.loggers:
        estimated = now("estimated_item_pose")[:, :3]
        stale = now("item_stale")[:, 0]
    frame_status = None
    if "camera_frame_status" in warehouse.loggers:
        frame_status = now("camera_frame_status")[:, 0].astype(int)
    camera_line, frame_counts = _camera_report(warehouse, context, scenario)
    return WarehouseResult(
        camera_line=camera_line,
        frame_counts=frame_counts,
        pictures=warehouse.pictures.pictures() if warehouse.pictures else [],
        scenario=scenario,
        num_items=warehouse.supervisor.plan.num_items,
        records=sorted(state.records, key=lambda r: r.index),
        num_seen=_num_seen(warehouse, scenario, logs.end_time),
        times=times,
        phase=after("phase")[:, 0].astype(int),
        target_index=now("target_index")[:, 0].astype(int),
        pose_error=after("pose_error"),
        velocity_command=after("velocity_command"),
        q=now("estimated_state")[:, :n],
        clearance=now("arm_clearance")[:, 0],
        true_item_position=now("true_item_pose")[:, :3],
        in_view=now("in_view")[:, 0],
        estimated_item_position=estimated,
        stale=stale,
        frame_status=frame_status,
        velocity_limits=warehouse.kinematics.velocity_limits(),
        wall_time=wall_time,
    )
