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
