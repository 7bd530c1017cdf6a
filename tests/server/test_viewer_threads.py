"""The viewer drawn from two threads at once: the viewer's own (it follows the session,
app.server.latest.Deferred, rebuilding viser's scene for every new robot) and a request's
(``PUT /api/view``, the draw mode). A mode set while a rebuild swaps the handles must
neither fail (it did: "Cannot assign to 'visible' on a removed LineSegmentsHandle", a 500
from ``PUT /api/view`` seen by bench/page_actions.py) nor leave the new robot drawn in
another mode than the one set last."""

from __future__ import annotations

import threading

from app.engine.files import ROBOTS_DIR
from app.formats import load_assembly
from app.server.state import EditSession
from app.server.viewer import Viewer

MODES = ("lines", "solids", "both")


def test_draw_modes_set_during_rebuilds_never_fail_and_the_last_one_holds():
    puma, arm7 = (load_assembly(ROBOTS_DIR / f"{n}.json") for n in ("puma", "arm7"))
    session = EditSession(puma)
    viewer = Viewer(session, port=0, deferred=True)
    failures: list[BaseException] = []
    done = threading.Event()

    def flip() -> None:
        i = 0
        while not done.is_set():
            try:
                viewer.set_draw(MODES[i % 3])
            except BaseException as e:  # the failure is what is tested
                failures.append(e)
                return
            i += 1

    flipper = threading.Thread(target=flip)
    flipper.start()
    try:
        for k in range(60):
            session.commit(lambda _, k=k: arm7 if k % 2 == 0 else puma)
            done.wait(0.005)
    finally:
        done.set()
        flipper.join()
    try:
        assert not failures, repr(failures[0])
        assert viewer.wait_idle(timeout=10)
        viewer.set_draw("solids")
        assert viewer.draw == "solids"
        nodes = viewer.server.scene._handle_from_node_name  # viser's own record of its scene
        lines = [h for n, h in nodes.items() if n.endswith(("/lines", "/points"))]
        assert lines and not any(h.visible for h in lines)
    finally:
        viewer.close()


def test_a_new_robot_is_drawn_in_3d_once_the_pages_state_message_is_sent(monkeypatch):
    """A rebuild of viser's scene holds Python's lock for tens of milliseconds: the
    viewer (on its own thread) draws a change of structure only once every connected
    page's socket has sent that change's state (app.server.live_hub Hub.follow_view),
    which the rebuild had held back as long."""
    import asyncio

    from app.server import live_hub
    from app.server.scene import message

    monkeypatch.setattr(live_hub, "STATE_FIRST", 30.0)  # no timeout within the test
    puma, arm7 = (load_assembly(ROBOTS_DIR / f"{n}.json") for n in ("puma", "arm7"))
    session = EditSession(puma)
    viewer = Viewer(session, port=0, deferred=True)
    hub = live_hub.Hub(session)
    hub.follow_view(viewer)

    async def page() -> tuple[bool, bool]:
        queue = hub.connect()
        await queue.get()  # the present state
        change = await asyncio.to_thread(session.commit, lambda _: arm7)
        kind, item = await queue.get()
        assert kind == live_hub.FULL and item.change.revision == change.revision
        waiting = await asyncio.to_thread(viewer.wait_idle, 0.3)  # not drawn: not sent
        item.text(message)
        hub.sent(queue, change.revision)  # what the socket's sender says once it sent it
        drawn = await asyncio.to_thread(viewer.wait_idle, 10)
        hub.disconnect(queue)
        return waiting, drawn

    try:
        waiting, drawn = asyncio.run(page())
        assert not waiting and drawn
        assert viewer.node_name(arm7.limbs[-1].name)  # the new robot is in the scene
        session.commit(lambda _: puma)  # no page connected: drawn at once
        assert viewer.wait_idle(timeout=10)
    finally:
        viewer.close()
