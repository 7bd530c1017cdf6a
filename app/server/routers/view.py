"""The 3D view: its draw mode (the skeleton's lines, the solids, or both) and its camera.

``GET``/``PUT /api/view`` read and set what app/server/viewer.py draws;
``POST /api/view/fit`` aims every open viser client at the robot;
``GET /api/view/address`` says where the page frames viser's page from.
"""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, Request
from pydantic import BaseModel

from app.engine.errors import ModelError
from app.server.deps import RequireViewerDep, SessionDep, ViewerDep
from app.server.guard import other_loopback
from app.server.responses import Camera, ViewerAddress
from app.server.solids import DRAW_MODES

router = APIRouter(prefix="/api", tags=["view"])


class Draw(BaseModel):
    """What the 3D view draws: ``lines``, ``solids`` or ``both``."""

    draw: Literal["lines", "solids", "both"]


#: Longest wait (s) for the viewer to draw the changes so far before saying its mode.
VIEW_WAIT = 5.0


class DrawState(Draw):
    modes: tuple[str, ...] = DRAW_MODES


@router.get("/view", response_model=DrawState, summary="What the 3D view draws")
def read_view(viewer: RequireViewerDep) -> DrawState:
    # after the viewer has drawn the changes so far: a page asks right after opening a
    # robot, which the viewer (on its own thread) may not have drawn yet, and would be
    # told the old robot's mode (the select said Lines while viser showed both)
    viewer.wait_idle(timeout=VIEW_WAIT)
    return DrawState(draw=viewer.draw)


@router.put("/view", response_model=DrawState, summary="Draw lines, solids or both")
def set_view(viewer: RequireViewerDep, body: Draw) -> DrawState:
    viewer.set_draw(body.draw)
    return DrawState(draw=viewer.draw)


@router.get("/view/address", response_model=ViewerAddress,
            summary="Where the page loads the 3D view from")
def viewer_address(viewer: RequireViewerDep, request: Request) -> ViewerAddress:
    # the other loopback name (127.0.0.1 <-> localhost): another site, so the browser
    # runs viser's WebGL in a process of its own and the page's clicks do not wait on it
    other = other_loopback(request.headers.get("host", "")) if viewer.own_site else None
    return ViewerAddress(address=f"{request.url.scheme}://{other}/viser/" if other else "/viser/")


@router.post("/view/fit", response_model=Camera,
             summary="Aim the 3D camera at the whole robot (every open tab)")
def fit(viewer: ViewerDep, session: SessionDep) -> dict:
    if viewer is None:
        raise ModelError("this server has no 3D view to fit")
    look_at, position = viewer.fit_camera(session.assembly)
    return {"look_at": list(look_at), "position": list(position)}
