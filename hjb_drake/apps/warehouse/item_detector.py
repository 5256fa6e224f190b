"""Finding the warehouse items in a rendered colour and depth image, with
OpenCV: colour segmentation, then depth back-projection into the world.

Each item's box is painted one of ``ITEM_COLORS`` (item i: colour i mod 5,
saturated hues none of the scene's objects has), so the target item is the
blob of its colour. Its pixels are back-projected through the depth image
and the camera's (believed) pose into W; the points of its top face (within
``top_band`` of the highest) give the grasp point (the centre of their
minimum-area rectangle in W x-y, at their median height) and the yaw (the
rectangle's angle). A blob whose top face is smaller than the item's
footprint (the arm hides part of it) gives no measurement: a partial face
would pull the centre towards what is still seen.

Why colours and depth, not a fiducial: at the warehouse cameras' 320x240
and about 1 m, an item's 6 cm top face spans 15-20 pixels, 3 pixels a cell
of a 4x4 ArUco marker with its border, below what marker decoding and PnP
corners need to be reliable; a saturated hue is found at any size, and the
depth image gives the position directly (no scale from the marker's size).

Nothing here knows about Drake systems: arrays in, detections out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

# The items' colours (RGB in [0, 1]), item i painted ITEM_COLORS[i % 5]:
# yellow, green, cyan, violet, magenta (the scenes hold red, orange, tan,
# blue and greys).
ITEM_COLORS = (
    (0.95, 0.85, 0.10),
    (0.15, 0.80, 0.20),
    (0.10, 0.80, 0.85),
    (0.55, 0.25, 0.90),
    (0.90, 0.15, 0.75),
)

# Why a frame gave no measurement (or did): the detector's status codes.
SEEN, NOT_IN_VIEW, OCCLUDED, AMBIGUOUS, OFF_SURFACE, LOST, CARRIED = range(7)
STATUS_NAMES = (
    "seen",
    "not in view",
    "occluded",
    "ambiguous",
    "off the known surface height",
    "frame lost",
    "in the cup",
)


def item_color(index: int) -> tuple[float, float, float]:
    """The colour item `index` is painted (RGB in [0, 1])."""
    return ITEM_COLORS[index % len(ITEM_COLORS)]


@dataclass(frozen=True)
class Intrinsics:
    """A pinhole camera: image size (px), focal lengths and centre (px)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float


@dataclass(frozen=True)
class DetectionSettings:
    """What the detector is told about the scene and how strict it is."""

    # The items' footprint (x, y), m.
    footprint: tuple[float, float]
    # Where items are picked from: ((x_min, x_max), (y_min, y_max)) in W, m.
    pick_region: tuple[tuple[float, float], tuple[float, float]]
    # The items' grasp height (their top face) in W, m.
    grasp_height: float
    # A hue within this of the item's (deg) is the item's colour.
    hue_tolerance_deg: float = 12.0
    # Lowest saturation and value (0..1) of an item's pixel.
    min_saturation: float = 0.45
    min_value: float = 0.12
    # Fewest pixels of a blob.
    min_pixels: int = 12
    # Points this close (m) below the blob's highest are its top face.
    top_band: float = 0.01
    # A top face shorter than the footprint by more than this (m, each side
    # of the rectangle) is partly hidden: no measurement.
    footprint_tolerance: float = 0.008
    # A top face farther than this (m) from the known grasp height means the
    # camera is not where the scenario says: reported, no measurement.
    surface_tolerance: float = 0.015


@dataclass(frozen=True)
class Detection:
    """One blob of the wanted colour, where it is and what became of it."""

    status: int
    # Grasp point (centre of the top face) in W, m; yaw about W z, rad, in
    # [-pi/4, pi/4) (a square footprint: a quarter turn looks the same).
    position: np.ndarray
    yaw: float
    # Measured top-face size (m) and its height above the known one (m).
    size: tuple[float, float]
    height_error: float
    # Bounding box in the image (x, y, w, h), px, and its pixel count.
    box: tuple[int, int, int, int]
    pixels: int


def _hue_mask(rgb: np.ndarray, color, settings: DetectionSettings) -> np.ndarray:
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    target = cv2.cvtColor(
        np.uint8([[np.round(255 * np.asarray(color))]]), cv2.COLOR_RGB2HSV
    )[0, 0]
    # OpenCV's 8-bit hue is degrees / 2.
    difference = np.abs(hsv[..., 0].astype(np.int16) - int(target[0]))
    difference = np.minimum(difference, 180 - difference)
    mask = (
        (difference <= settings.hue_tolerance_deg / 2.0)
        & (hsv[..., 1] >= 255 * settings.min_saturation)
        & (hsv[..., 2] >= 255 * settings.min_value)
    )
    # (Not eroded: that would take the top face's far rim and not its near
    # one, which borders the item's own front face. A rim pixel whose depth
    # is the background's is left out of the top face by its height.)
    return mask.astype(np.uint8)


def back_project(
    us: np.ndarray, vs: np.ndarray, depth: np.ndarray, K: Intrinsics, X_WC
) -> np.ndarray:
    """The points (N, 3) in W of pixels (us, vs) at their depth (Drake's
    camera frame: z forward, x right, y down, pixel (cx, cy) on the axis;
    X_WC a 4x4 matrix)."""
    z = depth[vs, us].astype(float)
    p_C = np.stack([(us + 0.5 - K.cx) * z / K.fx, (vs + 0.5 - K.cy) * z / K.fy, z])
    return (X_WC[:3, :3] @ p_C).T + X_WC[:3, 3]


def _inside(position, region) -> bool:
    (x0, x1), (y0, y1) = region
    return bool(x0 <= position[0] <= x1 and y0 <= position[1] <= y1)


def detect(
    rgb: np.ndarray,
    depth: np.ndarray,
    color,
    K: Intrinsics,
    X_WC: np.ndarray,
    settings: DetectionSettings,
) -> list[Detection]:
    """Every blob of `color` in the image whose top face lies in the pick
    region, each with its status (SEEN, OCCLUDED or OFF_SURFACE).

    Args:
        rgb: (H, W, 3) uint8 colour image.
        depth: (H, W) depth, m (inf or nan where nothing is).
        color: the wanted item's colour, RGB in [0, 1].
        K: the camera's intrinsics.
        X_WC: the camera's pose in W as the detector believes it (4x4).
        settings: the scene's facts and the thresholds.
    """
    mask = _hue_mask(rgb, color, settings)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    finite = np.isfinite(depth)
    found = []
    for label in range(1, count):
        x, y, w, h, area = (int(v) for v in stats[label])
        if area < settings.min_pixels:
            continue
        vs, us = np.nonzero((labels == label) & finite)
        if len(us) < settings.min_pixels:
            continue
        points = back_project(us, vs, depth, K, X_WC)
        top_z = float(np.percentile(points[:, 2], 80))
        top = points[np.abs(points[:, 2] - top_z) <= settings.top_band]
        if len(top) < 3:
            continue
        (cx, cy), (a, b), angle = cv2.minAreaRect(
            (1000.0 * top[:, :2]).astype(np.float32)
        )
        position = np.array([cx / 1000.0, cy / 1000.0, float(np.median(top[:, 2]))])
        if not _inside(position, settings.pick_region):
            continue
        # (The rectangle's edge direction: a rim pixel tips it by up to
        # about 3 deg at these sizes.)
        yaw = (math.radians(angle) + math.pi / 4) % (math.pi / 2) - math.pi / 4
        size = (a / 1000.0, b / 1000.0)
        height_error = float(position[2] - settings.grasp_height)
        short = min(settings.footprint) - settings.footprint_tolerance
        if abs(height_error) > settings.surface_tolerance:
            status = OFF_SURFACE
        elif min(size) < short:
            status = OCCLUDED
        else:
            status = SEEN
        found.append(
            Detection(status, position, yaw, size, height_error, (x, y, w, h), area)
        )
    return found


def choose(detections: list[Detection]) -> tuple[int, Detection | None]:
    """The frame's outcome for the target: (status, the detection measured
    or None). One fully seen blob is a measurement; two are ambiguous; a
    hidden or off-surface one says why there is none."""
    seen = [d for d in detections if d.status == SEEN]
    if len(seen) == 1:
        return SEEN, seen[0]
    if len(seen) > 1:
        return AMBIGUOUS, None
    if any(d.status == OFF_SURFACE for d in detections):
        return OFF_SURFACE, None
    if detections:
        return OCCLUDED, None
    return NOT_IN_VIEW, None


def draw(rgb: np.ndarray, detections: list[Detection], caption: str = "") -> np.ndarray:
    """A copy of the image with each detection's box (green: measured,
    orange: hidden, red: off surface), its status and a caption."""
    out = np.ascontiguousarray(rgb[..., :3]).copy()
    colors = {SEEN: (40, 220, 40), OCCLUDED: (255, 150, 0), OFF_SURFACE: (230, 30, 30)}
    for d in detections:
        x, y, w, h = d.box
        color = colors.get(d.status, (255, 255, 255))
        cv2.rectangle(out, (x - 1, y - 1), (x + w, y + h), color, 1)
        label = STATUS_NAMES[d.status] if d.status != SEEN else "item"
        cv2.putText(
            out, label, (x, max(y - 3, 8)), cv2.FONT_HERSHEY_PLAIN, 0.8, color, 1
        )
    if caption:
        cv2.putText(
            out,
            caption,
            (4, out.shape[0] - 5),
            cv2.FONT_HERSHEY_PLAIN,
            0.8,
            (255, 255, 255),
            1,
        )
    return out


def contact_sheet(frames: list[np.ndarray], columns: int = 4) -> np.ndarray:
    """The frames (same size, RGB) tiled `columns` across, 2 px apart."""
    if not frames:
        raise ValueError("no frames for a contact sheet")
    h, w = frames[0].shape[:2]
    rows = math.ceil(len(frames) / columns)
    sheet = np.full((rows * (h + 2) - 2, columns * (w + 2) - 2, 3), 30, np.uint8)
    for i, frame in enumerate(frames):
        r, c = divmod(i, columns)
        sheet[r * (h + 2) : r * (h + 2) + h, c * (w + 2) : c * (w + 2) + w] = frame
    return sheet


def pick_evenly(items: list, count: int) -> list:
    """At most `count` of `items`, evenly spread, the first and last kept."""
    if len(items) <= count:
        return list(items)
    if count == 1:
        return [items[0]]
    step = (len(items) - 1) / (count - 1)
    return [items[round(i * step)] for i in range(count)]
