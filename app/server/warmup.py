"""The compiled kinematics' readiness: numba compiles after the server listens.

On a fresh install numba compiles the IK kernels for over a minute
(app.kinematics.warmup). :class:`Warmup` tracks that per process (the kernels
are the process's): ``cold`` (not begun), ``warming``, ``ready`` or ``failed``.
``robot-builder serve`` defers it (:meth:`Warmup.defer`), listens, then
:meth:`Warmup.start` compiles in the background: first in a process of its
own, which fills numba's cache without holding this one's interpreter, then
here, loading from that cache. It goes in stages, each compiled apart then
loaded here: the collision check's kernels (a few seconds on a fresh install),
the dynamics' (half a minute; app.server.physics_warmup), then the IK's. Until a
stage is loaded, whatever needs its kernels waits for it (:meth:`Warmup.wait_for`:
the collision watch, the IK's collision filter and a plan's check for
``collision``; the gravity torques and a motion's motor report for ``dynamics``;
a wait holds no interpreter, so the server keeps answering) rather than
compiling them here. Until it is ready the kinematics service runs
IK on the numpy engine without the closed form (:attr:`Warmup.engine`), the
terminal says so and the page shows "kinematics warming up" (``GET /api/engine``).
Everything else (tests, benchmarks, ``Builder.start``) waits for the compiled
engine as before (:meth:`Warmup.wait`), or warms in a thread while it is used
(:meth:`Warmup.start` without deferring: a solve then waits for its kernels).
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from typing import Literal

from app.kinematics.warmup import warm_up
from app.server.physics_warmup import warm_collision, warm_dynamics

State = Literal["cold", "warming", "ready", "failed"]
Stage = Literal["collision", "dynamics", "kinematics"]
STAGES: tuple[Stage, ...] = ("collision", "dynamics", "kinematics")
Say = Callable[[str], None]


def _quiet(_: str) -> None:
    pass


class Warmup:
    """One process's warm-up of the compiled kinematics (thread-safe)."""

    def __init__(self) -> None:
        self.state: State = "cold"
        self.deferred = False  # numpy until ready (robot-builder serve)
        self.seconds: float | None = None
        self.error = ""
        self._lock = threading.Lock()
        self._done = threading.Event()
        self._stages = {stage: threading.Event() for stage in STAGES}  # each one loaded
        self._child: subprocess.Popen | None = None

    @property
    def engine(self) -> Literal["compiled", "numpy"]:
        """The IK engine to use now: numpy while a deferred warm-up is not ready (a solve
        never waits for numba then), else the compiled one (which may wait for it)."""
        numpy = self.state == "failed" or (self.deferred and self.state != "ready")
        return "numpy" if numpy else "compiled"

    def status(self) -> dict:
        """What ``GET /api/engine`` answers: the state (a deferred warm-up not begun yet
        is already ``warming``: it begins once the server listens), the engine in use, the
        seconds the warm-up took (when ready) and one sentence for people."""
        state: State = "warming" if self.deferred and self.state == "cold" else self.state
        words = {
            "cold": "kinematics not compiled yet",
            "warming": "kinematics warming up: numba compiles the dynamics, collision and IK "
                       "kernels (a minute or two on a fresh install); until then IK runs on "
                       "the slower numpy engine",
            "ready": f"kinematics ready (compiled engine, warmed in {self.seconds or 0:.1f} s)",
            "failed": f"kinematics stay on the numpy engine: compiling failed ({self.error})",
        }
        return {"state": state, "engine": self.engine, "seconds": self.seconds,
                "message": words[state]}

    def defer(self) -> None:
        """Use the numpy engine until :meth:`start`'s warm-up is ready."""
        self.deferred = True

    def start(self, say: Say = _quiet, *, own_process: bool = False) -> None:
        """Warm up in a daemon thread (once a process; later calls do nothing);
        ``own_process``: compile in a child process first (it fills numba's cache),
        then load here. ``say`` hears the start and the end, in words."""
        with self._lock:
            if self.state != "cold":
                return
            self.state = "warming"
        threading.Thread(target=self._run, args=(say, own_process), name="kinematics-warmup",
                         daemon=True).start()

    def wait(self) -> None:
        """Block until the compiled kinematics are ready (or failed): warm up here when
        nothing has begun yet."""
        with self._lock:
            begin = self.state == "cold"
            if begin:
                self.state = "warming"
        if begin:
            self._run(_quiet, False)
        self._done.wait()

    def wait_for(self, stage: Stage) -> None:
        """Block until the ``stage``'s kernels are loaded (or the warm-up failed: they
        then compile at their first use): while a warm-up runs, or is deferred
        (``robot-builder serve`` starts it once it listens); at once when none is
        coming (a script, a test of one module: they compile at first use, as ever)."""
        if self.deferred or self.state != "cold":
            self._stages[stage].wait()

    def wait_collision(self) -> None:
        """:meth:`wait_for` the collision check's kernels."""
        self.wait_for("collision")

    def wait_dynamics(self) -> None:
        """:meth:`wait_for` the dynamics' kernels."""
        self.wait_for("dynamics")

    def stop(self) -> None:
        """Stop the child process compiling, if any (the server stops)."""
        child = self._child
        if child is not None and child.poll() is None:
            child.terminate()

    def _run(self, say: Say, own_process: bool) -> None:
        t = time.perf_counter()
        say(self.status()["message"])
        try:
            for stage in STAGES:
                if own_process:  # its failure is ours to find out below, loading here
                    self._compile_apart(stage)
                _warm(stage)
                self._stages[stage].set()
        except Exception as e:  # any failure leaves the numpy engine, said in words
            self.error = f"{type(e).__name__}: {e}"
            self.state = "failed"
        else:
            self.seconds = time.perf_counter() - t
            self.state = "ready"
        finally:
            for done in self._stages.values():  # (after a failure: compiled at first use)
                done.set()
            self._done.set()
        say(self.status()["message"])

    def _compile_apart(self, stage: Stage) -> None:
        """One stage's kernels compiled by a child process (filling numba's cache)."""
        self._child = subprocess.Popen(
            [sys.executable, "-m", "app.server.warmup", str(os.getpid()), stage],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self._child.wait()
        self._child = None


#: This process's warm-up (numba's kernels are per process).
WARMUP = Warmup()
#: Seconds between the child's looks at whether its server still runs.
PARENT_POLL = 0.5


def _warm(stage: Stage) -> float:
    """Compile (or load) one stage's kernels: the seconds it took."""
    warm = {"collision": warm_collision, "dynamics": warm_dynamics, "kinematics": warm_up}
    return warm[stage]()


def fill_cache(parent: int, stage: Stage = "kinematics") -> None:
    """The child process (``python -m app.server.warmup PARENT_PID STAGE``): compile the
    stage's kernels (``collision``, ``dynamics`` or ``kinematics``), filling numba's
    cache; exits at once when the server ``parent`` is gone (killed without stopping
    it), so no compile outlives its server."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()
    _warm(stage)


if __name__ == "__main__":
    fill_cache(int(sys.argv[1]), next((s for s in STAGES if sys.argv[2:] == [s]), "kinematics"))
