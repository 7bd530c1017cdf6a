"""The 3D view's camera: ``POST /api/view/fit`` aims every open viser client at the robot."""

from __future__ import annotations

from fastapi import APIRouter, Request

from app.engine.errors import ModelError
from app.server.deps import SessionDep

router = APIRouter(prefix="/api", tags=["view"])


@router.post("/view/fit", summary="Aim the 3D camera at the whole robot (every open tab)")
def fit(request: Request, session: SessionDep) -> dict:
    viewer = request.app.state.viewer
    if viewer is None:
        raise ModelError("this server has no 3D view to fit")
    look_at, position = viewer.fit_camera(session.assembly)
    return {"look_at": list(look_at), "position": list(position)}
