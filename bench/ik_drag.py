"""Dragging the IK handle: from a handle update to the new pose leaving the server.

    .venv/bin/python -m bench.ik_drag               # 200 steps per robot
    .venv/bin/python -m bench.ik_drag --steps 50

The real builder (viser, the app and uvicorn in this process, free ports) with the
Puma (robots/puma.json) and the seven-axis arm (robots/arm7.json). A scripted drag
moves the handle's pose 1 mm a step along a straight line within reach (20 cm in 200
steps, the orientation kept) through ``IKHandle.drag``, the call viser's gizmo
callback makes. Per step, timed from that call: when the session publishes the
solved joints (the worker has solved and set the values, and every listener has been
told: viser's thread and the pages' senders take it from there), when a viser
websocket client receives it, and when a page's /api/live client receives its
message (both over loopback, bounding "leaving the server" from above). Each step
waits for the last before the next, so the times are latencies, not queueing. Then
the same drag flooded at 1 kHz, without waiting: how many poses were solved and how
many superseded ones were dropped, and whether the newest one was reached. Goal:
well under one 60 Hz frame (16.7 ms).
"""

from __future__ import annotations

import argparse
import threading
import time

import numpy as np
import viser

from app.engine.files import ROBOTS_DIR
from app.formats import load_assembly
from app.kinematics import compiled
from app.kinematics.jacobian import kinematics
from app.server.run import Builder
from app.server.state import Change
from app.server.viser_gate import HEADER
from bench.server_latency import FRAME_MS, Listener, quiet, summary

#: Each robot's start and drag direction (a line that stays within reach and limits).
ROBOTS = {
    "Puma (puma.json)": ("puma.json", [0.3, -0.8, 0.9, 0.2, 0.7, 0.1], (-1.0, 0.0, 0.0)),
    "7-axis arm (arm7.json)": ("arm7.json", [0.3, 0.5, 0.2, -0.9, 0.3, 0.6, 0.1],
                               (0.0, 0.0, -1.0)),
}


def line(b: Builder, q: list[float], direction: tuple, steps: int) -> list[np.ndarray]:
    """Tool poses 1 mm apart along ``direction`` from the tool pose at q."""
    T0 = kinematics(b.session.assembly).forward(q)[0, 0]
    out = []
    for k in range(steps):
        T = T0.copy()
        T[:3, 3] += 0.001 * (k + 1) * np.asarray(direction)
        out.append(T)
    return out


class Published:
    """A session listener noting when each handle answer is published."""

    def __init__(self, b: Builder) -> None:
        self.times: list[float] = []
        self.event = threading.Event()
        b.session.subscribe(self)

    def __call__(self, change: Change) -> None:
        if change.origin == "ik-handle":
            self.times.append(time.perf_counter())
            self.event.set()


def run(file: str, q: list[float], direction: tuple, steps: int) -> dict:
    b = Builder(load_assembly(ROBOTS_DIR / file), port=0).start()
    try:
        handle = b.app.state.ik_handle
        b.session.set_values(dict(zip(b.session.assembly.joint_names, q, strict=True)))
        published = Published(b)
        viser_ws = Listener(f"ws://127.0.0.1:{b.viewer.port}", [f"viser-v{viser.__version__}"],
                            {HEADER: b.viewer.secret})
        page_ws = Listener(f"ws://127.0.0.1:{b.port}/api/live")
        time.sleep(1.0)
        compiled.warmed.wait(600)  # the server warms the IK kernels as it starts
        quiet([viser_ws, page_ws])
        out: dict = {"solved": [], "viser": [], "page": []}
        reached = 0
        for k, T in enumerate(line(b, q, direction, steps)):
            published.event.clear()
            t0 = time.perf_counter()
            handle.drag(T, "start" if k == 0 else "end" if k == steps - 1 else "update")
            if not published.event.wait(5):
                raise TimeoutError("no answer from the handle")
            out["solved"].append(published.times[-1] - t0)
            out["viser"].append(viser_ws.first_after(t0) - t0)
            out["page"].append(page_ws.first_after(t0) - t0)
            handle.worker.wait_idle(5)
            reached += bool(handle.last[0].success)
        handle.worker.wait_idle(5)
        time.sleep(0.1)
        # The same drag back, flooded: poses arrive faster than they are solved.
        b.session.set_values(dict(zip(b.session.assembly.joint_names, q, strict=True)))
        handle.worker.wait_idle(5)
        done0, dropped0 = handle.worker.done, handle.worker.dropped
        poses = line(b, q, direction, steps)
        for k, T in enumerate(poses):
            handle.drag(T, "start" if k == 0 else "end" if k == steps - 1 else "update")
            time.sleep(0.001)
        handle.worker.wait_idle(10)
        final = kinematics(b.session.assembly).forward(b.session.assembly.joint_values())[0, 0]
        flood = {
            "solved": handle.worker.done - done0,
            "dropped": handle.worker.dropped - dropped0,
            "final_error": float(np.linalg.norm(final[:3, 3] - poses[-1][:3, 3])),
        }
        viser_ws.close()
        page_ws.close()
    finally:
        b.stop()
    ms = {k: [1000 * x for x in v] for k, v in out.items()}
    return {**ms, "reached": reached, "flood": flood}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args()
    rows = [(label, run(*spec, args.steps)) for label, spec in ROBOTS.items()]
    print(f"median / p95 in ms over a drag of {args.steps} steps of 1 mm (full pose); "
          f"goal: well under {FRAME_MS:.1f} ms (one 60 Hz frame)")
    header = ("robot", "reached", "solved+published", "viser client gets it",
              "page socket gets it", "flooded at 1 kHz: solved / dropped / final error")
    widths = (24, 8, 17, 21, 20, 30)
    print("  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)))
    for label, r in rows:
        f = r["flood"]
        cells = (label, f"{r['reached']}/{args.steps}", summary(r["solved"]),
                 summary(r["viser"]), summary(r["page"]),
                 f"{f['solved']} / {f['dropped']} / {f['final_error']:.1e} m")
        print("  ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)))


if __name__ == "__main__":
    main()
