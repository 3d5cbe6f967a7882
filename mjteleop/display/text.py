"""Text burnt into video frames (the replay video's overlay), through Pillow's built-in font."""

from __future__ import annotations

from functools import cache

import numpy as np

from mjteleop.display.video import VideoError

FONT_SIZE = 18  # px
MARGIN = 8  # px around the text box
BOX_RGB = (0, 0, 0)
TEXT_RGB = (255, 255, 255)


@cache
def _font():  # noqa: ANN202  (a PIL font)
    try:
        from PIL import ImageFont
    except ImportError as exc:
        raise VideoError("the video overlay needs Pillow: pip install 'mjteleop[video]'") from exc
    return ImageFont.load_default(size=FONT_SIZE)


def draw_text(frame: np.ndarray, lines: list[str]) -> None:
    """Write ``lines`` (empty ones skipped) in a dark box at the frame's top left, in place."""
    from PIL import Image, ImageDraw

    lines = [line for line in lines if line]
    if not lines:
        return
    font = _font()
    text = "\n".join(lines)
    probe = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    left, top, right, bottom = probe.multiline_textbbox((0, 0), text, font=font)
    width = min(frame.shape[1], right + 2 * MARGIN)
    height = min(frame.shape[0], bottom + 2 * MARGIN)
    box = Image.new("RGB", (width, height), BOX_RGB)
    ImageDraw.Draw(box).multiline_text((MARGIN, MARGIN), text, font=font, fill=TEXT_RGB)
    frame[:height, :width] = np.asarray(box)
