"""Headless pictures of the edited robot: /api/render.svg and /api/render.png.

The view options are the CLI's (``robot-builder render``): angles in
degrees in the query, converted to radians for app.views.projection.View.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from fastapi import APIRouter, Query, Response
from pydantic import BaseModel, ConfigDict, Field

from app.server.deps import SessionDep
from app.views.projection import View
from app.views.render import DrawingOptions, render_png, render_svg

router = APIRouter(prefix="/api", tags=["render"])


class RenderQuery(BaseModel):
    model_config = ConfigDict(extra="forbid")

    view: Literal["front", "side", "top", "perspective"] = "perspective"
    distance: float = Field(5.0, description="perspective viewing distance r, metres")
    azimuth: float = Field(0.0, description="turn of the view about z, degrees")
    elevation: float = Field(0.0, description="turn of the view about x, degrees")
    size: str = Field("800x600", pattern=r"^\d{1,5}x\d{1,5}$", description="WIDTHxHEIGHT")
    indices: bool = Field(False, description="label every point with its index")
    hinges: bool = True
    grid: bool = True

    def options(self) -> DrawingOptions:
        width, height = (int(n) for n in self.size.split("x"))
        view = View(
            self.view,
            distance=self.distance,
            azimuth=math.radians(self.azimuth),
            elevation=math.radians(self.elevation),
        )
        return DrawingOptions(
            view=view,
            width=width,
            height=height,
            point_indices=self.indices,
            hinges=self.hinges,
            grid=self.grid,
        )


Options = Annotated[RenderQuery, Query()]


@router.get("/render.svg", summary="The robot as SVG", response_class=Response)
def svg(session: SessionDep, q: Options) -> Response:
    return Response(render_svg(session.assembly, **q.options()), media_type="image/svg+xml")


@router.get("/render.png", summary="The robot as PNG", response_class=Response)
def png(session: SessionDep, q: Options) -> Response:
    return Response(render_png(session.assembly, **q.options()), media_type="image/png")
