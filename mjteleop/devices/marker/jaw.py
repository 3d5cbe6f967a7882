"""Whether the tool's jaws are open or closed, from the distance between their two markers."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from mjteleop.devices.marker.detector import MarkerPose


class Jaws:
    """Two markers on the jaws; closed below one distance, open above a larger one.

    Between the two thresholds the state does not change, so pose noise near a threshold
    cannot make the gripper chatter.
    """

    def __init__(self, marker_ids: tuple[int, int], closed_below: float, open_above: float) -> None:
        if not 0.0 < closed_below < open_above:
            raise ValueError("need 0 < closed_below < open_above")
        self.marker_ids = marker_ids
        self.closed_below = closed_below
        self.open_above = open_above
        self.closed = False
        self.distance = float("nan")

    def update(self, poses: Mapping[int, MarkerPose]) -> bool | None:
        """The state after this image, or None when a jaw marker is not in it."""
        first, second = (poses.get(marker_id) for marker_id in self.marker_ids)
        if first is None or second is None:
            return None
        self.distance = float(np.linalg.norm(first.position - second.position))
        if self.distance < self.closed_below:
            self.closed = True
        elif self.distance > self.open_above:
            self.closed = False
        return self.closed
