"""Inverse kinematics on the edit session: the tool, IK answers applied as edits,
the list of solutions, the workspace cloud.

One :class:`KinematicsService` per session (``Services.kinematics``). The
maths is app.kinematics (jacobian, ik, workspace); this module only decides what
is solved from where and how the answer becomes an edit:

- every IK answer is applied to the session with ``set_values`` (so the
  sliders, the page, viser and other tabs follow), the closest pose when the
  target is out of reach (``success`` false, with the distance);
- the moves of one drag share a *gesture* id, so the session folds them into
  one undo step (as it does a slider drag); a request without a gesture, and
  applying a listed solution, is one undo step each;
- the seed is the session's current joint values, so a dragged handle keeps
  its configuration (elbow up stays up) until a solution is picked;
- an answer is not applied when the robot's structure changed while it was
  solved (the joint vector may mean something else): ModelError;
- the IK drag (:meth:`KinematicsService.solve_avoiding`, the route and viser's
  handle) has ``avoid`` (default: on when the robot has a pair of limbs to check,
  app.collision.checkable): an answer that puts a limb into another is not
  applied either: the pose stays, and the answer says so (:class:`Kept`:
  "kept the last pose: that answer puts forearm into pedestal"). A listed
  solution that collides carries its pairs (``colliding``), and the workspace
  cloud may leave out the self-colliding samples (docs/collision.md).

Readings give the full (6-row) Jacobian's manipulability and condition number;
``near_singular`` warns from NEAR_SINGULAR (the Puma's wrist within about a
degree of lining up), ``singular`` is the engine's flag (app.kinematics.jacobian).
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from app.collision import checkable, colliding_rows, pairs_words
from app.engine.errors import ModelError
from app.engine.model import Assembly, Structure
from app.engine.rotations import rotation_angle
from app.engine.transforms import Array
from app.kinematics import compiled
from app.kinematics.configurations import configuration_labels
from app.kinematics.ik import IKResult, all_solutions, keep_joint, solve_ik
from app.kinematics.jacobian import (
    SINGULAR_CONDITION,
    Kinematics,
    Tool,
    dexterity_of,
    kinematics,
    parse_tool,
)
from app.kinematics.joints import periodic_difference
from app.kinematics.tool_choice import default_tool
from app.kinematics.workspace import Workspace, colours, workspace_points
from app.server.state import Change, EditSession
from app.server.warmup import WARMUP, Warmup

#: Most workspace samples one request may ask for.
MAX_WORKSPACE = 20_000
#: Largest robot the kinematics tools (readings, IK, solutions, workspace) take on:
#: their time and memory grow with joints x limbs x samples (a 3,000-joint chain's
#: list of solutions once asked for 48 GB), so past these they answer a sentence.
MAX_KINEMATICS_JOINTS = 64
MAX_KINEMATICS_LIMBS = 1000
#: Condition number from which a reading warns of a nearby singularity.
NEAR_SINGULAR = 300.0
#: Random starts a dragged pose may use past its seed: none, so an unreachable
#: pose answers at once with the closest one (the engine's default takes ~0.5 s).
DRAG_RESTARTS = 0
#: Random joint vectors whose largest manipulability is a reading's full scale.
REFERENCE_SAMPLES = 2000
#: Random starts when listing every solution.
SOLUTION_STARTS = 256

Watcher = Callable[[str, object], None]
#: Joint columns this parallel (|cos| above) turn about one line.
LINED_UP = 0.9999
#: A joint takes part in the lost motion when its share of the null vector is above.
TAKES_PART = 0.2


def tool_joints(jac: Array) -> np.ndarray:
    """Indices of the Jacobian's (6, J) columns that move the tool at all."""
    return np.flatnonzero(np.abs(jac).max(axis=0) > 1e-12)


def singularity_words(jac: Array, names: list[str]) -> str:
    """What lines up, for people: the joints whose axes lie on one line (their columns
    of the (6, J) Jacobian are parallel: turning one is turning the other), else the
    joints that together cannot move the tool one way (the smallest singular vector),
    and the tool direction lost (the smallest left singular vector's linear part)."""
    cols = np.asarray(jac, dtype=np.float64)
    norms = np.linalg.norm(cols, axis=0)
    unit = cols / np.where(norms > 0, norms, 1.0)
    cos = np.abs(unit.T @ unit)
    pairs = [(names[i], names[k]) for i in range(len(names)) for k in range(i + 1, len(names))
             if cos[i, k] > LINED_UP]
    if pairs:
        said = "; ".join(f"{a} and {b}" for a, b in pairs)
        return (f"the axes of {said} line up (turning one is turning the other), so the "
                "tool cannot turn one way; move a joint between them off this pose")
    u, _, vt = np.linalg.svd(cols)
    v = np.abs(vt[-1])
    who = [names[i] for i in np.flatnonzero(v > TAKES_PART * v.max())]
    lost = u[:3, -1] if cols.shape[0] >= 3 else np.zeros(3)
    direction = ""
    if np.linalg.norm(lost) > 0.5:
        d = lost / np.linalg.norm(lost)
        direction = f" along ({d[0]:.2f}, {d[1]:.2f}, {d[2]:.2f})"
    return (f"{', '.join(who)} together cannot move the tool{direction} here (the arm is "
            "stretched out or folded); move one of them")


@dataclass(frozen=True)
class Reading:
    """The tool at the session's joint values: pose (4, 4) world, how well it moves.

    reference : the largest manipulability over REFERENCE_SAMPLES random joint
    values within limits (the full scale of the page's bar).
    """

    revision: int
    tool: str
    pose: Array
    manipulability: float
    condition: float
    singular: bool
    reference: float
    singularity: str = ""

    @property
    def near_singular(self) -> bool:
        return self.singular or self.condition > NEAR_SINGULAR

    def to_dict(self) -> dict:
        return {
            "revision": self.revision,
            "tool": self.tool,
            "position": self.pose[:3, 3].tolist(),
            "pose": self.pose.tolist(),
            "manipulability": self.manipulability,
            "condition": self.condition if np.isfinite(self.condition) else None,
            "singular": self.singular,
            "near_singular": self.near_singular,
            "reference": self.reference,
            "singularity": self.singularity if self.near_singular else "",
        }


@dataclass(frozen=True)
class Kept:
    """An IK answer not applied because it collides: its colliding ``pairs`` (limb names,
    ``[earlier, later]``) and the sentence the page shows."""

    pairs: list[list[str]]

    @property
    def message(self) -> str:
        return f"kept the last pose: that answer puts {pairs_words(self.pairs, 'into')}"

    def to_dict(self) -> dict:
        return {"pairs": self.pairs, "message": self.message}


@dataclass(frozen=True)
class Cloud:
    """A workspace cloud, as the watchers get it: the samples, their colours (N, 3)
    uint8, and the session's structure they were drawn on (a robot opened since makes
    it stale)."""

    workspace: Workspace
    colours: Array
    structure: int


class KinematicsService:
    """IK for one :class:`EditSession`; thread-safe (the session's lock guards the state)."""

    def __init__(self, session: EditSession, warmup: Warmup = WARMUP) -> None:
        # compile (or load) the IK kernels now, in a thread: the first drag finds them ready
        # (robot-builder serve defers it until it listens, on the numpy engine until then)
        self.warmup = warmup
        if not warmup.deferred:
            warmup.start()
        self.session = session
        self._tool = Tool()
        # each structure's Kinematics of a tool and its workspace's best manipulability (a
        # sampled reference: 12 ms on the Puma), kept while an assembly of it lives (in the
        # session or its undo history), so an undo, redo or reopen finds it
        self._kinematics: weakref.WeakKeyDictionary[
            Structure, dict[Tool, tuple[Kinematics, float]]] = weakref.WeakKeyDictionary()
        self._solutions: tuple[int, Array] | None = None  # (structure, (S, J))
        self._watchers: list[Watcher] = []
        self._lock = threading.Lock()
        #: whether the workspace cloud is shown (in the 3D view and every page's projection)
        self.cloud_shown = False

    # -- tools and readings ---------------------------------------------------
    def watch(self, watcher: Watcher) -> None:
        """``watcher(kind, data)`` on "tool" (a Reading), "workspace" (a Cloud) and
        "cloud" (whether the cloud is shown, a bool)."""
        self._watchers.append(watcher)

    def _tell(self, kind: str, data: object) -> None:
        for watcher in list(self._watchers):
            watcher(kind, data)

    def tool(self, assembly: Assembly) -> Tool:
        """The chosen tool, or the default one when it no longer fits the assembly."""
        try:
            self._tool.resolve(assembly)
            return self._tool
        except ModelError:
            return Tool()

    def kinematics(self, change: Change) -> Kinematics:
        """The tool's Kinematics over the change's structure (built once per structure);
        ModelError for a robot past MAX_KINEMATICS_JOINTS or MAX_KINEMATICS_LIMBS."""
        return self._kinematics_of(change)[0]

    def _kinematics_of(self, change: Change) -> tuple[Kinematics, float]:
        """:meth:`kinematics`, and the best manipulability of the tool's sampled workspace
        (the reading's reference)."""
        a = change.layout
        if len(a.joint_names) > MAX_KINEMATICS_JOINTS or len(a.limbs) > MAX_KINEMATICS_LIMBS:
            raise ModelError(
                f"the robot has {len(a.joint_names)} joints and {len(a.limbs)} limbs, over the "
                f"{MAX_KINEMATICS_JOINTS} joints and {MAX_KINEMATICS_LIMBS} limbs the "
                "kinematics tools take on"
            )
        tool = self.tool(a)
        with self._lock:
            tools = self._kinematics.setdefault(a.structure, {})
            if tool not in tools:
                kin = kinematics(a, tool)
                ws = workspace_points(a, REFERENCE_SAMPLES, tool) if kin.dof else None
                tools[tool] = (kin, float(ws.manipulability.max()) if ws else 0.0)
            return tools[tool]

    def reading(self, change: Change | None = None) -> Reading:
        """The tool's pose and dexterity at ``change`` (default: the session now)."""
        change = self.session.current() if change is None else change
        kin, reference = self._kinematics_of(change)
        if kin.dof == 0:
            raise ModelError("the robot has no movable joint")
        q = change.assembly.joint_values()
        prog = compiled.program(kin) if compiled.warmed.is_set() else None
        J: Array | None = None
        if prog is not None and prog.tools == 1 and kin.every_joint_moves_the_tools:
            # compiled, once warm (never waits for it)
            pose = compiled.forward(prog, q[None])[0, 0]
            _, _, manip, condition = compiled.answer(prog, q, pose[None, :3, 3],
                                                     pose[None, :3, :3])
        else:
            if prog is not None and prog.tools == 1:  # the tool's path compiled, once warm
                one = compiled.Single(prog)
                pose, jac = one.forward(q), one.jacobian(q)
            else:
                T, jacs = kin.forward_jacobian(q)
                pose, jac = T[0, 0], jacs[0, 0]
            # Only the joints on the tool's path move it (a hexapod's other legs do not): a
            # joint that cannot move the tool is no singularity.
            moving = tool_joints(jac)
            J = jac[:, moving]
            dex = dexterity_of(J)
            manip, condition = float(dex.manipulability), float(dex.condition)
        names = change.assembly.joint_names
        words = ""
        if condition > NEAR_SINGULAR:  # rare: say in words which axes line up
            if J is None:
                _, jac = kin.forward_jacobian(q)
                moving = tool_joints(jac[0, 0])
                J = jac[0, 0][:, moving]
            if len(names) == kin.dof:
                words = singularity_words(J, [names[i] for i in moving])
        return Reading(change.revision, kin.tools[0], pose, manip, condition,
                       bool(condition > SINGULAR_CONDITION), reference, words)

    def tools(self) -> dict:
        """Every limb with its point count, the chosen tool's label, whether IK avoids
        collisions by default on this robot (:meth:`avoids`), and whether the tool is the
        default one (``default``) and why it was chosen (``why``, a phrase; None when set)."""
        a = self.session.assembly
        tool = self.tool(a)
        default = tool.limb is None
        return {
            "tool": tool.label(a),
            "avoid_collisions": self.avoids(a),
            "default": default,
            "why": default_tool(a).why if default else None,
            "limbs": [{"name": lb.name, "points": len(a.shapes[lb.shape].points)}
                      for lb in a.limbs],
        }

    def set_tool(self, text: str | None) -> Reading:
        """Choose the tool ``LIMB[:POINT]`` (None: the default); refused unless it resolves."""
        tool = Tool() if text is None else parse_tool(text)
        with self.session.lock:
            tool.resolve(self.session.assembly)
            self._tool = tool
            self._solutions = None
            reading = self.reading()
        self._tell("tool", reading)
        return reading

    # -- inverse kinematics ---------------------------------------------------
    def engine_options(self, closed_form: bool = True) -> dict:
        """The engine arguments of app.kinematics.ik now: the defaults (compiled, and the
        closed form) once numba is ready or may be waited for, the numpy engine alone
        while a deferred warm-up runs (app.server.warmup), so no solve waits for numba."""
        if self.warmup.engine == "numpy":
            return {"engine": "numpy", "closed_form": False} if closed_form else {
                "engine": "numpy"}
        return {}

    def solve(
        self,
        target: ArrayLike,
        *,
        position_only: bool = False,
        method: str = "lm",
        gesture: str | None = None,
        origin: str = "ik",
        restarts: int | None = None,
        keep: tuple[str, float] | None = None,
    ) -> tuple[IKResult, Reading]:
        """Solve for ``target`` (4x4 pose or [x, y, z]) from the current joint values
        and apply the answer (the closest pose when not reached); ``keep`` (joint
        name, value) is a null-space aim, reported in the answer's ``aim``. Applied
        whether it collides or not: :meth:`solve_avoiding` is the IK drag's."""
        result, reading, _ = self.solve_avoiding(
            target, position_only=position_only, method=method, gesture=gesture,
            origin=origin, restarts=restarts, keep=keep, avoid=False)
        return result, reading

    def solve_avoiding(
        self,
        target: ArrayLike,
        *,
        position_only: bool = False,
        method: str = "lm",
        gesture: str | None = None,
        origin: str = "ik",
        restarts: int | None = None,
        keep: tuple[str, float] | None = None,
        avoid: bool | None = None,
    ) -> tuple[IKResult, Reading, Kept | None]:
        """:meth:`solve`, but with ``avoid`` (default :meth:`avoids`) an answer that
        collides is not applied: the third item says why (None when it was applied)."""
        target = np.asarray(target, dtype=np.float64)
        if position_only and target.shape == (4, 4):
            target = target[:3, 3]
        with self.session.lock:
            before = self.session.current()
            kin = self.kinematics(before)
        if kin.dof == 0:
            raise ModelError("the robot has no movable joint")
        aim = None if keep is None else keep_joint(kin.model, keep[0], float(keep[1]))
        result = solve_ik(kin, target, seed=before.assembly.joint_values(), method=method,
                          restarts=restarts, aim=aim, **self.engine_options())
        avoid = self.avoids(before.layout) if avoid is None else avoid
        kept = self._collides(before.assembly, kin.joint_names, result.q) if avoid else None
        with self.session.lock:
            self._same_structure(before.structure)
            if kept is not None:
                return result, self.reading(), kept
            change = self.session.set_values(
                dict(zip(kin.joint_names, result.q.tolist(), strict=True)),
                origin=origin, gesture=gesture,
            )
            self._solutions = None
            return result, self.reading(change), None

    @staticmethod
    def avoids(assembly: Assembly) -> bool:
        """Whether IK avoids collisions by default on ``assembly``: when it has a pair of
        limbs to check (app.collision.checkable; built once per structure)."""
        return checkable(assembly)

    def _collides(self, assembly: Assembly, names: tuple[str, ...], q: Array) -> Kept | None:
        """Kept (the colliding pairs) when the values ``q`` of joints ``names`` collide."""
        if not checkable(assembly):
            return None
        self.warmup.wait_collision()  # the collision kernels loaded, never compiled here
        hit, found = colliding_rows(assembly, q, names)
        return Kept([list(p) for p in found.colliding_pairs(0)]) if hit[0] else None

    def _same_structure(self, structure: int) -> None:
        if self.session.current().structure != structure:
            raise ModelError("the robot changed while this was being solved; nothing was applied")

    def solutions(self, starts: int = SOLUTION_STARTS) -> list[dict]:
        """Every distinct solution for the tool's current pose, nearest the current
        joint values first, each with its name, its errors and whether it is the current one."""
        with self.session.lock:
            before = self.session.current()
            kin = self.kinematics(before)
            q_now = before.assembly.joint_values()
            target = self.reading(before).pose
        result = all_solutions(kin, target, seed=q_now, starts=starts,
                               **self.engine_options(closed_form=False))
        Q = np.array(result.solutions).reshape(-1, kin.dof)
        T = kin.forward(Q)[:, 0] if len(Q) else np.zeros((0, 4, 4))
        pos = np.linalg.norm(T[:, :3, 3] - target[:3, 3], axis=1)
        ori = rotation_angle(target[:3, :3] @ np.swapaxes(T[:, :3, :3], 1, 2))
        labels = configuration_labels(before.layout, Q)
        gap = periodic_difference(Q - q_now, kin.periodic)
        hits: list[list[list[str]]] = [[] for _ in range(len(Q))]
        if len(Q) and checkable(before.layout):
            self.warmup.wait_collision()
            _, found = colliding_rows(before.assembly, Q, kin.joint_names)
            hits = [[list(p) for p in found.colliding_pairs(i)] for i in range(len(Q))]
        distance = np.linalg.norm(gap, axis=1) if len(Q) else np.zeros(0)  # joint space
        with self.session.lock:
            self._same_structure(before.structure)
            self._solutions = (before.structure, Q)
        return [
            {"index": i, "q": Q[i].tolist(),
             "values": dict(zip(kin.joint_names, Q[i].tolist(), strict=True)),
             "label": labels[i], "distance": float(distance[i]),
             "position_error": float(pos[i]),
             "orientation_error": float(ori[i]),
             "current": bool(np.max(np.abs(gap[i]), initial=0.0) < 1e-6),
             "colliding": hits[i]}
            for i in range(len(Q))
        ]

    def apply_solution(self, index: int) -> Reading:
        """Move to solution ``index`` of the last list (one undo step)."""
        with self.session.lock:
            listed = self._solutions
            if listed is None:
                raise ModelError("there is no list of solutions; ask for the solutions first")
            self._same_structure(listed[0])
            Q = listed[1]
            if not 0 <= index < len(Q):
                raise ModelError(f"solution {index} is out of range ({len(Q)} listed)")
            names = self.kinematics(self.session.current()).joint_names
            change = self.session.set_values(
                dict(zip(names, Q[index].tolist(), strict=True)), origin="ik-solution"
            )
            return self.reading(change)

    # -- workspace ------------------------------------------------------------
    def workspace(self, samples: int, *, rng: int = 0,
                  collision_free: bool = False) -> tuple[Workspace, Array]:
        """``samples`` random joint vectors within limits: tool points (N, 3), their
        manipulability (N,), and colours (N, 3) uint8 (dark blue least, yellow most);
        ``collision_free``: the self-colliding samples left out (one batched check),
        so N may be fewer than ``samples``."""
        if isinstance(samples, bool) or not isinstance(samples, int) or not (
            1 <= samples <= MAX_WORKSPACE
        ):
            raise ModelError(f"samples must be a whole number from 1 to {MAX_WORKSPACE}")
        with self.session.lock:
            change = self.session.current()
            tool = self.tool(change.layout)
        kin = self.kinematics(change)
        if kin.dof == 0:
            raise ModelError("the robot has no movable joint")
        ws = workspace_points(change.layout, samples, tool, rng=rng)
        if collision_free and checkable(change.layout):
            self.warmup.wait_collision()
            hit, _ = colliding_rows(change.layout, ws.q, kin.joint_names)
            ws = Workspace(ws.points[~hit], ws.manipulability[~hit], ws.q[~hit])
            if not len(ws.points):
                raise ModelError(f"every one of the {samples} samples collides with itself; "
                                 "nothing is left to draw")
        rgb = colours(ws.manipulability)
        self.cloud_shown = True  # a new cloud is shown
        self._tell("workspace", Cloud(ws, rgb, change.structure))
        return ws, rgb

    def show_cloud(self, shown: bool) -> bool:
        """Show or hide the workspace cloud in every view (the one toggle of them all)."""
        self.cloud_shown = bool(shown)
        self._tell("cloud", self.cloud_shown)
        return self.cloud_shown
