"""What the 3D view draws reaches every page (app.server.viewer Viewer.watch_draw,
app.server.live_hub Hub.follow_draw): each change, whoever made it (a page's PUT,
viser's dropdown, a meshed robot opened), is heard once; a page connecting is told
the present mode; a page that fell behind gets only the last."""

from __future__ import annotations

import asyncio
import json

from app.engine.files import ROBOTS_DIR
from app.formats import load_assembly
from app.server.live_hub import DRAW, ERROR, POSE, Hub, supersede
from app.server.state import EditSession
from app.server.viewer import Viewer
from tests.formats.robots import meshed


def test_every_change_of_the_draw_mode_is_heard_once(tmp_path):
    viewer = Viewer(EditSession(load_assembly(ROBOTS_DIR / "puma.json")), port=0)
    try:
        heard: list[str] = []
        unwatch = viewer.watch_draw(heard.append)
        viewer.set_draw("lines")  # no change: nothing to hear
        viewer.set_draw("solids")
        viewer.set_draw("both")
        assert heard == ["solids", "both"]
        unwatch()
        viewer.set_draw("lines")
        assert heard == ["solids", "both"]
    finally:
        viewer.close()


def test_a_meshed_robot_opened_is_heard_as_both(tmp_path):
    session = EditSession(load_assembly(ROBOTS_DIR / "puma.json"))
    viewer = Viewer(session, port=0)
    try:
        heard: list[str] = []
        viewer.watch_draw(heard.append)
        session.commit(lambda _: meshed(tmp_path), history=False, origin="open")
        assert viewer.draw == "both" and heard == ["both"]
    finally:
        viewer.close()


def test_the_hub_tells_every_page_and_each_newcomer():
    session = EditSession(load_assembly(ROBOTS_DIR / "puma.json"))
    viewer = Viewer(session, port=0)
    hub = Hub(session)
    hub.follow_draw(viewer)

    async def pages() -> tuple[list, list]:
        early = hub.connect()
        viewer.set_draw("solids")
        await asyncio.sleep(0.05)  # the hub hands items to the loop thread-safely
        late = hub.connect()
        return ([early.get_nowait() for _ in range(early.qsize())],
                [late.get_nowait() for _ in range(late.qsize())])

    try:
        early, late = asyncio.run(pages())
    finally:
        viewer.close()
    assert draws(early) == [{"type": "draw", "draw": "lines"}, {"type": "draw", "draw": "solids"}]
    assert draws(late) == [{"type": "draw", "draw": "solids"}]


def draws(items: list) -> list[dict]:
    return [json.loads(text) for kind, text in items if kind == DRAW]


def test_a_page_behind_gets_the_last_draw_mode_only():
    assert supersede([(DRAW, "d1"), (POSE, "p1"), (DRAW, "d2"), (ERROR, "e")]) == [
        "p1", "d2", "e"]
