"""What the rendered camera saw, as one image a user opens: up to
``MAX_PICTURES`` of the run's kept frames (``CameraPictures``), evenly
spread over the run, each with the target's detections drawn and its
time and status in the caption, tiled four across."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from hjb_drake.apps.warehouse.item_detector import contact_sheet, pick_evenly
from hjb_drake.output_files import write_atomically

# A sheet of 4 x 3 frames: 1286 x 724 px at the scenes' 320 x 240.
MAX_PICTURES = 12


def takes_pictures(scenario) -> bool:
    """Whether a run of `scenario` keeps the rendered camera's frames."""
    return (
        scenario.use_camera
        and scenario.camera_kind == "rendered"
        and scenario.rendered_camera.picture_period > 0
    )


def write_camera_pictures(
    pictures: list[tuple[float, np.ndarray]], path, max_pictures: int = MAX_PICTURES
) -> Path:
    """Writes the contact sheet of `pictures` ((time, RGB image) pairs) to
    `path` (PNG), atomically; returns the path."""
    frames = [image for _, image in pick_evenly(pictures, max_pictures)]
    sheet = contact_sheet(frames, columns=min(4, len(frames)))
    bgr = cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR)

    def write(temporary: Path) -> None:
        if not cv2.imwrite(str(temporary), bgr):
            raise OSError(f"cannot write {path}")

    return write_atomically(path, write)
