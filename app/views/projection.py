"""Projections of world points onto a picture plane (docs/conventions.md, "Projections").

The view first turns the world, ``p_view = Rx(elevation) · Rz(azimuth) · p``,
then projects: front (x, z), side (y, z), top (x, y), or the book's
perspective from distance r, ``(x / (y + r), z / (y + r))`` with the eye at
y = -r looking along +y. Points with ``y + r <= 0`` are behind the eye and
are marked invisible. See docs/conventions.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.errors import ModelError
from app.engine.transforms import Array, rotation_about_axis

VIEWS = ("front", "side", "top", "perspective")
#: Points nearer the eye plane than this (metres) count as behind the eye.
NEAR = 1e-9


@dataclass(frozen=True)
class View:
    """How to look at the robot. Angles in radians, distance in metres."""

    kind: str = "perspective"
    distance: float = 5.0
    azimuth: float = 0.0
    elevation: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in VIEWS:
            raise ModelError(f"view must be one of {', '.join(VIEWS)}, not {self.kind!r}")
        for name in ("distance", "azimuth", "elevation"):
            if not np.isfinite(getattr(self, name)):
                raise ModelError(f"view {name} must be a finite number")
        if self.kind == "perspective" and self.distance <= 0:
            raise ModelError(f"view distance must be positive, not {self.distance:g}")

    def rotation(self) -> Array:
        """(3, 3): ``Rx(elevation) · Rz(azimuth)``."""
        Rz = rotation_about_axis([0.0, 0.0, 1.0], self.azimuth)
        Rx = rotation_about_axis([1.0, 0.0, 0.0], self.elevation)
        return Rx @ Rz


def project(points: ArrayLike, view: View) -> tuple[Array, NDArray[np.bool_]]:
    """Project world points (..., 3) -> (xy (..., 2), visible (...,) bool).

    Invisible points (behind the eye) get NaN coordinates.
    """
    p = np.asarray(points, dtype=np.float64) @ view.rotation().T
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    if view.kind == "front":
        xy = np.stack([x, z], axis=-1)
    elif view.kind == "side":
        xy = np.stack([y, z], axis=-1)
    elif view.kind == "top":
        xy = np.stack([x, y], axis=-1)
    else:
        w = y + view.distance
        visible = w > NEAR
        safe = np.where(visible, w, 1.0)
        xy = np.stack([x / safe, z / safe], axis=-1)
        xy[~visible] = np.nan
        return xy, visible
    return xy, np.ones(x.shape, dtype=bool)
