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
    distance: float = Field(5.0, le=1e4, allow_inf_nan=False,
                            description="perspective viewing distance r, metres")
    azimuth: float = Field(30.0, ge=-1e4, le=1e4, allow_inf_nan=False,
                           description="turn of the view about z, degrees (the page's 30)")
    elevation: float = Field(20.0, ge=-1e4, le=1e4, allow_inf_nan=False,
                             description="turn of the view about x, degrees (the page's 20)")
    size: str = Field("800x600", pattern=r"^\d{1,5}x\d{1,5}$", description="WIDTHxHEIGHT")
    indices: bool = Field(False, description="label every point with its index")
    hinges: bool = True
    grid: bool = True
    title: bool = Field(True, description="the robot's name at the top")

    def options(self, name: str = "") -> DrawingOptions:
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
            title=name if self.title else None,
        )


Options = Annotated[RenderQuery, Query()]


@router.get("/render.svg", summary="The robot as SVG", response_class=Response)
def svg(session: SessionDep, q: Options) -> Response:
    a = session.assembly
    return Response(render_svg(a, **q.options(a.name)), media_type="image/svg+xml")


@router.get("/render.png", summary="The robot as PNG", response_class=Response)
def png(session: SessionDep, q: Options) -> Response:
    a = session.assembly
    return Response(render_png(a, **q.options(a.name)), media_type="image/png")
