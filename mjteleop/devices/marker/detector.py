"""ArUco marker poses from one camera image, accurate to a fraction of a millimetre at arm's length.

OpenCV finds the markers and their corners; the corners are then re-estimated from the four
edges (sub-pixel edge positions along each side, undistorted, fitted with a robust line and
intersected), because ``cornerSubPix`` pulls convex corners about 0.2 px inward, which at 0.6 m
is several millimetres of range. The pose comes from ``solvePnP`` with IPPE_SQUARE; of its two
solutions for a planar square the one consistent with the marker's previous pose is kept when
the image cannot tell them apart. Detections that reproject badly are dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjteleop.devices.marker.calibration import Calibration, CalibrationError
from mjteleop.devices.marker.opencv import require_cv2, undistort_points


@dataclass(frozen=True)
class MarkerPose:
    """One marker seen in one image, in the camera frame (x right, y down, z out of the lens).

    ``rotation`` columns are the marker's axes: x to its right, y up, z out of its printed face.
    ``corners`` are the refined, undistorted corner pixels (top-left first, clockwise).
    """

    marker_id: int
    position: np.ndarray
    rotation: np.ndarray
    corners: np.ndarray
    reprojection_error: float


class MarkerDetector:
    """Finds the markers of one dictionary and estimates each one's pose from its known size."""

    def __init__(
        self,
        calibration: Calibration,
        max_reprojection_error: float = 1.0,
        ambiguity_ratio: float = 2.0,
        ambiguity_margin: float = 0.2,
    ) -> None:
        self._cv2 = cv2 = require_cv2()
        dictionary_id = getattr(cv2.aruco, calibration.dictionary, None)
        if not calibration.dictionary.startswith("DICT_") or not isinstance(dictionary_id, int):
            raise CalibrationError(f"unknown ArUco dictionary {calibration.dictionary!r}")
        dictionary = cv2.aruco.getPredefinedDictionary(dictionary_id)
        parameters = cv2.aruco.DetectorParameters()
        parameters.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        self._aruco = cv2.aruco.ArucoDetector(dictionary, parameters)
        self._cells = dictionary.markerSize + 2  # data bits plus the one-cell black border
        self.calibration = calibration
        self.max_reprojection_error = max_reprojection_error
        # The two solutions are told apart only when their reprojection errors (px) differ by
        # more than this factor and margin; below that it is image noise.
        self.ambiguity_ratio = ambiguity_ratio
        self.ambiguity_margin = ambiguity_margin
        # Corners of a unit square in the marker's frame, in ArUco order; scaled per marker id.
        self._unit_square = np.array([[-0.5, 0.5, 0.0], [0.5, 0.5, 0.0], [0.5, -0.5, 0.0], [-0.5, -0.5, 0.0]])
        self._distortion = np.asarray(calibration.distortion, dtype=float)
        self._size: tuple[int, int] | None = None
        self._camera_matrix = np.eye(3)
        self._previous: dict[int, np.ndarray] = {}

    def reset(self) -> None:
        """Forget the previous poses used to resolve the planar ambiguity."""
        self._previous.clear()

    def detect(self, image: np.ndarray) -> dict[int, MarkerPose]:
        """Poses of every marker found in a BGR or grey ``image``, by id."""
        cv2 = self._cv2
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
        height, width = gray.shape
        if self._size != (width, height):
            self._size = (width, height)
            self._camera_matrix = self.calibration.camera_matrix(width, height)
        corners, ids, _ = self._aruco.detectMarkers(gray)
        poses: dict[int, MarkerPose] = {}
        if ids is None:
            self._previous.clear()
            return poses
        gray32 = gray.astype(np.float32)
        for quad, marker_id in zip(corners, ids.ravel().tolist()):
            refined = self._refine_corners(gray32, quad.reshape(4, 2).astype(float))
            if refined is None:
                continue
            pose = self._solve(marker_id, refined)
            if pose is not None:
                poses[marker_id] = pose
        self._previous = {marker_id: pose.rotation for marker_id, pose in poses.items()}
        return poses

    def _refine_corners(self, gray: np.ndarray, quad: np.ndarray) -> np.ndarray | None:
        """Undistorted corners from lines fitted to sub-pixel points on the four edges."""
        cv2 = self._cv2
        edges = np.roll(quad, -1, axis=0) - quad
        lengths = np.linalg.norm(edges, axis=1)
        directions = edges / lengths[:, None]
        normals = np.stack([directions[:, 1], -directions[:, 0]], axis=1)
        outward = np.sign(np.einsum("ij,ij->i", normals, quad - quad.mean(axis=0)))
        normals *= outward[:, None]
        # Profiles across each edge stay inside the one-cell black border and white quiet zone.
        step = 0.25
        reach = int(np.clip(0.4 * lengths.min() / self._cells, 1.0, 3.0) / step)
        offsets = step * np.arange(-reach, reach + 1)
        count = int(np.clip(lengths.min() * 0.7, 8, 200))
        fractions = np.linspace(0.15, 0.85, count)
        points = quad[:, None, :] + fractions[None, :, None] * edges[:, None, :]
        grid = points[:, :, None, :] + offsets[None, None, :, None] * normals[:, None, None, :]
        grid = grid.reshape(4 * count, offsets.size, 2).astype(np.float32)
        profiles = cv2.remap(gray, grid[..., 0], grid[..., 1], cv2.INTER_LINEAR)
        ends = 3
        dark = profiles[:, :ends].mean(axis=1)
        bright = profiles[:, -ends:].mean(axis=1)
        contrast = bright - dark
        valid = (contrast > 20.0).reshape(4, count)
        if (valid.sum(axis=1) < count // 2).any():
            return None
        # The bright part of a profile integrates to its length, whatever the blur, so the edge
        # sits that far in from the profile's outer end.
        level = (profiles - dark[:, None]) / np.maximum(contrast, 1.0)[:, None]
        bright_length = step * (level.sum(axis=1) - 0.5 * (level[:, 0] + level[:, -1]))
        shift = (offsets[-1] - bright_length).reshape(4, count, 1)
        edge_points = points + shift * normals[:, None, :]
        lines = []
        for side in range(4):
            selected = edge_points[side][valid[side]].reshape(-1, 1, 2)
            undistorted = undistort_points(selected, self._camera_matrix, self._distortion)
            vx, vy, x0, y0 = cv2.fitLine(undistorted, cv2.DIST_HUBER, 0, 0.01, 0.01).ravel()
            lines.append((np.array([x0, y0]), np.array([vx, vy])))
        refined = np.empty((4, 2))
        for corner in range(4):
            (p1, d1), (p2, d2) = lines[corner - 1], lines[corner]
            matrix = np.column_stack([d1, -d2])
            if abs(np.linalg.det(matrix)) < 1e-3:
                return None
            along = np.linalg.solve(matrix, p2 - p1)
            refined[corner] = p1 + along[0] * d1
        return refined

    def _solve(self, marker_id: int, corners: np.ndarray) -> MarkerPose | None:
        """Pose from undistorted corners, resolving the two-fold planar ambiguity."""
        cv2 = self._cv2
        count, rvecs, tvecs, errors = cv2.solvePnPGeneric(
            self._unit_square * self.calibration.marker_side(marker_id),
            corners,
            self._camera_matrix,
            None,
            flags=cv2.SOLVEPNP_IPPE_SQUARE,
        )
        if count == 0:
            return None
        errors = np.asarray(errors, dtype=float).ravel()
        rotations = [cv2.Rodrigues(rvec)[0] for rvec in rvecs[:count]]
        best = int(np.argmin(errors))
        previous = self._previous.get(marker_id)
        if count > 1 and previous is not None:
            other = 1 - best
            if errors[other] <= self.ambiguity_ratio * errors[best] + self.ambiguity_margin:
                # The image cannot tell them apart: keep the one closer to the last pose.
                if _angle(rotations[other], previous) < _angle(rotations[best], previous):
                    best = other
        if errors[best] > self.max_reprojection_error:
            return None
        return MarkerPose(
            marker_id=marker_id,
            position=tvecs[best].ravel().copy(),
            rotation=rotations[best],
            corners=corners,
            reprojection_error=float(errors[best]),
        )


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle in radians of the rotation between two rotation matrices."""
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1.0) / 2.0, -1.0, 1.0)))
