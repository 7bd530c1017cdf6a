"""Line plots drawn with PIL: one panel per series, stacked, against one x axis.

For tables such as a design sweep's (app.kinematics.reach_compare); the
numbers are shown as they are (no units are assumed), ticks at the ends and
the middle of each axis.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike
from PIL import Image, ImageDraw, ImageFont

from app.engine.errors import ModelError

_COLOURS = ((33, 102, 172), (214, 96, 77), (27, 120, 55), (118, 42, 131))


def _tick(v: float) -> str:
    return f"{v:.4g}"


def line_plot_png(
    x: ArrayLike,
    series: Sequence[tuple[str, ArrayLike]],
    path: Path | str,
    *,
    xlabel: str = "",
    size: tuple[int, int] = (640, 240),
) -> None:
    """A PNG of ``series`` (label, values) against ``x``, one panel each
    (``size`` is one panel's width and height in pixels); points as dots joined by lines."""
    xs = np.asarray(x, dtype=np.float64)
    if not len(xs) or not series or any(np.shape(v) != xs.shape for _, v in series):
        raise ModelError("a plot needs one or more series, each with a value per x")
    width, height = size
    image = Image.new("RGB", (width, height * len(series)), "white")
    draw = ImageDraw.Draw(image)
    font = ImageFont.load_default()
    left, right, top, bottom = 70, 20, 22, 36
    x0, x1 = float(xs.min()), float(xs.max())
    span_x = x1 - x0 or 1.0
    for k, (label, values) in enumerate(series):
        ys = np.asarray(values, dtype=np.float64)
        y0, y1 = float(np.nanmin(ys)), float(np.nanmax(ys))
        pad = (y1 - y0) * 0.1 or max(abs(y0) * 0.1, 1e-9)
        y0, y1 = y0 - pad, y1 + pad
        oy = k * height
        box = (left, oy + top, width - right, oy + height - bottom)
        draw.rectangle(box, outline=(120, 120, 120))
        draw.text((left, oy + 4), label, fill=(0, 0, 0), font=font)
        px = left + (xs - x0) / span_x * (box[2] - box[0])
        py = box[3] - (ys - y0) / (y1 - y0) * (box[3] - box[1])
        colour = _COLOURS[k % len(_COLOURS)]
        pts = [(float(a), float(b)) for a, b in zip(px, py, strict=True)]
        if len(pts) > 1:
            draw.line(pts, fill=colour, width=2)
        for a, b in pts:
            draw.ellipse((a - 3, b - 3, a + 3, b + 3), fill=colour)
        for v in (y0 + pad, (y0 + y1) / 2, y1 - pad):
            yy = box[3] - (v - y0) / (y1 - y0) * (box[3] - box[1])
            draw.line((left - 4, yy, left, yy), fill=(0, 0, 0))
            draw.text((4, yy - 6), _tick(v), fill=(0, 0, 0), font=font)
        for v in (x0, (x0 + x1) / 2, x1):
            xx = left + (v - x0) / span_x * (box[2] - box[0])
            draw.line((xx, box[3], xx, box[3] + 4), fill=(0, 0, 0))
            draw.text((xx - 12, box[3] + 6), _tick(v), fill=(0, 0, 0), font=font)
        if xlabel:
            draw.text(((box[0] + box[2]) // 2 - 3 * len(xlabel), box[3] + 20), xlabel,
                      fill=(0, 0, 0), font=font)
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    image.save(tmp, format="PNG")
    tmp.replace(path)
