"""Motors, drives, keyframes and motions: size a motor, save poses, plan and play moves.

Drives (``/api/drives``) and keyframes (``/api/keyframes``) are edits of the
assembly through the session (one undoable step each, saved with the
file). ``POST /api/motor`` analyses a datasheet (a drive in the file format)
or a joint's drive (:func:`app.motion.sizing.drive_analysis`); with a planned motion
that moves the joint, its operating points are there too. ``POST
/api/motion/plan`` plans through keyframes (:func:`app.motion.coordinated.plan_motion`)
checks it for self-collision along its samples (``collision``: the first
colliding sample's ``time``, ``index`` and ``pairs``, or null;
app/server/plan_collisions.py), and keeps the plan for export
(``/api/motion/export.csv``, ``.json``) and
playback (``/api/playback``: play, pause, seek, speed, played on the server
by :class:`~app.server.playback.Player` so that every page and viser follow).
"""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter, Path
from fastapi.responses import Response
from pydantic import Field

from app.engine import edits
from app.engine.drive import Drive
from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.engine.transforms import Array
from app.motion import keyframes
from app.motion.coordinated import plan_motion
from app.motion.sizing import drive_analysis
from app.server.deps import PlayerDep, SessionDep, WarmupDep
from app.server.plan_limits import AxisLimit, plan_limits
from app.server.plans import check_size, motion_file, plan_answer
from app.server.playback import Player
from app.server.responses import Drives, Keyframes, MotorAnswer, PlanAnswer, Playback
from app.server.schemas import Rename, State, Strict, Text
from app.server.services import services_of
from app.server.state import MAX_LIMBS, EditSession

router = APIRouter(prefix="/api", tags=["motion"])
NamePath = Path(min_length=1, max_length=100)
JointPath = Path(min_length=1, max_length=100)  # one Path object per parameter name


def player_of(app: Any) -> Player:
    """The app's one Player (app.server.services), for scripts and tests."""
    return services_of(app).player


# -- drives -------------------------------------------------------------------
def _movable(assembly: Assembly, joint: str) -> None:
    if not assembly.limb(joint).movable:
        raise ModelError(f"limb '{joint}' is a fixed joint, which has no drive")


@router.get("/drives", response_model=Drives, summary="Every movable joint's drive (null for none)")
def read_drives(session: SessionDep) -> dict:
    a = session.assembly
    return {
        "drives": {
            n: (drive.to_dict() if (drive := a.limb(n).drive) is not None else None)
            for n in a.joint_names
        },
        "kinds": {n: a.limb(n).joint for n in a.joint_names},
    }


@router.put("/drives/{joint}", response_model=State, summary="Give a joint a drive (undoable)")
def put_drive(session: SessionDep, body: dict[str, Any], joint: str = JointPath) -> State:
    """Body: a drive in the file format (docs/motion.md): motor, ratio, mechanism, ..."""

    def edit(a: Assembly) -> Assembly:
        _movable(a, joint)
        drive = Drive.from_dict(body, f"limb '{joint}': drive")
        return edits.update_limb(a, joint, {"drive": drive})

    return State.of(session.commit(edit))


@router.delete("/drives/{joint}", response_model=State, summary="Remove a joint's drive")
def delete_drive(session: SessionDep, joint: str = JointPath) -> State:
    def edit(a: Assembly) -> Assembly:
        if a.limb(joint).drive is None:
            raise ModelError(f"limb '{joint}' has no drive")
        return edits.update_limb(a, joint, {"drive": None})

    return State.of(session.commit(edit))


class MotorRequest(Strict):
    """Exactly one of: ``drive`` (a datasheet and its load, the file format) or
    ``joint`` (the drive of that joint)."""

    drive: dict[str, Any] | None = None
    joint: Text | None = None


@router.post("/motor", response_model=MotorAnswer,
             summary="Motor curves, operating points and the gear-ratio table")
def motor(session: SessionDep, player: PlayerDep, body: MotorRequest) -> dict:
    if (body.drive is None) == (body.joint is None):
        raise ModelError("give either a drive (a datasheet and its load) or a joint, not both")
    a = session.assembly
    if body.joint is not None:
        _movable(a, body.joint)
        drive = a.limb(body.joint).drive
        if drive is None:
            raise ModelError(f"limb '{body.joint}' has no drive; give it one first")
    else:
        drive = Drive.from_dict(body.drive, "drive")
    plan = player.plan
    samples: tuple[Array, ...] = ()
    if body.joint is not None and plan is not None and body.joint in plan.joint_names:
        j = plan.joint_names.index(body.joint)
        samples = (plan.times, plan.velocities[:, j], plan.accelerations[:, j])
    return {"joint": body.joint, **drive_analysis(drive, *samples)}


# -- keyframes ----------------------------------------------------------------
@router.get("/keyframes", response_model=Keyframes,
            summary="The keyframes (named poses) of the assembly")
def read_keyframes(session: SessionDep) -> dict:
    a = session.assembly
    return {"keyframes": {k: dict(v) for k, v in a.keyframes.items()},
            "joints": list(a.joint_names)}


class KeyframeName(Strict):
    name: Text


@router.post("/keyframes", response_model=State, summary="Save the present pose as a keyframe")
def save_keyframe(session: SessionDep, body: KeyframeName) -> State:
    return State.of(session.commit(lambda a: keyframes.save_keyframe(a, body.name)))


@router.put("/keyframes/{name}", response_model=State,
            summary="Set a keyframe to the present pose")
def update_keyframe(session: SessionDep, name: str = NamePath) -> State:
    return State.of(session.commit(lambda a: keyframes.update_keyframe(a, name)))


@router.patch("/keyframes/{name}", response_model=State, summary="Rename a keyframe")
def rename_keyframe(session: SessionDep, body: Rename, name: str = NamePath) -> State:
    return State.of(session.commit(lambda a: keyframes.rename_keyframe(a, name, body.name)))


@router.delete("/keyframes/{name}", response_model=State, summary="Delete a keyframe")
def delete_keyframe(session: SessionDep, name: str = NamePath) -> State:
    return State.of(session.commit(lambda a: keyframes.delete_keyframe(a, name)))


@router.post("/keyframes/{name}/go", response_model=State, summary="Pose the robot at a keyframe")
def go_to_keyframe(session: SessionDep, name: str = NamePath) -> State:
    return State.of(session.commit(lambda a: keyframes.go_to_keyframe(a, name),
                                   values_only=True))


# -- motions ------------------------------------------------------------------
class MotionRequest(Strict):
    """From the first keyframe through the others to the last; ``linear`` moves the
    tool in straight lines, else straight joint-space moves."""

    keyframes: list[Text] = Field(min_length=2, max_length=50)
    linear: bool = False
    profile: Literal["trapezoid", "scurve"] = "trapezoid"
    dt: float = Field(default=0.01, ge=0.001, le=1.0)
    #: limits of joints without a drive (app.server.plan_limits), SI units
    limits: dict[Text, AxisLimit] | None = Field(default=None, max_length=MAX_LIMBS)


@router.post("/motion/plan", response_model=PlanAnswer, response_model_exclude_unset=True,
             summary="Plan a motion through keyframes (kept for play and export)")
def plan(session: SessionDep, player: PlayerDep, warmup: WarmupDep,
         body: MotionRequest) -> dict:
    warmup.wait_collision()  # the answer's collision check: its kernels loaded, not compiled
    kind = "linear" if body.linear else "joint"
    steps = [(name, kind) for name in body.keyframes]
    assembly = session.assembly
    new = plan_motion(assembly, steps, profile=body.profile, dt=body.dt,
                      limits=plan_limits(assembly, body.limits))
    check_size(new)
    answer = plan_answer(new, assembly, planned_now=True)
    return {**answer, "playback": player.load(new)}


@router.get("/motion/plan", response_model=PlanAnswer, response_model_exclude_unset=True,
            summary="The last planned motion")
def last_plan(session: SessionDep, player: PlayerDep, warmup: WarmupDep) -> dict:
    warmup.wait_collision()
    answer = plan_answer(player.require_plan(), session.assembly, planned_now=False)
    return {**answer, "playback": player.status()}


def _download(player: Player, session: EditSession, ext: str) -> Response:
    """The plan as a file named after the robot's file (or its name): ROBOT-motion.EXT."""
    text, media, name = motion_file(player.require_plan(), session.file, session.assembly.name,
                                    ext)
    return Response(text, media_type=media,
                    headers={"Content-Disposition": f'attachment; filename="{name}"'})


@router.get("/motion/export.csv", summary="The last planned motion as CSV (a download)")
def export_csv(session: SessionDep, player: PlayerDep) -> Response:
    return _download(player, session, "csv")


@router.get("/motion/export.json", summary="The last planned motion as JSON (a download)")
def export_json(session: SessionDep, player: PlayerDep) -> Response:
    return _download(player, session, "json")


# -- playback -----------------------------------------------------------------
class Seek(Strict):
    t: float = Field(ge=-1e6, le=1e6, allow_inf_nan=False, description="seconds")
    gesture: Text | None = None


class Speed(Strict):
    speed: float = Field(allow_inf_nan=False)


@router.get("/playback", response_model=Playback,
            summary="The playhead: playing, t, duration, speed, limiting axis")
def playback(player: PlayerDep) -> dict:
    return player.status()


@router.post("/playback/play", response_model=Playback,
             summary="Play the last planned motion on the server")
def play(player: PlayerDep) -> dict:
    return player.play()


@router.post("/playback/pause", response_model=Playback, summary="Pause the playback")
def pause(player: PlayerDep) -> dict:
    return player.pause()


@router.post("/playback/seek", response_model=Playback,
             summary="Pause and pose the robot at time t of the motion")
def seek(player: PlayerDep, body: Seek) -> dict:
    """One ``gesture`` id per scrub drag makes the drag one undoable step."""
    return player.seek(body.t, gesture=body.gesture)


@router.post("/playback/speed", response_model=Playback,
             summary="Set the playback speed (times real time)")
def speed(player: PlayerDep, body: Speed) -> dict:
    return player.set_speed(body.speed)
