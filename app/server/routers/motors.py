"""The motor library, a planned motion's loads and motor suggestion, and the gravity
torques of the present pose (app.server.motor_report; docs/dynamics.md, "In the page").

``GET /api/motors/library`` lists the shipped datasheets (app.engine.motor_library).
``POST /api/motors/report`` checks the last planned motion (``/api/motion/plan``)
against every joint's drive, suggests the smallest library motor per joint, and
colours each joint's limb in the 3D view by its margin (green, amber, red);
``DELETE /api/motors/margins`` takes the colours away. ``GET /api/motors/gravity``:
what each joint holds at the present pose.
"""

from __future__ import annotations

from fastapi import APIRouter

from app.engine.motor_library import LIBRARY_FILE, motor_library
from app.server.deps import PlayerDep, SessionDep, ViewerDep, WarmupDep
from app.server.motor_report import motion_panel, pose_gravity
from app.server.schemas import Strict

router = APIRouter(prefix="/api/motors", tags=["motors"])


@router.get("/library", summary="The shipped motors, from their datasheets")
def library() -> dict:
    return {"file": LIBRARY_FILE,
            "note": "nominal datasheet values; each motor names its source",
            "motors": [p.to_dict() for p in motor_library()]}


class ReportRequest(Strict):
    """``suggest``: the smallest library motor per joint; ``add_motor_mass``: with each
    chosen motor's mass at its joint, chosen again."""

    suggest: bool = True
    add_motor_mass: bool = False


@router.post("/report", summary="The last planned motion's loads, suggestion and margins")
def report(session: SessionDep, player: PlayerDep, viewer: ViewerDep, warmup: WarmupDep,
           body: ReportRequest) -> dict:
    warmup.wait_dynamics()  # the dynamics' kernels loaded, never compiled here
    panel = motion_panel(session.assembly, player.require_plan(), suggest=body.suggest,
                         add_motor_mass=body.add_motor_mass)
    if viewer is not None:
        viewer.show_margins(panel["colours"])
    return panel


@router.delete("/margins", summary="Take the margins' colours off the 3D view")
def clear_margins(viewer: ViewerDep) -> dict:
    if viewer is not None:
        viewer.show_margins({})
    return {"colours": {}}


@router.get("/gravity", summary="Each joint's gravity torque at the present pose")
def gravity(session: SessionDep, warmup: WarmupDep) -> dict:
    warmup.wait_dynamics()
    return pose_gravity(session.assembly)
