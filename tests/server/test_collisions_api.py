"""``GET /api/collisions``: the self-collision report follows every change (a slider
move into a collision, a structural edit, undo), and names the pair (docs/collision.md)."""

from __future__ import annotations

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.collision import check
from app.server.collisions import CollisionWatch, report_of
from app.server.main import create_app
from app.server.state import EditSession
from tests.collision.robots import every_kind


@pytest.fixture
def api(tmp_path):
    (tmp_path / "robots").mkdir()
    (tmp_path / "parts").mkdir()
    session = EditSession(every_kind(tmp_path), file="k")
    app = create_app(session, robots=tmp_path / "robots", parts=tmp_path / "parts")
    with TestClient(app, base_url="http://127.0.0.1") as client:
        client.session = session
        yield client
    app.state.collisions.close()


def test_a_slider_move_into_a_collision_is_reported_and_undone(api):
    first = api.get("/api/collisions").json()
    start = check(api.session.assembly).summary(0)
    assert first["colliding"] == start["colliding"] and first["error"] is None
    assert first["closest"]["pair"] == start["closest"]["pair"]
    state = api.put("/api/values", json={"values": {"cap": 2.6, "blob": 2.6}}).json()
    got = api.get("/api/collisions").json()
    assert got["revision"] == state["revision"]
    assert got["colliding"] and got["pairs"] == [["base", "blob"]]
    assert got["limbs"] == ["base", "blob"]
    assert got["closest"]["pair"] == ["base", "blob"] and got["closest"]["distance"] < 0
    api.post("/api/undo")
    back = api.get("/api/collisions").json()
    assert back["pairs"] == first["pairs"] and back["revision"] > got["revision"]


def test_allowing_the_pair_in_an_edit_clears_it(api):
    api.put("/api/values", json={"values": {"cap": 2.6, "blob": 2.6}})
    api.session.commit(lambda a: a.with_allowed_collisions([["base", "blob"]]))
    got = api.get("/api/collisions").json()
    assert not got["colliding"] and got["pairs"] == []
    assert ["base", "blob"] != got["closest"]["pair"]


def test_a_robot_whose_geometry_cannot_be_built_says_why(tmp_path):
    a = every_kind(tmp_path)
    (tmp_path / "blob.stl").unlink()
    session = EditSession(a, file="k")
    watch = CollisionWatch(session)
    try:
        report = watch.wait(10)
        assert report.error and "blob.stl" in report.error and not report.colliding
    finally:
        watch.close()


def test_watchers_hear_each_report_and_the_hot_path_only_hands_over(tmp_path):
    session = EditSession(every_kind(tmp_path), file="k")
    watch = CollisionWatch(session)
    heard = []
    watch.subscribe(heard.append)
    try:
        watch.wait(10)
        rng = np.random.default_rng(0)
        for _ in range(5):
            session.set_values({"cap": float(rng.uniform(-2, 2))})
        report = watch.wait(10)
        assert report.revision == session.current().revision
        assert heard and heard[-1] == report
        assert report == report_of(session.current()).__class__(
            **{**report_of(session.current()).to_dict(), "seconds": report.seconds})
    finally:
        watch.close()


def test_a_part_put_with_its_collision_is_checked_by_it_and_bad_items_are_refused(api):
    api.put("/api/values", json={"values": {"cap": 2.6, "blob": 2.6}})
    blob = api.session.assembly.shapes["blob"]
    body = {"points": blob.points.tolist(), "lines": blob.lines.tolist(), "collision": []}
    state = api.put("/api/shapes/blob", json=body).json()
    assert state["assembly"]["shapes"]["blob"]["collision"] == []
    got = api.get("/api/collisions").json()
    assert not got["colliding"] and all("blob" not in p for p in got["pairs"])
    before = api.session.assembly
    bad = api.put("/api/shapes/blob", json={**body, "collision": [{"capsule": [0.1]}]})
    assert bad.status_code == 400
    assert bad.json()["detail"] == "shape 'blob': collision item 0: capsule must be 2 numbers"
    assert api.session.assembly is before
    ok = api.put("/api/shapes/blob", json={**body, "collision": [
        {"capsule": [0.05, 0.3], "transform": np.eye(4).tolist()}]})
    assert ok.status_code == 200
    assert api.get("/api/collisions").json()["revision"] == ok.json()["revision"]
