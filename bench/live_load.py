"""Eight pages dragging sliders at once: latency of a slider move, HTTP under load, sockets.

    .venv/bin/python bench/live_load.py                 # 8 clients, 8 s
    .venv/bin/python bench/live_load.py --clients 4 --seconds 5
    .venv/bin/python bench/live_load.py --views         # each page with its 3D view open
    .venv/bin/python bench/live_load.py --repo ../old --repo . --rounds 3   # side by side

The real server (``robot-builder serve``: uvicorn, viser, the kinematics handle) in
a process of its own on a free loopback port, with the hexapod (18 joints), its
robots/ a temporary copy. Each client is a page's /api/live websocket that
drags its own joint at ``--rate`` moves a second (60: a mouse drag); two more
clients call the HTTP API (PUT /api/values, GET /api/assembly) in a loop. The
latency of a move is the time from sending it to the first state message that
shows it or a later move of the same client (the server merges moves that come
while one is applied: the newest wins, so a move may be answered by its
successor). After the drag the clients wait for the last state, so the backlog
left behind is measured too; a socket closed by the server counts as dropped.
With ``--views`` each page also has its 3D view open, as in the browser: viser's
websocket through the app's proxy (/viser), every message read and counted.
Goal: slider p99 at most 50 ms with 8 clients. Loopback only; at most 16
clients and 20 seconds.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import shutil
import socket
import subprocess
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from app.engine.files import PARTS_DIR, ROBOTS_DIR
from app.formats import load_assembly

ROBOT = "hexapod"
REPO = Path(__file__).resolve().parents[1]


def pct(values: list[float], q: float) -> float:
    """The q-th percentile (0..100) in milliseconds, nearest rank."""
    if not values:
        return float("nan")
    ordered = sorted(values)
    return 1000 * ordered[min(len(ordered) - 1, max(0, round(q / 100 * len(ordered)) - 1))]


async def view(url: str, origin: str, done: asyncio.Event, out: dict) -> None:
    """A page's 3D view: viser's websocket through the proxy, read until ``done``."""
    import viser

    async with connect(url, max_size=None, compression=None,
                       subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
                       additional_headers={"Origin": origin}) as ws:
        while not done.is_set():
            try:
                await asyncio.wait_for(ws.recv(), timeout=0.2)
            except TimeoutError:
                continue
            out["view_messages"] = out.get("view_messages", 0) + 1


async def page(url: str, origin: str, joint: str, lo: float, hi: float, rate: float,
               seconds: float, out: dict, view_url: str | None = None) -> None:
    """One page dragging ``joint`` back and forth (with its 3D view open when
    ``view_url`` is given); fills ``out`` with its figures."""
    done = asyncio.Event()
    viewing = (asyncio.create_task(view(view_url, origin, done, out))
               if view_url is not None else None)
    try:
        await drag(url, origin, joint, lo, hi, rate, seconds, out)
    finally:
        done.set()
        if viewing is not None:
            await viewing


async def drag(url: str, origin: str, joint: str, lo: float, hi: float, rate: float,
               seconds: float, out: dict) -> None:
    sent: list[tuple[float, float]] = []  # (value, time sent), values strictly new
    latencies: list[float] = []
    states = 0
    answered = 0  # moves up to this index have their latency
    dropped = False
    async with connect(url, max_size=None, compression=None,
                       additional_headers={"Origin": origin}) as ws:
        await ws.recv()  # the full state

        async def reader() -> None:
            nonlocal states, answered
            async for text in ws:
                message = json.loads(text)
                if message.get("type") != "state":
                    continue
                states += 1
                value = message["values"].get(joint)
                for k in range(len(sent) - 1, answered - 1, -1):
                    if sent[k][0] == value:
                        now = time.perf_counter()
                        latencies.extend(now - t for _, t in sent[answered:k + 1])
                        answered = k + 1
                        break

        task = asyncio.create_task(reader())
        start = time.perf_counter()
        k = 0
        try:
            while time.perf_counter() - start < seconds:
                phase = (k % 200) / 200  # a triangle wave between the limits
                value = lo + (hi - lo) * (2 * phase if phase < 0.5 else 2 - 2 * phase)
                value = round(value, 6) + k * 1e-9  # every value distinct
                sent.append((value, time.perf_counter()))
                await ws.send(json.dumps({"type": "values", "values": {joint: value},
                                          "gesture": f"load-{joint}", "id": k}))
                k += 1
                await asyncio.sleep(max(0.0, start + k / rate - time.perf_counter()))
            deadline = time.perf_counter() + 30  # wait for the backlog (bounded)
            while answered < len(sent) and time.perf_counter() < deadline and not task.done():
                await asyncio.sleep(0.01)
            backlog = time.perf_counter() - (start + seconds)
        except ConnectionClosed:
            dropped, backlog = True, float("nan")
        task.cancel()
        if task.done() and not task.cancelled() and isinstance(task.exception(),
                                                               ConnectionClosed):
            dropped = True
    out.update(sent=len(sent), states=states, latencies=latencies, dropped=dropped,
               unanswered=len(sent) - answered, backlog=backlog)


async def http_client(base: str, origin: str, joint: str, lo: float, hi: float, seconds: float,
                      out: list) -> None:
    async with httpx.AsyncClient(base_url=base, headers={"Origin": origin}, timeout=30) as c:
        start = time.perf_counter()
        k = 0
        while time.perf_counter() - start < seconds:
            t = time.perf_counter()
            if k % 2:
                r = await c.get("/api/assembly")
            else:
                value = lo + (hi - lo) * (k % 100) / 100
                r = await c.put("/api/values", json={"values": {joint: value}})
            r.raise_for_status()
            out.append(time.perf_counter() - t)
            k += 1


async def run(port: int, clients: int, rate: float, seconds: float, views: bool) -> dict:
    a = load_assembly(ROBOTS_DIR / f"{ROBOT}.json", library=PARTS_DIR)
    ranges = {j: a.limb(j).limits or (-1.0, 1.0) for j in a.joint_names}
    joints = list(a.joint_names)
    origin = f"http://127.0.0.1:{port}"
    url = f"ws://127.0.0.1:{port}/api/live"
    pages = [dict() for _ in range(clients)]
    http: list[float] = []
    view_url = f"ws://127.0.0.1:{port}/viser" if views else None
    tasks = [page(url, origin, joints[i], *ranges[joints[i]], rate, seconds, pages[i], view_url)
             for i in range(clients)]
    tasks += [http_client(origin, origin, joints[-1 - i], *ranges[joints[-1 - i]], seconds, http)
              for i in range(2)]
    await asyncio.gather(*tasks)
    latencies = [x for p in pages for x in p["latencies"]]
    return {
        "moves": sum(p["sent"] for p in pages), "states": sum(p["states"] for p in pages),
        "p50": pct(latencies, 50), "p99": pct(latencies, 99), "max": pct(latencies, 100),
        "unanswered": sum(p["unanswered"] for p in pages),
        "backlog": max(p["backlog"] for p in pages),
        "dropped": sum(p["dropped"] for p in pages),
        "http": len(http), "http_p50": pct(http, 50), "http_p99": pct(http, 99),
        "views": sum(p.get("view_messages", 0) for p in pages),
    }


def serve_and_load(repo: Path, clients: int, rate: float, seconds: float, views: bool) -> dict:
    """Start ``repo``'s server (its .venv) on the hexapod, load it, stop it: the figures."""
    with tempfile.TemporaryDirectory() as tmp:
        robots = Path(tmp) / "robots"
        robots.mkdir()
        shutil.copy(ROBOTS_DIR / f"{ROBOT}.json", robots)
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            port = probe.getsockname()[1]
        server = subprocess.Popen(
            [str(repo / ".venv" / "bin" / "python"), "-m", "app.cli", "serve",
             str(robots / f"{ROBOT}.json"), "--port", str(port)],
            cwd=repo, stdout=subprocess.PIPE, text=True,
            env={**os.environ, "ROBOT_BUILDER_ROBOTS": str(robots)},
        )
        try:
            assert server.stdout is not None and "open http" in server.stdout.readline()
            return asyncio.run(run(port, clients, rate, seconds, views))
        finally:
            server.terminate()
            server.wait(timeout=20)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=8, choices=range(1, 17))
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--rate", type=float, default=60.0, help="moves per second per client")
    parser.add_argument("--views", action="store_true",
                        help="each page also has its 3D view (viser's websocket) open")
    parser.add_argument("--repo", type=Path, action="append",
                        help="checkout whose server to load (its .venv); give it twice or more "
                        "to compare versions side by side, run in turn (default: this one)")
    parser.add_argument("--rounds", type=int, default=1, choices=range(1, 11),
                        help="runs of each server, taken in turn")
    args = parser.parse_args()
    seconds = min(args.seconds, 20.0)
    repos = args.repo or [REPO]
    views = ", each with its 3D view open" if args.views else ""
    print(f"{args.clients} pages dragging a joint each at {args.rate:g} moves/s for "
          f"{seconds:g} s{views}, 2 HTTP clients ({ROBOT}, loopback)")
    print(f"{'server of':<28} {'moves sent':>10} {'states got':>10} {'slider p50':>10} "
          f"{'p99':>8} {'max':>8} {'backlog':>8} {'unanswered':>10} {'dropped':>8} "
          f"{'HTTP reqs':>9} {'HTTP p50':>9} {'p99':>8}")
    p99s: dict[Path, list[float]] = {repo: [] for repo in repos}
    for _ in range(args.rounds):
        for repo in repos:
            r = serve_and_load(repo, args.clients, args.rate, seconds, args.views)
            p99s[repo].append(r["p99"])
            print(f"{str(repo)[-28:]:<28} {r['moves']:>10} {r['states']:>10} "
                  f"{r['p50']:>8.1f}ms {r['p99']:>6.1f}ms {r['max']:>6.1f}ms "
                  f"{r['backlog']:>7.2f}s {r['unanswered']:>10} {r['dropped']:>8} "
                  f"{r['http']:>9} {r['http_p50']:>7.1f}ms {r['http_p99']:>6.1f}ms", flush=True)
    first = float(np.median(p99s[repos[0]]))
    for repo in repos:
        p99 = float(np.median(p99s[repo]))
        ratio = f", {p99 / first:.2f} x the first" if len(repos) > 1 else ""
        print(f"{repo}: slider p99 median {p99:.1f} ms{ratio}; goal p99 <= 50 ms: "
              f"{'met' if p99 <= 50 else 'NOT met'}")


if __name__ == "__main__":
    main()
