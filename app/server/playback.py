"""Playing a planned motion on the server, so that every page and viser see the robot move.

A :class:`Player` holds the last planned motion (:class:`app.motion.plan.Plan`) and a
playhead ``t`` (seconds). ``play()`` starts a thread that, RATE times a
second, sets the joints to the plan at the playhead through the
:class:`~app.server.state.EditSession` (origin ``"playback"``), so the pages'
sliders, the projection and viser all follow; ``pause()`` stops it,
``seek(t)`` puts the robot at time t, ``set_speed`` scales time.

Undo: each play, from the press to the pause or the end, is one undoable
step (its frames share one ``gesture`` id, and the session merges edits of a
gesture that come less than COALESCE_SECONDS apart), and so is each scrub
(the page sends one gesture id per drag): undo puts the robot back where it
stood before play was pressed. Opening, New and Import drop the plan (and so does
any edit after which it no longer fits the joints). Any other edit (a slider, an undo, a
keyframe) stops the playback at once, and a frame computed before that edit
is dropped rather than committed after it.

Between samples the joint values are interpolated linearly (at a sample's
time they are the sample's), and clipped to the joints' limits.
"""

from __future__ import annotations

import itertools
import threading
import time
from collections.abc import Callable

import numpy as np

from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.motion.plan import Plan
from app.server.state import Change, EditSession

#: Frames a second while playing.
RATE = 40.0
#: Playback speed range (times real time).
SPEEDS = (0.05, 10.0)
ORIGIN = "playback"
#: Edits after which the planned motion is dropped (another robot is being edited).
DROP_PLAN = ("open", "new", "import")
_ids = itertools.count(1)


class _Stopped(Exception):
    """A frame that lost the race against a user's edit (nothing is committed)."""


def values_at(plan: Plan, t: float) -> np.ndarray:
    """(J,) joint values of ``plan`` at time ``t`` (clamped to the plan), linear between
    samples."""
    times = plan.times
    t = min(max(float(t), 0.0), plan.duration)
    k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1))
    if k == len(times) - 1:
        return plan.positions[k].copy()
    w = (t - times[k]) / (times[k + 1] - times[k])
    return (1 - w) * plan.positions[k] + w * plan.positions[k + 1]


def sample_at(plan: Plan, t: float) -> int:
    """Index of the sample at or just before ``t``."""
    return int(np.clip(np.searchsorted(plan.times, t, side="right") - 1, 0, len(plan.times) - 1))


class Player:
    """The playhead over the session's last planned motion (thread-safe)."""

    def __init__(self, session: EditSession) -> None:
        self._session = session
        self._lock = threading.RLock()
        self._plan: Plan | None = None
        self._plan_id = 0
        self._t = 0.0
        self._speed = 1.0
        self._playing = False
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._gesture: str | None = None
        self._listeners: list[Callable[[dict], None]] = []
        self._version = 0
        self._unsubscribe = session.subscribe(self._on_change)

    # -- reading --------------------------------------------------------------
    @property
    def plan(self) -> Plan | None:
        return self._plan

    def require_plan(self) -> Plan:
        if self._plan is None:
            raise ModelError("there is no planned motion yet; plan one first")
        return self._plan

    def status(self) -> dict:
        """``playing``, ``t``, ``duration``, ``speed``, ``plan`` (id, 0 for none), the
        limiting joint and kind at ``t``, and ``version``: it grows with every change
        (listeners on other threads may hear of two out of order: the newer wins)."""
        with self._lock:
            plan, t = self._plan, self._t
            out = {
                "playing": self._playing, "t": t, "speed": self._speed,
                "plan": self._plan_id if plan is not None else 0, "version": self._version,
                "duration": plan.duration if plan else 0.0,
                "limiting": None, "limit": "",
            }
            if plan is not None:
                k = sample_at(plan, t)
                who = int(plan.limiting[k])
                out["limiting"] = plan.joint_names[who] if who >= 0 else None
                out["limit"] = str(plan.limit_kind[k])
            return out

    def subscribe(self, listener: Callable[[dict], None]) -> Callable[[], None]:
        """Call ``listener(status)`` after every play, pause, seek, frame or new plan."""
        self._listeners.append(listener)
        return lambda: self._listeners.remove(listener) if listener in self._listeners else None

    # -- changing -------------------------------------------------------------
    def load(self, plan: Plan) -> dict:
        """Make ``plan`` the one played (pausing, playhead at 0); the robot does not move."""
        self._halt()
        with self._lock:
            self._plan, self._t = plan, 0.0
            self._plan_id += 1
        return self._notify()

    def play(self) -> dict:
        """Play from the playhead (from the start if it is at the end)."""
        with self._lock:
            plan = self.require_plan()
            self._check_fits(plan, self._session.assembly)
            if self._playing:
                return self.status()
            if self._t >= plan.duration:
                self._t = 0.0
            self._playing = True
            self._stop = threading.Event()
            self._gesture = f"{ORIGIN}:{next(_ids)}"
            self._thread = threading.Thread(
                target=self._run, args=(self._stop,), name="playback", daemon=True
            )
            self._thread.start()
        return self._notify()

    def pause(self) -> dict:
        self._halt()
        return self._notify()

    def _halt(self) -> None:
        """Stop playing and wait for the playing thread, telling no one yet (the
        caller's one status says the whole change: a pause, a new plan, a seek)."""
        with self._lock:
            self._stop.set()
            self._playing = False
            thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=2)

    def seek(self, t: float, gesture: str | None = None) -> dict:
        """Pause and put the robot at time ``t`` of the plan (clamped to it)."""
        plan = self.require_plan()
        self._check_fits(plan, self._session.assembly)
        self._halt()
        with self._lock:
            self._t = min(max(float(t), 0.0), plan.duration)
            stop = self._stop = threading.Event()
            self._apply(plan, self._t, stop, f"{ORIGIN}:seek:{gesture or next(_ids)}")
        return self._notify()

    def set_speed(self, speed: float) -> dict:
        lo, hi = SPEEDS
        if not (lo <= speed <= hi):
            raise ModelError(f"the playback speed must be between {lo:g} and {hi:g}, not {speed:g}")
        with self._lock:
            self._speed = float(speed)
        return self._notify()

    def close(self) -> None:
        self.pause()
        self._unsubscribe()

    # -- internals ------------------------------------------------------------
    @staticmethod
    def _check_fits(plan: Plan, assembly: Assembly) -> None:
        if plan.joint_names != assembly.joint_names:
            raise ModelError(
                "the planned motion is for the joints " + ", ".join(plan.joint_names)
                + ", which are no longer the robot's; plan it again"
            )

    def _apply(self, plan: Plan, t: float, stop: threading.Event, gesture: str) -> None:
        def edit(a: Assembly) -> Assembly:
            if stop.is_set():  # a user's edit came first: drop this frame
                raise _Stopped
            self._check_fits(plan, a)
            lo, hi = a.joint_limits().T
            return a.with_joint_vector(np.clip(values_at(plan, t), lo, hi))

        self._session.commit(edit, origin=ORIGIN, gesture=gesture, values_only=True)

    def _run(self, stop: threading.Event) -> None:
        with self._lock:
            plan, start_t, speed, gesture = self._plan, self._t, self._speed, self._gesture
        assert plan is not None and gesture is not None
        start = tick = time.monotonic()
        while not stop.is_set():
            t = min(start_t + (time.monotonic() - start) * speed, plan.duration)
            last = t >= plan.duration
            try:
                self._apply(plan, t, stop, gesture)
            except (_Stopped, ModelError):
                break
            with self._lock:
                if stop.is_set():
                    break
                self._t = t
                if last:
                    self._playing = False
            self._notify()
            if last:
                return
            tick = max(tick + 1.0 / RATE, time.monotonic() - 1.0 / RATE)  # a steady clock
            stop.wait(max(tick - time.monotonic(), 0.0))
        with self._lock:
            self._playing = False
        self._notify()

    def _on_change(self, change: Change) -> None:
        # Runs under the session's lock in the editing thread: raise the flag, and drop a
        # plan made for another robot (opened, new, imported) or for joints it no longer
        # has, so no view keeps showing it.
        if change.origin != ORIGIN and self._playing:
            self._stop.set()
            self._playing = False
        plan = self._plan
        if plan is not None and change.structural and (
            change.origin in DROP_PLAN or plan.joint_names != change.assembly.joint_names
        ):
            with self._lock:
                self._plan, self._t = None, 0.0
            self._notify()

    def _notify(self) -> dict:
        with self._lock:
            self._version += 1
            status = self.status()
        for listener in list(self._listeners):
            listener(status)
        return status
