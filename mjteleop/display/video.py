"""MP4 video files through imageio's ffmpeg plugin (the optional ``video`` extra)."""

from __future__ import annotations

from pathlib import Path
from types import TracebackType

import numpy as np

from mjteleop.errors import MjteleopError
from mjteleop.paths import refuse_special


class VideoError(MjteleopError):
    """The video cannot be written (extra missing, path not writable)."""


class VideoWriter:
    """Appends RGB frames (H, W, 3) uint8 to an H.264 mp4 at a fixed frame rate."""

    def __init__(self, path: str | Path, fps: float) -> None:
        try:
            import imageio.v2 as imageio
        except ImportError as exc:
            raise VideoError("video needs the 'video' extra: pip install 'mjteleop[video]'") from exc
        self.path = Path(path)
        if not self.path.parent.is_dir():
            raise VideoError(f"{self.path}: folder {self.path.parent} does not exist")
        refuse_special(self.path, VideoError)  # ffmpeg would block on a FIFO or replace a device's name
        try:
            self._writer = imageio.get_writer(str(self.path), fps=fps, codec="libx264", quality=7, macro_block_size=1)
        except (OSError, RuntimeError, ImportError) as exc:
            raise VideoError(f"{self.path}: cannot write video ({exc})") from exc
        self.frames = 0

    def append(self, frame: np.ndarray) -> None:
        """Add one frame."""
        self._writer.append_data(frame)
        self.frames += 1

    def close(self) -> None:
        """Finish the file; safe to call twice."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.close()
