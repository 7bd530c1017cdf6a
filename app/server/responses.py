"""The JSON answers of the routers, as pydantic models (``response_model=``).

Each model is the exact shape a route answered as a dict before (the page and the
tests read these fields): a field that the answer carries only sometimes
(``seconds_left`` of a running reach map, ``aim`` of an IK answer with an aim,
``tool`` of a straight-line plan) is left out when unset, so those routes are
declared with ``response_model_exclude_unset=True``. Objects with open keys
(a limb's values, a datasheet's figures, a motor's curves) are typed as mappings.
Units: SI (m, rad, s, N·m); see docs/conventions.md.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel


# -- motion -------------------------------------------------------------------------------
class Drives(BaseModel):
    """Every movable joint's drive in the file format (null for none), and its kind."""

    drives: dict[str, dict[str, Any] | None]
    kinds: dict[str, str]


class MotorAnswer(BaseModel):
    """A motor analysis (app.motion.sizing.drive_analysis), for ``joint`` or a datasheet."""

    joint: str | None
    drive: dict[str, Any]
    motor: dict[str, float | None]
    warnings: list[str]
    pulley: Any
    matched_pulley: float | None
    matched_ratio: float | None
    figures: dict[str, float | None]
    limits: dict[str, float | None]
    curves: Any
    operating_points: Any
    ratio_table: Any


class Keyframes(BaseModel):
    """The named poses (joint values by joint) and the joints, in order."""

    keyframes: dict[str, dict[str, float]]
    joints: list[str]


class Playback(BaseModel):
    """The playhead (app.server.playback.Player.status): ``plan`` is the plan's id (0 for
    none), ``limiting`` the joint limiting at ``t`` and ``limit`` how."""

    playing: bool
    t: float
    speed: float
    plan: int
    version: int
    duration: float
    limiting: str | None
    limit: str


class Run(BaseModel):
    """A run of samples with the same limiting joint and kind (seconds)."""

    t0: float
    t1: float
    joint: str | None
    kind: str


class PlanAnswer(BaseModel):
    """A planned motion in the motion file format (app.motion.plan.Plan.to_dict), where
    each axis limits (``runs``) and the playhead."""

    format: str
    version: int
    profile: str
    duration: float
    joints: list[str]
    limits: dict[str, dict[str, float | None]]
    segments: list[dict[str, Any]]
    times: list[float]
    positions: list[list[float]]
    velocities: list[list[float]]
    accelerations: list[list[float]]
    limiting: list[str | None]
    limit_kind: list[str]
    tool: list[list[float]] | None = None
    runs: list[Run]
    collision: dict[str, Any] | None = None
    playback: Playback


# -- kinematics ---------------------------------------------------------------------------
class ToolLimb(BaseModel):
    name: str
    points: int


class Tools(BaseModel):
    """The chosen tool (``LIMB:POINT``), every limb with its point count, whether IK
    avoids collisions by default, and whether the tool is the default one and why."""

    tool: str
    limbs: list[ToolLimb]
    avoid_collisions: bool
    default: bool
    why: str | None


class Reading(BaseModel):
    """The tool at the present joint values (app.server.ik_service.Reading): its world
    pose, how well it moves (``condition`` null when infinite)."""

    revision: int
    tool: str
    position: list[float]
    pose: list[list[float]]
    manipulability: float
    condition: float | None
    singular: bool
    near_singular: bool
    reference: float
    singularity: str


class IKAnswer(BaseModel):
    """An IK answer (app.kinematics.ik.IKResult.to_dict), applied: the joint values by
    name and the tool's reading after."""

    success: bool
    q: list[float]
    joint_names: list[str]
    position_error: float
    orientation_error: float | None
    iterations: int
    restarts: int
    manipulability: float
    singular: bool
    solutions: list[list[float]]
    aim: dict[str, Any] | None = None
    values: dict[str, float]
    reading: Reading
    applied: bool
    kept: dict[str, Any] | None


class Solution(BaseModel):
    index: int
    q: list[float]
    values: dict[str, float]
    label: str
    distance: float
    position_error: float
    orientation_error: float
    current: bool
    colliding: list[list[str]]


class Solutions(BaseModel):
    """Every distinct solution for the tool's pose, nearest first, and the reading."""

    solutions: list[Solution]
    reading: Reading


class WorkspaceCloud(BaseModel):
    """Reachable tool points (m, world), their manipulability and colours (r, g, b)."""

    points: list[list[float]]
    manipulability: list[float]
    colors: list[list[int]]
    left_out: int


# -- reach maps ---------------------------------------------------------------------------
class ReachStatus(BaseModel):
    """The reach job: ``state`` idle, running, done, cancelled or failed; ``kind`` map or
    compare (``other``: the compared robot); voxels done of ``total``; ``seconds_left``
    while running (once some are done)."""

    state: str
    kind: str
    done: int
    total: int
    name: str | None
    other: str | None
    error: str | None
    seconds_left: float | None = None


class ReachResult(BaseModel):
    """The finished or loaded map: voxel centres (m), reach index, manipulability, and its
    summary (voxels reached, volume m³, mean index, best manipulability)."""

    name: str | None
    centers: list[list[float]]
    index: list[float]
    manipulability: list[float]
    settings: dict[str, Any]
    volume: float
    summary: dict[str, Any]


class ReachMaps(BaseModel):
    maps: list[str]


# -- the journal, the 3D view -------------------------------------------------------------
class Offer(BaseModel):
    """Unsaved changes a former server left (app.server.journal.Offer)."""

    file: str | None
    name: str
    time: str


class JournalOffer(BaseModel):
    offer: Offer | None


class ViewerAddress(BaseModel):
    """Where the page loads the 3D view's own page from (docs/builder.md)."""

    address: str


class Camera(BaseModel):
    """Where the 3D camera looks from and at (m, world)."""

    look_at: list[float]
    position: list[float]
