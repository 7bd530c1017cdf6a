"""Playback on the server: frames a second reached, and the time one frame takes.

    .venv/bin/python -m bench.playback

For the library's Puma and SCARA, plans their keyframe motion there and back
three times (joint space), plays it at 1x through a Player on an EditSession,
with and without viser's Viewer listening, and prints the frames committed a
second (the target is app.server.playback.RATE), the mean and worst time of
one frame (the session's commit with every listener), and the worst lag
between successive frames, side by side.
"""

from __future__ import annotations

import time

import numpy as np

from app.engine.files import ROBOTS_DIR
from app.formats import load_assembly
from app.motion.coordinated import plan_motion
from app.server.playback import ORIGIN, RATE, Player
from app.server.state import EditSession
from app.server.viewer import Viewer

ROBOTS = (("puma.json", "home", "work"), ("scara.json", "pick", "place"))


def run(file: str, a: str, b: str, with_viewer: bool) -> tuple[float, float, float, float]:
    assembly = load_assembly(ROBOTS_DIR / file)
    session = EditSession(assembly, file=file)
    viewer = Viewer(session, port=0) if with_viewer else None
    stamps: list[float] = []
    session.subscribe(lambda c: stamps.append(time.perf_counter()) if c.origin == ORIGIN else None)
    player = Player(session)
    player.load(plan_motion(session.assembly, [a, b, a, b, a, b, a]))
    durations: list[float] = []
    original = session.commit

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            durations.append(time.perf_counter() - t0)

    session.commit = timed  # type: ignore[method-assign]
    start = time.perf_counter()
    player.play()
    while player.status()["playing"]:
        time.sleep(0.01)
    wall = time.perf_counter() - start
    player.close()
    if viewer is not None:
        viewer.close()
    gaps = np.diff(stamps)
    return len(stamps) / wall, 1e3 * float(np.mean(durations)), 1e3 * max(durations), \
        1e3 * float(gaps.max())


def main() -> None:
    print(f"target {RATE:g} frames/s")
    print(f"{'robot':<12}{'viser':<7}{'frames/s':>10}{'frame ms':>10}{'worst ms':>10}"
          f"{'worst gap ms':>14}")
    for file, a, b in ROBOTS:
        for with_viewer in (False, True):
            fps, mean, worst, gap = run(file, a, b, with_viewer)
            print(f"{file:<12}{'yes' if with_viewer else 'no':<7}{fps:>10.1f}{mean:>10.2f}"
                  f"{worst:>10.2f}{gap:>14.1f}")


if __name__ == "__main__":
    main()
