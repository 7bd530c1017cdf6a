"""``POST /api/simulate``: the edited robot in MuJoCo, the session unchanged; the log
is the CLI's; refusals are 4xx with one sentence."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.engine.files import ROBOTS_DIR
from app.formats import load_assembly
from app.formats.simulation import hold_targets, simulate
from app.server.main import create_app
from app.server.state import EditSession


@pytest.fixture
def api(tmp_path):
    robots, parts = tmp_path / "robots", tmp_path / "parts"
    robots.mkdir()
    parts.mkdir()
    shutil.copy(ROBOTS_DIR / "puma.json", robots / "puma.json")
    session = EditSession(load_assembly(robots / "puma.json"), file="library/puma")
    app = create_app(session, robots=robots, parts=parts, workspace=tmp_path / "workspace")
    with TestClient(app, base_url="http://127.0.0.1") as client:
        client.session = session
        yield client


def test_a_held_pose_is_simulated_and_the_robot_stays(api):
    before = api.get("/api/assembly").json()
    revision = api.session.current().revision
    r = api.post("/api/simulate", json={"seconds": 1.0})
    assert r.status_code == 200, r.text
    log = r.json()
    assert log["revision"] == revision and len(log["time"]) == 100
    a = api.session.assembly
    local = simulate(a, hold_targets(a), 1.0).to_dict()
    for name in local["q"]:
        np.testing.assert_allclose(log["torque"][name], local["torque"][name], atol=1e-9)
    assert not any(log["saturated"].values())
    assert api.get("/api/assembly").json() == before
    heavy = api.post("/api/simulate", json={"seconds": 1.0, "payload": 5}).json()
    assert abs(heavy["torque"]["upper_arm"][-1]) > abs(log["torque"]["upper_arm"][-1]) + 1


def test_a_plan_is_tracked(api):
    """The page's own plan (POST /api/motion/plan, its JSON export) as the targets."""
    assert api.post("/api/motion/plan", json={"keyframes": ["home", "work"]}).status_code == 200
    plan = api.get("/api/motion/export.json").json()
    r = api.post("/api/simulate", json={"seconds": plan["duration"] + 0.5, "plan": plan})
    assert r.status_code == 200, r.text
    log = r.json()
    assert max(log["max_error"].values()) < 0.05
    final = {n: q[-1] for n, q in log["q"].items()}
    goal = dict(zip(plan["joints"], plan["positions"][-1], strict=True))
    assert all(abs(final[n] - goal[n]) < 0.02 for n in final)


@pytest.mark.parametrize(("body", "status", "words"), [
    ({"seconds": 0}, 422, "seconds"),
    ({"seconds": 1e6}, 422, "seconds"),
    ({"seconds": 1, "payload": -1}, 422, "payload"),
    ({"seconds": 1, "plan": {"format": "x"}}, 400, "must be a 'robot-builder.motion' JSON"),
    ({"seconds": 1, "plan": {"format": "robot-builder.motion", "joints": ["nope"],
                             "times": [0], "positions": [[0]]}}, 400, "names joint 'nope'"),
    ({"seconds": 1, "extra": 1}, 422, "extra"),
])
def test_refusals(api, body, status, words):
    before = api.get("/api/assembly").json()
    r = api.post("/api/simulate", json=body)
    assert r.status_code == status, r.text
    assert words in r.json()["detail"]
    assert api.get("/api/assembly").json() == before
