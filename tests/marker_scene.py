"""Synthetic camera images of ArUco markers at known poses, for the marker device tests.

Each marker (with a one-cell white quiet zone) is warped into a supersampled image with the
exact pinhole homography of its pose, then box-filtered down, so an edge lands where a real
sensor pixel would integrate it. Lens distortion is applied afterwards by resampling.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import cv2
import numpy as np

from mjteleop.devices.marker.calibration import Calibration
from mjteleop.devices.marker.opencv import undistort_points

DICTIONARY = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
CELLS = 6  # 4x4 data bits plus the black border


def rotation(rotvec) -> np.ndarray:
    """Rotation matrix from a rotation vector (rad)."""
    return cv2.Rodrigues(np.asarray(rotvec, dtype=float))[0]


def rotvec(matrix: np.ndarray) -> np.ndarray:
    """Rotation vector (rad) of a rotation matrix."""
    return cv2.Rodrigues(np.asarray(matrix, dtype=float))[0].ravel()


# A marker facing the camera squarely: its z axis points back at the lens.
FACING = rotation([np.pi, 0.0, 0.0])


@dataclass(frozen=True)
class Camera:
    """A pinhole camera with square pixels and its principal point at the image centre."""

    width: int = 640
    height: int = 480
    f: float = 600.0
    distortion: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)

    @property
    def matrix(self) -> np.ndarray:
        return np.array(
            [[self.f, 0.0, (self.width - 1) / 2], [0.0, self.f, (self.height - 1) / 2], [0.0, 0.0, 1.0]]
        )

    def calibration(self, **overrides) -> Calibration:
        """The calibration a perfect calibration of this camera would give."""
        values = dict(
            width=self.width,
            height=self.height,
            fx=self.f,
            fy=self.f,
            cx=(self.width - 1) / 2,
            cy=(self.height - 1) / 2,
            distortion=self.distortion,
        )
        values.update(overrides)
        return Calibration(**values)


@dataclass(frozen=True)
class Marker:
    """A printed marker: id, pose in the camera frame and side of its black square (m)."""

    marker_id: int
    position: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: FACING)
    length: float = 0.04


@lru_cache(maxsize=64)
def _canvas(marker_id: int, cell: int) -> np.ndarray:
    """The marker image with its quiet zone, ``cell`` pixels per cell, as float32."""
    side = CELLS * cell
    canvas = np.full((side + 2 * cell, side + 2 * cell), 255, np.uint8)
    canvas[cell : cell + side, cell : cell + side] = cv2.aruco.generateImageMarker(DICTIONARY, marker_id, side, borderBits=1)
    return canvas.astype(np.float32)


@lru_cache(maxsize=8)
def _background(width: int, height: int) -> np.ndarray:
    """A smooth grey texture so the markers are not on a blank wall (read-only)."""
    rng = np.random.default_rng(12345)
    coarse = rng.uniform(70.0, 190.0, (height // 40 + 2, width // 40 + 2)).astype(np.float32)
    texture = cv2.resize(coarse, (width, height), interpolation=cv2.INTER_CUBIC)
    texture.setflags(write=False)
    return texture


def render(
    camera: Camera,
    markers: list[Marker],
    noise: float = 0.0,
    seed: int = 0,
    supersample: int = 4,
) -> np.ndarray:
    """A BGR uint8 image of ``markers`` seen by ``camera``, with Gaussian noise of ``noise`` levels.

    The noise is drawn per pixel from ``seed``, as from a monochrome sensor.
    """
    k = supersample
    width, height = camera.width * k, camera.height * k
    to_super = np.array([[k, 0.0, (k - 1) / 2], [0.0, k, (k - 1) / 2], [0.0, 0.0, 1.0]])
    matrix = to_super @ camera.matrix
    image = _background(width, height).copy()
    for marker in markers:
        quiet = marker.length * (CELLS + 2) / CELLS / 2
        outline = np.array([[-quiet, quiet, 0], [quiet, quiet, 0], [quiet, -quiet, 0], [-quiet, -quiet, 0]])
        points = (marker.rotation @ outline.T).T + marker.position
        if (points[:, 2] <= 0.01).any():
            continue
        pixels = (matrix @ points.T).T
        pixels = pixels[:, :2] / pixels[:, 2:]
        # A canvas about as fine as the supersampled image, so the warp neither aliases nor blurs.
        side = max(np.linalg.norm(np.roll(pixels, -1, axis=0) - pixels, axis=1))
        cell = int(np.clip(round(side / (CELLS + 2)), 4, 200))
        canvas = _canvas(marker.marker_id, cell)
        x0, y0 = np.floor(pixels.min(axis=0)).astype(int) - 2
        x1, y1 = np.ceil(pixels.max(axis=0)).astype(int) + 2
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, width), min(y1, height)
        if x1 <= x0 or y1 <= y0:
            continue
        pixel_per_metre = CELLS * cell / marker.length
        centre = canvas.shape[0] / 2 - 0.5
        metric_to_canvas = np.array([[pixel_per_metre, 0, centre], [0, -pixel_per_metre, centre], [0, 0, 1.0]])
        plane = np.column_stack([marker.rotation[:, 0], marker.rotation[:, 1], marker.position])
        homography = np.array([[1, 0, -x0], [0, 1, -y0], [0, 0, 1.0]]) @ matrix @ plane @ np.linalg.inv(metric_to_canvas)
        size = (x1 - x0, y1 - y0)
        warped = cv2.warpPerspective(canvas, homography, size, flags=cv2.INTER_LINEAR, borderValue=0)
        mask = cv2.warpPerspective(np.ones_like(canvas), homography, size, flags=cv2.INTER_LINEAR, borderValue=0)
        roi = image[y0:y1, x0:x1]
        roi += mask * (warped - roi)
    image = cv2.resize(image, (camera.width, camera.height), interpolation=cv2.INTER_AREA)
    if any(camera.distortion):
        image = _distort(image, camera)
    if noise:
        image += np.random.default_rng(seed).standard_normal(image.shape, dtype=np.float32) * np.float32(noise)
    image += np.float32(0.5)
    np.clip(image, 0.0, 255.0, out=image)
    return cv2.cvtColor(image.astype(np.uint8), cv2.COLOR_GRAY2BGR)


def _distort(image: np.ndarray, camera: Camera) -> np.ndarray:
    """Resample an ideal pinhole image as the lens with ``camera.distortion`` would form it."""
    ys, xs = np.mgrid[0 : camera.height, 0 : camera.width].astype(np.float32)
    grid = np.stack([xs.ravel(), ys.ravel()], axis=1).reshape(-1, 1, 2)
    ideal = undistort_points(grid, camera.matrix, np.asarray(camera.distortion)).reshape(camera.height, camera.width, 2)
    return cv2.remap(image, ideal[..., 0], ideal[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def corners(camera: Camera, marker: Marker) -> np.ndarray:
    """The true (distorted) pixel positions of a marker's four corners."""
    half = marker.length / 2
    square = np.array([[-half, half, 0], [half, half, 0], [half, -half, 0], [-half, -half, 0]])
    pixels, _ = cv2.projectPoints(
        square, cv2.Rodrigues(marker.rotation)[0], marker.position, camera.matrix, np.asarray(camera.distortion)
    )
    return pixels.reshape(4, 2)


# How the test tool is held: facing the lens, turned 20 degrees so its pose is unambiguous.
HELD = rotation([np.radians(20.0), np.radians(-10.0), 0.0]) @ FACING


def tool(position, turn: np.ndarray = HELD, gap: float = 0.09) -> list[Marker]:
    """The handheld tool: a 50 mm marker (id 0) above two 30 mm jaw markers (ids 1, 2) ``gap`` apart."""
    position = np.asarray(position, dtype=float)
    across, up = turn[:, 0], turn[:, 1]
    jaws = position - 0.065 * up
    return [
        Marker(0, position, turn, 0.05),
        Marker(1, jaws - across * gap / 2, turn, 0.03),
        Marker(2, jaws + across * gap / 2, turn, 0.03),
    ]
