"""Pictures of a posed robot: projections (front, side, top, perspective) and headless renders.

On the engine only; see docs/architecture.md. Public names imported when first
used (app.engine.lazy).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from app.engine.lazy import exports

if TYPE_CHECKING:
    from app.views.projection import VIEWS, View, project
    from app.views.render import DrawingOptions, render_png, render_svg

__all__ = [
    "VIEWS",
    "DrawingOptions",
    "View",
    "project",
    "render_png",
    "render_svg",
]
__getattr__, __dir__ = exports(__name__, {
    "app.views.projection": ["VIEWS", "View", "project"],
    "app.views.render": ["DrawingOptions", "render_png", "render_svg"],
})
