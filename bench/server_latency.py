"""Builder latency: a slider change to the viser update leaving the server, and a slider
drag in the browser to the page's redraw, for the Puma and a 1,000-limb tree of bars.

    .venv/bin/python bench/server_latency.py            # 60 moves per robot
    .venv/bin/python bench/server_latency.py --moves 20 --no-browser

Server side (one process, the real server on free ports): a joint is moved the way
the page's websocket and viser's GUI move it (``EditSession.set_values``), and three
times are taken from that call: when it returns (the new assembly checked, posed, the
viser frame poses queued and the page message built), when a websocket client of
viser receives the update, and when a page's /api/live client receives its message
(both over loopback, so they bound "leaving the server" from above). Goal: one 60 Hz
frame, 16.7 ms.

Browser side: headless Chromium (Playwright) on the builder page drags the joint's
range input with the mouse, one step at a time; the page records, for each step, the
time from its ``input`` event to the frame drawn after the server's answer
(``window.builder.latencies``), once with the page as it is and once with the 3D view's
iframe removed: the viser client is same-origin, so it shares the page's main thread,
and without a GPU its WebGL runs on SwiftShader. Goal: 50 ms.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import statistics
import threading
import time

import viser
from websockets.asyncio.client import connect

from app.engine.files import ROBOTS_DIR
from app.engine.model import Assembly
from app.formats import load_assembly
from app.server.run import Builder
from app.server.viser_gate import HEADER
from bench.pose import robot

FRAME_MS = 1000 / 60
BROWSER_GOAL_MS = 50.0
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]


class Listener:
    """A websocket client in its own thread, noting the arrival time of every message."""

    def __init__(self, url: str, subprotocols: list[str] | None = None,
                 headers: dict[str, str] | None = None) -> None:
        self.headers = headers or {}
        self.arrivals: list[float] = []
        self._ready = threading.Event()
        self._stop = False
        self._thread = threading.Thread(target=asyncio.run, args=(self._run(url, subprotocols),),
                                        daemon=True)
        self._thread.start()
        self._ready.wait(10)

    async def _run(self, url: str, subprotocols: list[str] | None) -> None:
        async with connect(url, subprotocols=subprotocols, max_size=None, compression=None,
                           additional_headers=self.headers) as ws:
            self._ready.set()
            while not self._stop:
                try:
                    await asyncio.wait_for(ws.recv(), timeout=0.2)
                except TimeoutError:
                    continue
                self.arrivals.append(time.perf_counter())

    def first_after(self, t: float, timeout: float = 5.0) -> float:
        deadline = time.perf_counter() + timeout
        while time.perf_counter() < deadline:
            later = [a for a in self.arrivals[-8:] if a > t]
            if later:
                return later[0]
            time.sleep(0.0002)
        raise TimeoutError("no message arrived")

    def close(self) -> None:
        self._stop = True
        self._thread.join(2)


def quiet(listeners: list[Listener], seconds: float = 0.3) -> None:
    """Wait until no message has arrived for ``seconds``."""
    while any(ls.arrivals and time.perf_counter() - ls.arrivals[-1] < seconds for ls in listeners):
        time.sleep(0.05)


def server_side(b: Builder, joint: str, moves: int) -> dict[str, list[float]]:
    viser_ws = Listener(f"ws://127.0.0.1:{b.viewer.port}", [f"viser-v{viser.__version__}"],
                        {HEADER: b.viewer.secret})  # viser admits the proxy's secret only
    page_ws = Listener(f"ws://127.0.0.1:{b.port}/api/live")
    time.sleep(1.0)
    quiet([viser_ws, page_ws])
    lo, hi = b.session.assembly.joint_limits()[b.session.assembly.joint_names.index(joint)]
    lo, hi = max(lo, -1.0), min(hi, 1.0)
    out: dict[str, list[float]] = {"call": [], "viser": [], "page": []}
    for k in range(moves):
        value = lo + (hi - lo) * (k % 10) / 10 + 1e-3
        t0 = time.perf_counter()
        b.session.set_values({joint: value}, origin="bench")
        t1 = time.perf_counter()
        out["call"].append(t1 - t0)
        out["viser"].append(viser_ws.first_after(t0) - t0)
        out["page"].append(page_ws.first_after(t0) - t0)
        time.sleep(0.02)
    viser_ws.close()
    page_ws.close()
    return {k: [1000 * x for x in v] for k, v in out.items()}


def browser_side(b: Builder, joint: str, moves: int, *, view3d: bool = True) -> list[float]:
    """Per-step latencies (ms) of a mouse drag; ``view3d=False`` removes the viser iframe
    first, to tell the page's own cost from the software-rendered 3D view's."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
        page = chromium.new_page(viewport={"width": 1500, "height": 900})
        page.set_default_timeout(120_000)
        page.goto(b.url)
        page.wait_for_function("window.builder && window.builder.drawn.revision >= 0")
        page.wait_for_timeout(1500)  # let the 3D view connect and settle
        if not view3d:
            page.evaluate("document.getElementById('viewer').remove()")
            page.wait_for_timeout(300)
        box = page.get_by_test_id(f"slider-{joint}").bounding_box()
        y = box["y"] + box["height"] / 2
        x0 = box["x"] + box["width"] * 0.3
        page.mouse.move(x0, y)
        page.mouse.down()
        step = box["width"] * 0.4 / moves
        for k in range(1, moves + 1):
            count = page.evaluate("window.builder.latencies.length")
            page.mouse.move(x0 + step * k, y)
            page.wait_for_function(f"window.builder.latencies.length > {count}", timeout=120_000)
        page.mouse.up()
        latencies = page.evaluate("window.builder.latencies")
        chromium.close()
    return latencies


def summary(ms: list[float]) -> str:
    ms = sorted(ms)
    p95 = ms[min(len(ms) - 1, int(0.95 * len(ms)))]
    return f"{statistics.median(ms):6.2f} / {p95:6.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--moves", type=int, default=60)
    parser.add_argument("--no-browser", action="store_true")
    args = parser.parse_args()
    cases: list[tuple[str, Assembly]] = [
        ("Puma (robots/puma.json)", load_assembly(ROBOTS_DIR / "puma.json")),
        ("random tree of 1,000 bars", robot(1000, "tree")),
    ]
    rows = []
    for label, assembly in cases:
        b = Builder(assembly, port=0).start()
        try:
            joint = assembly.joint_names[0]
            server = server_side(b, joint, args.moves)
            browser = [] if args.no_browser else browser_side(b, joint, args.moves)
            alone = [] if args.no_browser else browser_side(b, joint, args.moves, view3d=False)
        finally:
            b.stop()
        rows.append((label, len(assembly.limbs), server, browser, alone))

    print(f"median / p95 in ms over {args.moves} moves of the first joint; "
          f"goals: server {FRAME_MS:.1f} ms (one 60 Hz frame), browser {BROWSER_GOAL_MS:.0f} ms; "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")
    header = ("robot", "limbs", "set_values returns", "viser client gets it",
              "page socket gets it", "drag->redraw", "same, no 3D iframe")
    widths = (26, 5, 18, 20, 19, 17, 18)
    print("  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)))
    for label, limbs, server, browser, alone in rows:
        cells = (label, str(limbs), summary(server["call"]), summary(server["viser"]),
                 summary(server["page"]), summary(browser) if browser else "(skipped)",
                 summary(alone) if alone else "(skipped)")
        print("  ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)))


if __name__ == "__main__":
    main()
