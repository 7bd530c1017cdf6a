"""Golden-file comparison for pictures, with tolerances (trimesh-style known answers).

Refresh after a deliberate change:
``./scripts/test tests/views/test_snapshots.py --update-snapshots``.
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
from PIL import Image

SNAPSHOTS = Path(__file__).parent / "snapshots"
#: PNG: mean absolute difference per channel (0-255), and the share of pixels
#: allowed to differ by more than 64 in any channel.
PNG_MEAN, PNG_SHARE = 1.5, 0.005
#: SVG: coordinates may move this many pixels.
SVG_PIXELS = 0.05
_NUMBER = re.compile(r"-?\d+(?:\.\d+)?")


def png_difference(a: bytes, b: bytes) -> tuple[float, float]:
    """(mean abs difference, share of strongly differing pixels) of two PNGs."""
    x = np.asarray(Image.open(io.BytesIO(a)).convert("RGB"), dtype=np.int16)
    y = np.asarray(Image.open(io.BytesIO(b)).convert("RGB"), dtype=np.int16)
    if x.shape != y.shape:
        return float("inf"), 1.0
    d = np.abs(x - y)
    return float(d.mean()), float((d.max(axis=-1) > 64).mean())


def svg_difference(a: str, b: str) -> float:
    """Largest coordinate difference of two SVGs with the same structure (inf if not)."""
    if _NUMBER.sub("#", a) != _NUMBER.sub("#", b):
        return float("inf")
    x = np.array([float(v) for v in _NUMBER.findall(a)])
    y = np.array([float(v) for v in _NUMBER.findall(b)])
    return float(np.abs(x - y).max(initial=0.0))


def check_snapshot(name: str, data: bytes | str, update: bool) -> None:
    """Compare ``data`` with ``tests/snapshots/NAME`` (or write it when updating)."""
    path = SNAPSHOTS / name
    if update or not path.exists():
        assert update, f"no snapshot {path}: run with --update-snapshots to create it"
        SNAPSHOTS.mkdir(exist_ok=True)
        if isinstance(data, str):
            path.write_text(data, encoding="utf-8")
        else:
            path.write_bytes(data)
        return
    if isinstance(data, str):
        moved = svg_difference(data, path.read_text(encoding="utf-8"))
        assert moved <= SVG_PIXELS, f"{name}: SVG differs (coordinates moved {moved:g} px)"
    else:
        mean, share = png_difference(data, path.read_bytes())
        assert mean <= PNG_MEAN and share <= PNG_SHARE, (
            f"{name}: PNG differs (mean {mean:.2f}, {share:.2%} of pixels changed strongly)"
        )
