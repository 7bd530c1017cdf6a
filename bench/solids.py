"""Solids: the viser update of a joint move with solids drawn, and solid export sizes and times.

    .venv/bin/python bench/solids.py             # 40 moves per robot and mode
    .venv/bin/python bench/solids.py --moves 20

Viewer: a viser server bound to an edit session (app.server.viewer.Viewer, no
web app); a joint near the root is moved with ``EditSession.set_values`` (as the
sliders move it) and two times are taken: when the call returns (checked, posed,
every scene update queued, lines and solids alike) and when a websocket client
of viser receives the update (over loopback: "leaving the server", from above).
For each robot the draw modes lines, solids and both are run side by side. The
goal is one 60 Hz frame, 16.7 ms. Robots: the Puma from robots/, a random tree
of 1,000 bars (tubes and spheres: 5,000 tubes, 5,000 spheres), and the same tree
with a box mesh on every part (1,000 instances of one mesh).

Export: every library robot written as each solid format
(app.formats.meshes.export_solid), best of 3, and the file's size.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import viser

from app.engine.files import ROBOTS_DIR
from app.engine.model import Assembly, MeshItem
from app.formats import load_assembly
from app.formats.meshes import SOLID_SUFFIXES, export_solid
from app.server.state import EditSession
from app.server.viewer import Viewer
from bench.pose import robot
from bench.server_latency import FRAME_MS, Listener, quiet


def with_box_meshes(a: Assembly) -> Assembly:
    """``a`` with a 0.1 x 0.05 x 0.1 m box body on every shape (centred on the bar)."""
    T = [[1, 0, 0, 0.05], [0, 1, 0, 0.025], [0, 0, 1, 0.05], [0, 0, 0, 1]]
    box = MeshItem.create("bench box", "box", size=[0.1, 0.05, 0.1], transform=T)
    shapes = {k: replace(s, mesh=(box,)) for k, s in a.shapes.items()}
    return Assembly.create(a.name + " (boxes)", shapes, a.limbs)


def viewer_times(a: Assembly, mode: str, moves: int) -> tuple[list[float], list[float], int]:
    """(call ms, to viser's websocket ms, instances drawn) for ``moves`` moves in ``mode``."""
    session = EditSession(a)
    viewer = Viewer(session, port=0)
    try:
        viewer.set_draw(mode)
        listener = Listener(f"ws://127.0.0.1:{viewer.port}", [f"viser-v{viser.__version__}"])
        time.sleep(1.0)
        quiet([listener])
        joint = a.joint_names[0]
        lo, hi = a.joint_limits()[0]
        lo, hi = max(lo, -1.0), min(hi, 1.0)
        calls, arrivals = [], []
        for k in range(moves):
            value = lo + (hi - lo) * (k % 10) / 10 + 1e-3
            t0 = time.perf_counter()
            session.set_values({joint: value}, origin="bench")
            t1 = time.perf_counter()
            calls.append(1000 * (t1 - t0))
            arrivals.append(1000 * (listener.first_after(t0) - t0))
            time.sleep(0.02)
        listener.close()
        drawn = viewer._solids.instances if viewer._solids is not None else 0
        return calls, arrivals, drawn
    finally:
        viewer.close()


def table(head: list[str], rows: list[list[str]]) -> None:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    print(" | ".join(h.rjust(w) for h, w in zip(head, widths, strict=True)))
    print("-+-".join("-" * w for w in widths))
    for r in rows:
        print(" | ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))


def med(xs: list[float]) -> str:
    return f"{statistics.median(xs):.1f}"


def p90(xs: list[float]) -> str:
    return f"{sorted(xs)[int(0.9 * (len(xs) - 1))]:.1f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--moves", type=int, default=40)
    args = parser.parse_args()

    tree = robot(1000, "tree")
    robots = [("puma", load_assembly(ROBOTS_DIR / "puma.json")),
              ("tree of 1,000 bars", tree),
              ("1,000 bars, box meshes", with_box_meshes(tree))]
    rows = []
    for label, a in robots:
        for mode in ("lines", "solids", "both"):
            calls, arrivals, drawn = viewer_times(a, mode, args.moves)
            rows.append([label, mode, f"{drawn:,}", med(calls), p90(calls), med(arrivals),
                         p90(arrivals), f"{statistics.median(arrivals) / FRAME_MS:.2f}"])
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"viser update of one joint move ({args.moves} moves; goal {FRAME_MS:.1f} ms; "
          f"load average {load} on {os.cpu_count()} cores)")
    table(["robot", "draw", "instances", "call ms", "p90", "to viser ms", "p90", "frames"], rows)

    print("\nsolid export (best of 3)")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for path in sorted(ROBOTS_DIR.glob("*.json")):
            a = load_assembly(path)
            for suffix in SOLID_SUFFIXES:
                out = Path(tmp) / f"{path.stem}{suffix}"
                best = float("inf")
                for _ in range(3):
                    t = time.perf_counter()
                    mesh = export_solid(a, out)
                    best = min(best, time.perf_counter() - t)
                rows.append([path.stem.removesuffix(".chain"), suffix, f"{len(mesh.faces):,}",
                             f"{out.stat().st_size / 1024:.0f}", f"{best * 1000:.1f}"])
    table(["robot", "format", "triangles", "KiB", "ms"], rows)


if __name__ == "__main__":
    main()
