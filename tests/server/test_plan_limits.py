"""Planning joints without a motor (app/server/plan_limits.py): the page's limits, the
drive's where a joint has one, and refusals in the page's words (no CLI flags)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.engine.drive import default_jerk
from app.engine.errors import ModelError
from app.formats import load_assembly
from app.motion.keyframes import save_keyframe
from app.server.main import create_app
from app.server.plan_limits import AxisLimit, plan_limits
from app.server.state import EditSession

DATA = Path(__file__).parents[1] / "data"
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def arm(tmp_path):
    """The test arm (no drives) with keyframes a (straight) and b (shoulder at 0.5 rad)."""
    straight = load_assembly(DATA / "arm.json").with_values({"shoulder": 0.0, "elbow": 0.0})
    a = save_keyframe(straight, "a")
    a = save_keyframe(a.with_values({"shoulder": 0.5}), "b")
    session = EditSession(a, file="library/arm")
    app = create_app(session, robots=tmp_path, parts=tmp_path, workspace=tmp_path / "ws")
    return session, TestClient(app, base_url="http://127.0.0.1")


def test_a_robot_without_motors_plans_with_the_pages_limits(arm):
    _, api = arm
    refused = api.post("/api/motion/plan", json={"keyframes": ["a", "b"]})
    assert refused.status_code == 400
    detail = refused.json()["detail"]
    assert detail == ("joints 'shoulder', 'elbow' have no motor: give their speed and "
                      "acceleration in the Motion panel's joint limits (or a drive in the "
                      "Motor panel)")
    assert "--" not in detail
    v, a = math.radians(45), math.radians(180)
    limits = {"shoulder": {"speed": v, "acceleration": a},
              "elbow": {"speed": 1.0, "acceleration": 2.0}}
    plan = api.post("/api/motion/plan", json={"keyframes": ["a", "b"], "limits": limits}).json()
    # a trapezoid over 0.5 rad reaching v: 0.5 / v + v / a (closed form)
    assert plan["duration"] == pytest.approx(0.5 / v + v / a, abs=0.011)
    half = api.post("/api/motion/plan", json={"keyframes": ["a", "b"], "limits": {
        **limits, "shoulder": {"speed": v / 2, "acceleration": a}}}).json()
    assert half["duration"] == pytest.approx(0.5 / (v / 2) + (v / 2) / a, abs=0.011)


@pytest.mark.parametrize("limits, sentence", [
    ({"shoulder": {"speed": 1.0, "acceleration": 1.0}},
     "joint 'elbow' has no motor: give its speed and acceleration"),
    ({"shoulder": {"speed": 1, "acceleration": 1}, "elbow": {"speed": 1, "acceleration": 1},
      "base": {"speed": 1, "acceleration": 1}}, "limits were given for 'base', which is not"),
    ({"shoulder": {"speed": 0, "acceleration": 1}}, "limits.shoulder.speed: Input should be"),
    ({"shoulder": {"speed": 1}}, "limits.shoulder.acceleration: Field required"),
])
def test_bad_limits_are_refused_and_change_nothing(arm, limits, sentence):
    session, api = arm
    before = session.current().revision
    r = api.post("/api/motion/plan", json={"keyframes": ["a", "b"], "limits": limits})
    assert r.status_code in (400, 422) and r.json()["detail"].startswith(sentence), r.json()
    assert session.current().revision == before
    assert api.get("/api/motion/plan").status_code == 400  # no plan kept


def test_a_drive_wins_over_the_pages_limits():
    scara = load_assembly(REPO / "robots" / "scara.json")  # every moving joint has a drive
    given = {"arm1": AxisLimit(speed=0.1, acceleration=0.2)}
    out = plan_limits(scara, given)
    assert out.shape == (len(scara.joint_names), 3)
    for k, name in enumerate(scara.joint_names):
        d = scara.limb(name).drive
        assert np.allclose(out[k], [d.speed_limit, d.acceleration_limit, d.jerk_limit])
    with pytest.raises(ModelError, match="limits were given for 'nope'"):
        plan_limits(scara, {"nope": given["arm1"]})
    arm = load_assembly(DATA / "arm.json")
    mine = plan_limits(arm, {"shoulder": given["arm1"], "elbow": given["arm1"]})
    assert np.allclose(mine, [[0.1, 0.2, float(default_jerk(0.1, 0.2))]] * 2)
