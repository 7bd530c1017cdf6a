"""The edit session: the one assembly being edited, its undo history and its listeners.

Every change, from the page, the API or viser's GUI, goes through
:meth:`EditSession.commit` (or one of the edits built on it). Under one lock
it checks the size limits, swaps in the new (immutable, already validated)
assembly, pushes the old one on the undo stack and calls every listener with
a :class:`Change`, in order; a refused edit raises ModelError before anything
is touched. Listeners (the websocket hub, the viser viewer, later a
kinematics panel) run under the lock, so every one of them sees the changes
in the same order; they must be quick and must not call back into the
session from the same thread.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from types import EllipsisType

import numpy as np

from app.engine.bounds import MAX_LIMBS
from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.engine.pose import limb_transforms

_log = logging.getLogger(__name__)

#: Limits on what one session may hold (a request past them is refused); MAX_LIMBS is the
#: engine's (app.engine.bounds), which files and the CLI's imports share.
MAX_SHAPES = 5000
MAX_SHAPE_POINTS = 10_000
MAX_SHAPE_LINES = 20_000
MAX_TOTAL_POINTS = 200_000
#: Undo steps kept; the oldest are dropped past this.
MAX_UNDO = 200
#: viser's sliders carry no drag id: their moves closer than this (seconds) make one step.
COALESCE_SECONDS = 1.5
#: Gestures (drags) kept open at once, each still adding to its own undo step; the oldest
#: is closed past this (a page's drag ids are never reused, so old ones only pile up).
MAX_OPEN_GESTURES = 64
#: A commit's gesture: None (its own undo step), one drag id, or the ids of several
#: pages' drags merged into one commit (app.server.routers.live.Mover).
Gesture = str | Sequence[str | None] | None


def gesture_ids(gesture: Gesture) -> tuple[str | None, ...]:
    """A commit's gesture as a tuple of ids, None for an edit that is no drag's."""
    if gesture is None or isinstance(gesture, str):
        return (gesture,)
    return tuple(gesture) or (None,)


def check_size(assembly: Assembly) -> None:
    """Refuse an assembly past the session's size limits (ModelError)."""
    if len(assembly.limbs) > MAX_LIMBS:
        raise ModelError(
            f"the assembly has {len(assembly.limbs)} limbs, over the limit of {MAX_LIMBS}"
        )
    if len(assembly.shapes) > MAX_SHAPES:
        raise ModelError(
            f"the assembly has {len(assembly.shapes)} shapes, over the limit of {MAX_SHAPES}"
        )
    for name, shape in assembly.shapes.items():
        if len(shape.points) > MAX_SHAPE_POINTS:
            raise ModelError(
                f"shape '{name}' has {len(shape.points)} points, "
                f"over the limit of {MAX_SHAPE_POINTS}"
            )
        if len(shape.lines) > MAX_SHAPE_LINES:
            raise ModelError(
                f"shape '{name}' has {len(shape.lines)} lines, over the limit of {MAX_SHAPE_LINES}"
            )
    total = sum(len(assembly.shapes[limb.shape].points) for limb in assembly.limbs)
    if total > MAX_TOTAL_POINTS:
        raise ModelError(
            f"the assembly has {total} points in all, over the limit of {MAX_TOTAL_POINTS}"
        )


def structure_key(assembly: Assembly) -> object:
    """Equal keys mean only joint values moved: the assembly's Structure token, which
    only :meth:`Assembly.with_values` passes on (any other edit makes a new one, so it
    counts as a change of structure even when it changed nothing but a value).
    O(1): a key built from every limb's fields cost 0.2 s on 3,000 limbs (mostly the
    garbage collector, walking the tuples it made)."""
    return assembly.structure


@dataclass(frozen=True, eq=False)
class Change:
    """One accepted change, as listeners see it.

    ``revision`` counts every change; ``structure`` counts the changes that
    did more than move joints (a listener rebuilds on those), and
    ``layout`` is the first assembly of the current structure: posing it at
    the new joint values reuses its cached precomputation.
    """

    assembly: Assembly
    previous: Assembly | None
    revision: int
    structure: int
    structural: bool
    layout: Assembly
    origin: str
    file: str | None
    dirty: bool
    can_undo: bool
    can_redo: bool

    @cached_property
    def transforms(self) -> np.ndarray:
        """(L, 4, 4) world transform of every limb at the new joint values (computed once,
        shared by every listener), posed through the layout's cached precomputation."""
        return limb_transforms(self.layout, self.assembly.joint_values())


Listener = Callable[[Change], None]


class EditSession:
    """The assembly being edited, guarded by a lock, with bounded undo and redo.

    ``file`` is the robots/ name it was opened from or last saved as (None
    for a new robot); ``dirty`` is true when it differs from that file.
    """

    def __init__(self, assembly: Assembly, *, file: str | None = None) -> None:
        check_size(assembly)
        self._lock = threading.RLock()
        self._assembly = assembly
        self._saved: Assembly | None = assembly if file is not None else None
        self._file = file
        # History entries are (assembly, file): undoing "New" or "Import" brings the file back.
        self._undo: deque[tuple[Assembly, str | None]] = deque(maxlen=MAX_UNDO)
        self._redo: list[tuple[Assembly, str | None]] = []
        self._listeners: list[Listener] = []
        self._revision = 0
        self._structure = 0
        self._structure_key = structure_key(assembly)
        self._layout = assembly
        # The drags whose undo step is open: id -> time of its last move (monotonic s).
        self._open: dict[str, float] = {}

    # -- reading --------------------------------------------------------------
    @property
    def lock(self) -> threading.RLock:
        return self._lock

    @property
    def assembly(self) -> Assembly:
        return self._assembly

    @property
    def file(self) -> str | None:
        return self._file

    def current(self) -> Change:
        """The present state as a Change (what a newly connected listener needs)."""
        with self._lock:
            return self._change(None, structural=True, origin="current")

    def subscribe(self, listener: Listener) -> Callable[[], None]:
        """Call ``listener(change)`` after every accepted change; returns the unsubscribe."""
        with self._lock:
            self._listeners.append(listener)

        def unsubscribe() -> None:
            with self._lock:
                if listener in self._listeners:
                    self._listeners.remove(listener)

        return unsubscribe

    # -- changing -------------------------------------------------------------
    def commit(
        self,
        edit: Callable[[Assembly], Assembly],
        *,
        origin: str = "api",
        gesture: Gesture = None,
        gesture_window: float | None = None,
        file: str | EllipsisType | None = ...,
        saved: bool = False,
        history: bool = True,
        values_only: bool = False,
    ) -> Change:
        """Apply ``edit(current) -> new assembly`` atomically and tell the listeners.

        ``gesture``: the edits of one gesture id make one undo step (one slider drag);
        with ``gesture_window`` (seconds) only while they come closer together than
        that. A drag's first edit pushes its step (the state before it) and opens it;
        its later edits add to it, even when another page's drag came in between: two
        drags at once are two steps, the second's starting where it began (undoing it
        also undoes what the first did meanwhile). Several ids (pages' moves merged into
        one commit) add to the open step only when every one is open. An edit of no
        gesture, an undo or a redo closes every open drag.
        ``file``/``saved``: record that the result is (now) the named robots/ file.
        ``history=False`` starts a fresh history (opening another robot).
        ``values_only``: the edit only moves joints (skips the structure comparison).
        """
        with self._lock:
            new = edit(self._assembly)
            check_size(new)
            old = self._assembly
            now = time.monotonic()
            ids = gesture_ids(gesture)
            merge = self._is_open(ids, now, gesture_window)
            if not history:
                self._undo.clear()
                self._redo.clear()
            elif new is not old and not merge:
                self._undo.append((old, self._file))
                self._redo.clear()
            elif merge:
                self._redo.clear()
            self._track(ids, now, closing=not history or None in ids)
            self._assembly = new
            if file is not ...:
                self._file = file
            if saved or not history:
                self._saved = new if self._file is not None else None
            return self._publish(old, origin, values_only=values_only)

    def set_values(
        self,
        values: Mapping[str, float],
        *,
        origin: str = "api",
        gesture: Gesture = None,
        gesture_window: float | None = None,
    ) -> Change:
        """Move joints by limb name (radians or metres), limits checked by the model."""
        return self.commit(
            lambda a: a.with_values(values),
            origin=origin,
            gesture=gesture,
            gesture_window=gesture_window,
            values_only=True,
        )

    def set_moves(
        self,
        moves: Sequence[tuple[Mapping[str, float], Gesture]],
        *,
        origin: str = "page",
    ) -> Change:
        """Several pages' joint moves, each ``(values, gesture)``, applied in order as ONE
        commit (one change for the listeners: the merging that keeps many dragging pages
        quick), with the undo steps they would have had one by one: a move of a drag
        not yet open pushes the state just before it, so each page's drag stays its own
        step. A move the model refuses refuses them all (ModelError, nothing changed)."""
        with self._lock:
            old, states = self._assembly, []
            a = old
            for values, _ in moves:
                states.append(a)
                a = a.with_values(values)
            check_size(a)
            now = time.monotonic()
            for before, (_, gesture) in zip(states, moves, strict=True):
                ids = gesture_ids(gesture)
                if not self._is_open(ids, now, None):
                    self._undo.append((before, self._file))
                self._track(ids, now, closing=None in ids)
            if moves:
                self._redo.clear()
            self._assembly = a
            return self._publish(old, origin, values_only=True)

    def undo(self, *, origin: str = "api") -> Change:
        return self._step(self._undo, self._redo, "undo", origin)

    def redo(self, *, origin: str = "api") -> Change:
        return self._step(self._redo, self._undo, "redo", origin)

    def mark_saved(self, file: str) -> Change:
        """Record that the current assembly was written to robots/``file``."""
        return self.commit(lambda a: a, file=file, saved=True, origin="save")

    # -- internals ------------------------------------------------------------
    def _step(self, source: deque | list, target: deque | list, what: str, origin: str) -> Change:
        with self._lock:
            if not source:
                raise ModelError(f"there is nothing to {what}")
            old = self._assembly
            target.append((old, self._file))
            self._assembly, self._file = source.pop()
            self._open.clear()
            return self._publish(old, origin)

    def _is_open(self, ids: tuple[str | None, ...], now: float, window: float | None) -> bool:
        """Whether every drag of ``ids`` has its undo step open (moved less than
        ``window`` seconds ago, when given)."""
        return all(g is not None and g in self._open
                   and (window is None or now - self._open[g] < window) for g in ids)

    def _track(self, ids: tuple[str | None, ...], now: float, *, closing: bool) -> None:
        """Record the drags of a commit as open (after closing every other, for an edit
        of no gesture), at most MAX_OPEN_GESTURES, the most recently moved."""
        if closing:
            self._open.clear()
        for g in ids:
            if g is not None:
                self._open.pop(g, None)
                self._open[g] = now  # newest last
        while len(self._open) > MAX_OPEN_GESTURES:
            del self._open[next(iter(self._open))]

    def _publish(self, old: Assembly, origin: str, *, values_only: bool = False) -> Change:
        key = self._structure_key if values_only else structure_key(self._assembly)
        structural = key != self._structure_key
        self._revision += 1
        if structural:
            self._structure += 1
            self._structure_key = key
            self._layout = self._assembly
        change = self._change(old, structural=structural, origin=origin)
        for listener in list(self._listeners):
            try:
                listener(change)
            except Exception:  # one broken view must not undo the edit or starve the others
                _log.exception("a listener failed on revision %d", change.revision)
        return change

    def _change(self, old: Assembly | None, *, structural: bool, origin: str) -> Change:
        return Change(
            assembly=self._assembly,
            previous=old,
            revision=self._revision,
            structure=self._structure,
            structural=structural,
            layout=self._layout,
            origin=origin,
            file=self._file,
            dirty=self._assembly is not self._saved,
            can_undo=bool(self._undo),
            can_redo=bool(self._redo),
        )

