"""kill -9 during saves: the saved robot stays whole, and the next start removes the
temporary files of the saves that were cut short.

    .venv/bin/python bench/kill_saves.py              # 5 kills
    .venv/bin/python bench/kill_saves.py --kills 5 --limbs 3000

Each round starts the real server (``robot-builder serve``, loopback, a temporary
workspace) on a big chain saved in the workspace, has two clients save it over
and over (PUT /api/robots/big?overwrite=true, atomic: temporary file, fsync,
rename), and sends the server SIGKILL at a random moment. Then it counts what
was left: the temporary files (``.big.json.*.tmp``) and whether the workspace's
robots/big.json still loads; the next round's start must remove those
temporaries. Goal: no torn file, no temporary file left
after a start.
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import socket
import subprocess
import tempfile
import threading
import time
from pathlib import Path

import httpx

from app.engine.files import PARTS_DIR, save_assembly
from app.engine.model import Assembly, Limb, Shape
from app.formats import load_assembly

REPO = Path(__file__).resolve().parents[1]


def chain(n: int) -> Assembly:
    """A chain of ``n`` small bars, each hung on the previous one's far end."""
    bar = Shape.create("bar", [[0, 0, 0], [0, 0.01, 0], [0.01, 0, 0], [0.01, 0.01, 0]],
                       [[0, 1], [0, 2], [2, 3]])
    limbs = [Limb("l0", "bar")] + [Limb(f"l{i}", "bar", f"l{i - 1}", (2, 3), (0, 1))
                                   for i in range(1, n)]
    return Assembly.create("big", {"bar": bar}, limbs)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start(workspace: Path) -> tuple[subprocess.Popen, int]:
    port = free_port()
    proc = subprocess.Popen(
        [str(REPO / ".venv" / "bin" / "python"), "-m", "app.cli", "serve",
         str(workspace / "robots" / "big.json"), "--port", str(port),
         "--workspace", str(workspace)],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
    )
    assert proc.stdout is not None and "open http" in proc.stdout.readline()
    return proc, port


def temporaries(robots: Path) -> list[Path]:
    return sorted(robots.glob(".*.tmp"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kills", type=int, default=5, choices=range(1, 31))
    parser.add_argument("--limbs", type=int, default=3000)
    args = parser.parse_args()
    rng = random.Random(0)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        workspace = Path(tmp) / "workspace"
        robots = workspace / "robots"
        robots.mkdir(parents=True)
        save_assembly(chain(args.limbs), robots / "big.json")
        size = (robots / "big.json").stat().st_size
        left_before = 0
        for k in range(args.kills + 1):
            proc, port = start(workspace)
            left_after_start = len(temporaries(robots))
            if k == args.kills:  # the last start only checks the cleaning
                rows.append((k, left_before, left_after_start, 0, True))
                proc.terminate()
                proc.wait(timeout=20)
                break
            saves, stop = [0], threading.Event()

            def save(port: int = port, saves: list = saves, stop: threading.Event = stop) -> None:
                with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30) as c:
                    while not stop.is_set():
                        try:
                            if c.put("/api/robots/big?overwrite=true").status_code == 200:
                                saves[0] += 1
                        except httpx.HTTPError:
                            return

            workers = [threading.Thread(target=save, daemon=True) for _ in range(2)]
            for w in workers:
                w.start()
            deadline = time.monotonic() + 120
            while saves[0] < 1 and time.monotonic() < deadline:  # saving is under way
                time.sleep(0.01)
            time.sleep(rng.uniform(0.0, 1.5))
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(timeout=20)
            stop.set()
            for w in workers:
                w.join(timeout=30)
            try:
                load_assembly(robots / "big.json", library=PARTS_DIR)
                whole = True
            except Exception:
                whole = False
            rows.append((k, left_before, left_after_start, saves[0], whole))
            left_before = len(temporaries(robots))
    print(f"kill -9 during saves of a {args.limbs}-limb robot ({size} bytes), "
          f"{args.kills} kills, 2 clients saving")
    print(f"{'round':>5} {'tmp before start':>17} {'tmp after start':>16} "
          f"{'saves before kill':>18} {'file whole':>11}")
    for k, before, after, saves, whole in rows:
        print(f"{k:>5} {before:>17} {after:>16} {saves:>18} {'yes' if whole else 'NO':>11}")
    torn = sum(not r[4] for r in rows)
    left = sum(r[2] for r in rows)
    cut = sum(r[1] for r in rows)
    print(f"torn files: {torn}; temporaries left by kills: {cut}; left after a start: {left}")


if __name__ == "__main__":
    main()
