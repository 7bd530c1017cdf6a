"""The self-collision report reaches the pages over the live socket /api/live, newest
only, and the 3D view recolours the colliding limbs (docs/collision.md)."""

from __future__ import annotations

import json

import pytest
from fastapi.testclient import TestClient

from app.formats import load_assembly
from app.server.main import create_app
from app.server.routers.live import COLLISIONS, POSE, supersede
from app.server.state import EditSession
from app.server.viewer import COLLIDING_RGB, Viewer
from tests.server.conftest import REPO

PUMA = REPO / "robots" / "puma.json"
#: The Puma's forearm folded into its pedestal (examples/06_collision_and_gravity.py).
FOLDED = {"upper_arm": 0.79, "forearm": 1.5}


@pytest.fixture
def api(tmp_path):
    (tmp_path / "robots").mkdir()
    (tmp_path / "parts").mkdir()
    session = EditSession(load_assembly(PUMA), file="puma")
    app = create_app(session, robots=tmp_path / "robots", parts=tmp_path / "parts")
    with TestClient(app, base_url="http://127.0.0.1") as client:
        client.session = session
        yield client
    app.state.collisions.close()


def _report(ws, colliding: bool) -> dict:
    """The next collisions message whose verdict is ``colliding`` (others skipped)."""
    for _ in range(200):
        msg = json.loads(ws.receive_text())
        if msg["type"] == "collisions" and msg["colliding"] == colliding:
            return msg
    raise AssertionError("no collisions message of that verdict came")


def test_the_live_socket_carries_each_collision_and_its_end(api):
    with api.websocket_connect("ws://127.0.0.1/api/live") as ws:
        start = json.loads(ws.receive_text())
        assert start["type"] == "state"  # nothing collides: no report before a change
        ws.send_text(json.dumps({"type": "values", "values": FOLDED, "id": 1}))
        hit = _report(ws, True)
        assert ["pedestal", "forearm"] in hit["pairs"], hit["pairs"]
        assert {"forearm", "pedestal"} <= set(hit["limbs"])
        assert hit["closest"]["distance"] < 0
        assert hit == {"type": "collisions", **api.get("/api/collisions").json()}
        with api.websocket_connect("ws://127.0.0.1/api/live") as late:  # joins mid-collision
            assert json.loads(late.receive_text())["type"] == "state"
            assert json.loads(late.receive_text())["pairs"] == hit["pairs"]
        ws.send_text(json.dumps({"type": "values", "values": {"upper_arm": 0, "forearm": 0}}))
        back = _report(ws, False)
        assert back["pairs"] == [] and back["revision"] > hit["revision"]


def test_only_a_change_of_verdict_is_pushed(api):
    """Moves that change no verdict (distances only) send no collisions message."""
    with api.websocket_connect("ws://127.0.0.1/api/live") as ws:
        ws.receive_text()
        for k in range(1, 4):  # small moves, nothing collides
            ws.send_text(json.dumps({"type": "values", "values": {"waist": k / 100}, "id": k}))
            assert json.loads(ws.receive_text())["type"] != "collisions"
        api.session.set_values(FOLDED)
        assert _report(ws, True)["colliding"]


def test_a_page_behind_is_sent_only_the_newest_report():
    backlog = [(COLLISIONS, "a"), (POSE, "p"), (COLLISIONS, "b"), (COLLISIONS, "c")]
    assert supersede(backlog) == ["p", "c"]


def test_the_3d_view_recolours_only_the_limbs_whose_state_changed():
    session = EditSession(load_assembly(PUMA), file="puma")
    viewer = Viewer(session, port=0)
    try:
        names = [limb.name for limb in session.assembly.limbs]
        own = {name: {tuple(c.reshape(-1, 3)[0]) for c in viewer.drawn_colors(name)}
               for name in names}
        assert all(len(v) == 1 and COLLIDING_RGB not in v for v in own.values())

        def colours(name):
            return {tuple(c.reshape(-1, 3)[0]) for c in viewer.drawn_colors(name)}

        viewer.show_colliding(["forearm", "pedestal", "no such limb"])
        assert colours("forearm") == colours("pedestal") == {COLLIDING_RGB}
        assert all(colours(n) == own[n] for n in names if n not in ("forearm", "pedestal"))
        before = viewer.drawn_colors("pedestal")
        viewer.show_colliding(["pedestal", "forearm"])  # no change: nothing resent
        assert all(a is b for a, b in zip(viewer.drawn_colors("pedestal"), before, strict=True))
        forearm = viewer.drawn_colors("forearm")
        viewer.show_colliding(["forearm"])  # only the pedestal's state changed
        assert colours("pedestal") == own["pedestal"] and colours("forearm") == {COLLIDING_RGB}
        assert all(a is b for a, b in zip(viewer.drawn_colors("forearm"), forearm, strict=True))
        session.commit(lambda _: load_assembly(PUMA), origin="open")  # a rebuild, new handles
        assert colours("forearm") == {COLLIDING_RGB}  # the last report holds till the next
        assert colours("pedestal") == own["pedestal"]
        viewer.show_colliding([])
        assert all(colours(n) == own[n] for n in names)
    finally:
        viewer.close()
