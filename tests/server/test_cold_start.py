"""Cold start: ``robot-builder serve`` with an empty numba cache answers the page at once,
says "kinematics warming up", solves IK on the numpy engine meanwhile, answers the gravity
torques and the collision report once the warm-up's child has compiled their kernels
(never compiling them itself), and switches to the compiled engine once numba is done
(app.server.warmup); the switch itself, in-process."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import httpx
import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.engine.resources import ROBOTS_DIR
from app.formats import load_assembly
from app.server.main import create_app
from app.server.state import EditSession
from app.server.warmup import Warmup

REPO = Path(__file__).resolve().parents[2]
#: The page must answer within this many seconds of the server's start...
PAGE_WITHIN = 5.0
#: ...and a warm-up on a fresh install may take this long (minutes on a busy machine).
READY_WITHIN = 900.0
TARGET = [0.5, 0.1, 0.6]
#: The server's CPU seconds by the time the physics kernels are loaded (not compiled).
PHYSICS_CPU = 12.0


def cpu_seconds(pid: int) -> float:
    """User and system seconds process ``pid`` has run (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_serve_answers_at_once_with_an_empty_numba_cache(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(REPO), "NUMBA_CACHE_DIR": str(tmp_path / "numba"),
           "ROBOT_BUILDER_WORKSPACE": str(tmp_path / "workspace")}
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "puma", "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                            cwd=tmp_path)
    try:
        line = proc.stdout.readline()
        url = re.search(r"open (http://127\.0\.0\.1:\d+/)", line)
        assert url, line
        with httpx.Client(base_url=url.group(1), timeout=30) as client:
            page = client.get("/")
            wall, cpu = time.perf_counter() - start, cpu_seconds(proc.pid)
            assert page.status_code == 200 and "Robot Builder" in page.text
            status = client.get("/api/engine").json()
            assert status["state"] == "warming", status  # it did not wait for numba
            assert status["engine"] == "numpy" and "warming up" in status["message"]
            # The server's own time to the page, load-independent on a shared machine (the
            # warm-up compiles in a child process); and the wall clock on an idle one.
            assert cpu < PAGE_WITHIN, f"the page took {cpu:.1f} s of CPU ({wall:.1f} s)"
            busy = os.getloadavg()[0] > (os.cpu_count() or 1)
            assert busy or wall < PAGE_WITHIN, f"the page took {wall:.1f} s"
            assert "kinematics warming up" in proc.stdout.readline()  # said in the terminal
            answer = client.post("/api/kinematics/ik", json={"position": TARGET}).json()
            assert answer["success"] and answer["iterations"] > 0  # LM, numpy engine
            # The gravity torques (asked by the page at once) and the collision watch wait
            # for the dynamics' and collision kernels, compiled by the warm-up's child and
            # only loaded here: compiling them here costs over 30 s of CPU, holding the
            # interpreter (the server answered nothing meanwhile).
            gravity = client.get("/api/motors/gravity", timeout=READY_WITHIN)
            assert gravity.status_code == 200, gravity.text
            assert gravity.json()["torques"] and set(gravity.json()["torques"]) == set(
                gravity.json()["joints"])
            assert client.get("/api/collisions", timeout=READY_WITHIN).status_code == 200
            cpu = cpu_seconds(proc.pid)
            assert cpu < PHYSICS_CPU, f"the server ran {cpu:.1f} s of CPU: it compiled"
            deadline = time.perf_counter() + READY_WITHIN
            while status["state"] == "warming" and time.perf_counter() < deadline:
                time.sleep(0.5)
                status = client.get("/api/engine").json()
            assert status["state"] == "ready" and status["engine"] == "compiled", status
            assert "kinematics ready" in proc.stdout.readline()
            answer = client.post("/api/kinematics/ik", json={"position": TARGET}).json()
            assert answer["success"] and answer["iterations"] == 0  # the closed form
    finally:
        proc.terminate()
        proc.wait(20)


@pytest.fixture
def api(tmp_path):
    """The app over the Puma with a deferred warm-up of its own (not yet started)."""
    warmup = Warmup()
    warmup.defer()
    session = EditSession(load_assembly(ROBOTS_DIR / "puma.json"))
    app = create_app(session, robots=ROBOTS_DIR, workspace=tmp_path, warmup=warmup)
    with TestClient(app, base_url="http://127.0.0.1") as client:
        yield client, warmup, session


def test_a_deferred_warm_up_solves_on_numpy_until_ready(api):
    client, warmup, _ = api
    status = client.get("/api/engine").json()  # deferred: warming from the start
    assert (status["state"], status["engine"], status["seconds"]) == ("warming", "numpy", None)
    assert status["message"].startswith("kinematics warming up")
    # (IK's collision filter would wait for the warm-up's collision kernels: none here)
    before = client.post("/api/kinematics/ik", json={"position": TARGET,
                                                     "avoid_collisions": False}).json()
    assert before["success"] and before["iterations"] > 0
    reached = before["q"]
    warmup.wait()
    status = client.get("/api/engine").json()
    assert status["state"] == "ready" and status["engine"] == "compiled"
    assert status["seconds"] >= 0 and "kinematics ready" in status["message"]
    after = client.post("/api/kinematics/ik", json={"position": TARGET,
                                                    "avoid_collisions": False}).json()
    assert after["success"] and after["iterations"] == 0  # by formula, now
    np.testing.assert_allclose(after["q"], reached, atol=1e-6)  # the same configuration


def test_a_failed_warm_up_stays_on_numpy_and_says_why(api, monkeypatch):
    client, warmup, _ = api
    from app.server import warmup as module

    def broken() -> float:
        raise RuntimeError("no compiler here")

    monkeypatch.setattr(module, "warm_up", broken)
    heard: list[str] = []
    warmup.start(heard.append)
    warmup.wait()
    status = client.get("/api/engine").json()
    assert status["state"] == "failed" and status["engine"] == "numpy"
    assert "compiling failed (RuntimeError: no compiler here)" in status["message"]
    assert len(heard) == 2 and heard[0].startswith("kinematics warming up")
    assert heard[1] == status["message"]
    assert client.post("/api/kinematics/ik", json={"position": TARGET}).json()["success"]
