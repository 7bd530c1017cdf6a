"""The session's self-collision report, kept up to date after every change (docs/collision.md).

A listener of the edit session hands each change to one worker thread
(app.server.latest.Latest: the newest change wins, a stale one is dropped), so
a slider move pays only the hand-over; the worker waits for the live hub to
have sent the pages' message of that change (``after``: the pose goes out
first, the check does not hold the interpreter meanwhile), then checks the new
pose with the collision model of the assembly's structure (built once per structure, the
hulls included, then reused by every move) and keeps the report: the
revision it is for, the colliding limbs and pairs, the closest pair and its
signed distance (metres). It checks in two steps: the verdicts at once (coal's
boolean collide, a tenth of a millisecond on the Puma), reported with ``closest``
None; then, once the pose has stayed SETTLE seconds with no newer change, the exact
closest pair (milliseconds: a Python loop over coal's distances), reported again. A
drag or a motion playing so costs the verdicts alone per pose, not the interpreter's
lock for the distances of poses already gone. A robot whose geometry cannot be built (a mesh file
missing) has a report naming why, and no pairs. Watchers (``subscribe``) hear
of every new report, from the worker thread.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

from app.collision import check_transforms, collision_model
from app.engine.errors import ModelError
from app.server.latest import Latest
from app.server.state import Change, EditSession

_log = logging.getLogger(__name__)
#: How long a pose must stay (no newer change) before its closest pair is computed (s).
SETTLE = 0.1


@dataclass(frozen=True)
class Report:
    """One pose's verdict: ``limbs`` and ``pairs`` that collide, ``closest`` (``{"pair",
    "distance"}`` or None), ``error`` (why there is no check) and ``seconds`` the check took."""

    revision: int
    colliding: bool = False
    limbs: list[str] = field(default_factory=list)
    pairs: list[list[str]] = field(default_factory=list)
    closest: dict | None = None
    error: str | None = None
    seconds: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)


def report_of(change: Change, *, closest: bool = True) -> Report:
    """Check the change's pose (the collision model of its structure, cached); without
    ``closest``, the verdicts alone (coal's boolean collide: a hundred times quicker than
    the exact closest pair on the Puma), and ``closest`` None."""
    t = time.perf_counter()
    try:
        model = collision_model(change.layout)
    except ModelError as e:
        return Report(change.revision, error=e.message)
    found = check_transforms(model, change.transforms, closest=closest)
    summary = found.summary(0)
    return Report(change.revision, summary["colliding"], found.colliding_limbs(0),
                  summary["pairs"], summary["closest"] if closest else None,
                  seconds=time.perf_counter() - t)


class CollisionWatch:
    """Keeps :attr:`report` for the session's latest change (see the module)."""

    def __init__(self, session: EditSession, ready: Callable[[], None] = lambda: None) -> None:
        """``ready()`` is called before each check: the kernels' warm-up
        (app.server.warmup ``Warmup.wait_collision``), so the watch never compiles them."""
        self._ready = ready
        self._lock = threading.Lock()
        self._watchers: list[Callable[[Report], None]] = []
        self._report = Report(-1)
        self._first: Callable[[int], object] | None = None
        self._worker: Latest[Change] = Latest(self._work, name="collisions")
        self._worker.submit(session.current())
        self._unsubscribe = session.subscribe(self._worker.submit)

    @property
    def report(self) -> Report:
        with self._lock:
            return self._report

    def wait(self, timeout: float | None = None) -> Report:
        """The report once every change handed over so far is checked."""
        self._worker.wait_idle(timeout)
        return self.report

    def subscribe(self, watcher: Callable[[Report], None]) -> Callable[[], None]:
        """Call ``watcher(report)`` after every new report; returns the unsubscribe."""
        with self._lock:
            self._watchers.append(watcher)

        def unsubscribe() -> None:
            with self._lock:
                if watcher in self._watchers:
                    self._watchers.remove(watcher)
        return unsubscribe

    def after(self, first: Callable[[int], object] | None) -> None:
        """Have the worker call ``first(revision)`` before it checks a change (the live
        hub's wait for the pages' message of that change: the pose goes out first);
        None: check at once."""
        self._first = first

    def close(self) -> None:
        self._unsubscribe()
        self._worker.close()

    def _work(self, change: Change) -> None:
        self._ready()
        if self._first is not None:
            self._first(change.revision)
        self._publish(report_of(change, closest=False))
        if self._worker.newer(SETTLE):
            return  # moving on (a drag, a motion playing): the newer pose is checked next
        self._publish(report_of(change))

    def _publish(self, report: Report) -> None:
        with self._lock:
            if report.revision < self._report.revision:
                return
            self._report = report
            watchers = list(self._watchers)
        for watcher in watchers:
            try:
                watcher(report)
            except Exception:
                _log.exception("a collision watcher failed")
