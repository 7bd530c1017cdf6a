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
        assert hit["closest"] is None  # pushed with the verdicts, before the distances
        got = api.get("/api/collisions").json()  # the pose stayed: its closest pair too
        assert got["closest"]["distance"] < 0 and got["closest"]["pair"] in hit["pairs"]
        same = ("revision", "colliding", "limbs", "pairs", "error")
        assert {k: hit[k] for k in same} == {k: got[k] for k in same}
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


def test_the_3d_view_draws_colliding_limbs_red_as_solids_too():
    """The solids (tubes, spheres, part meshes) of a colliding limb are red; shown after
    the report, shown before it, after a rebuild, and back in their own colours."""
    session = EditSession(load_assembly(PUMA), file="puma")
    viewer = Viewer(session, port=0)
    try:
        names = [limb.name for limb in session.assembly.limbs]
        assert len(viewer.solid_colors("forearm")) == 0  # not built before first shown
        viewer.show_colliding(["forearm", "pedestal"])
        viewer.set_draw("solids")  # built after the report: painted at once

        def red(name):
            c = viewer.solid_colors(name)
            assert len(c), name
            return bool((c == COLLIDING_RGB).all(axis=1).all())

        def own(name):
            return not (viewer.solid_colors(name) == COLLIDING_RGB).all(axis=1).any()

        assert red("forearm") and red("pedestal")
        assert all(own(n) for n in names if n not in ("forearm", "pedestal"))
        viewer.show_colliding(["forearm"])
        assert red("forearm") and own("pedestal")
        session.commit(lambda _: load_assembly(PUMA), origin="open")  # new solids
        assert red("forearm") and own("pedestal")
        viewer.show_colliding([])
        assert all(own(n) for n in names)
    finally:
        viewer.close()


def test_a_slider_move_into_collision_turns_the_solids_red(api):
    """End to end: the watch's report after a move reaches the 3D view's solids."""
    from app.collision import check
    viewer = Viewer(api.session, port=0)
    try:
        viewer.set_draw("both")
        api.app.state.collisions.subscribe(viewer.on_collisions)
        api.session.set_values(FOLDED)
        report = api.app.state.collisions.wait(30)
        assert report.colliding and "forearm" in report.limbs
        assert check(api.session.assembly).colliding.any()
        assert (viewer.solid_colors("forearm") == COLLIDING_RGB).all()
        assert (viewer.solid_colors("waist") != COLLIDING_RGB).any(axis=1).all()
    finally:
        viewer.close()


def test_a_check_waits_for_the_pages_pose_message_of_its_change(monkeypatch):
    """The pose goes out first: with a page connected, the collision worker checks a
    change only once the page's socket has sent its state message (at once after that),
    so the check never holds the interpreter while the pose message waits for it."""
    import asyncio
    import time

    from app.server import live_hub
    from app.server.collisions import CollisionWatch
    from app.server.scene import message

    monkeypatch.setattr(live_hub, "STATE_FIRST", 30.0)  # no timeout within the test
    session = EditSession(load_assembly(PUMA), file="puma")
    hub, watch = live_hub.Hub(session), CollisionWatch(session)
    hub.follow_collisions(watch)
    assert watch.wait(30).revision == session.current().revision  # no page: no wait

    async def page() -> tuple[int, int, int, float]:
        queue = hub.connect()
        await queue.get()  # the present state
        change = await asyncio.to_thread(session.set_values, FOLDED)
        kind, item = await queue.get()
        assert kind == POSE and item.change.revision == change.revision
        await asyncio.sleep(0.3)
        waiting = watch.report.revision  # not checked yet: its message is not sent
        t = time.perf_counter()
        item.text(message)
        hub.sent(queue, change.revision)  # what the socket's sender says once it sent it
        report = await asyncio.to_thread(watch.wait, 30)
        hub.disconnect(queue)
        return change.revision, waiting, report.revision, time.perf_counter() - t

    revision, waiting, checked, seconds = asyncio.run(page())
    watch.close()
    assert waiting < revision and checked == revision and seconds < 10


def test_a_pose_moving_on_gets_its_verdict_and_a_pose_that_stays_its_closest_pair(
        monkeypatch):
    """The watch checks every change's verdicts at once and the exact closest pair only
    of a pose that stays SETTLE seconds: a motion's frames (here 30 changes 5 ms apart,
    SETTLE made 1 s so that no stall of a loaded machine settles one) cost the verdicts
    alone, the pose they end on gets its distances too."""
    import time

    from app.server import collisions
    from app.server.collisions import CollisionWatch

    monkeypatch.setattr(collisions, "SETTLE", 1.0)
    session = EditSession(load_assembly(PUMA), file="puma")
    watch = CollisionWatch(session)
    reports = []
    watch.subscribe(reports.append)
    watch.wait(30)
    reports.clear()
    try:
        for k in range(30):
            session.set_values({"waist": k / 100, **(FOLDED if k == 29 else {})})
            time.sleep(0.005)
        last = watch.wait(30)
    finally:
        watch.close()
    revision = session.current().revision
    assert last.revision == revision and last.colliding and last.closest["distance"] < 0
    with_distances = [r.revision for r in reports if r.closest is not None]
    assert with_distances == [revision]  # none of the poses passed through
    first = next(r for r in reports if r.revision == revision)
    assert first.closest is None and first.pairs == last.pairs  # the verdict came first
