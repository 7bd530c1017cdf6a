"""Cold start: seconds from ``robot-builder serve`` to the page, with an empty numba cache.

    .venv/bin/python bench/cold_start.py                      # this tree
    .venv/bin/python bench/cold_start.py --tree /work/main    # another checkout, side by side

For each tree, starts the server (``python -m app.cli serve``, the Puma) in a
subprocess with ``NUMBA_CACHE_DIR`` pointing at a new empty folder, and prints
the seconds until ``GET /`` first answers, until ``GET /api/engine`` says the
compiled kinematics are ready (where the tree has that route; otherwise the
page's answer already waited for them), and then a second start on the now
filled cache. One run on a shared machine: the figures are noisy, compare the
rows of one run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]


def get(url: str) -> tuple[int, bytes] | None:
    try:
        with urllib.request.urlopen(url, timeout=2) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, b""
    except OSError:
        return None


def start(tree: Path, cache: Path, port: int, timeout: float) -> dict[str, float | None]:
    """Start the server of ``tree`` on ``port`` with numba's cache in ``cache``: the
    seconds to the page's first answer and to the compiled kinematics being ready."""
    env = {**os.environ, "PYTHONPATH": str(tree), "NUMBA_CACHE_DIR": str(cache),
           "ROBOT_BUILDER_WORKSPACE": str(cache / "workspace")}
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", str(port)], cwd=cache,
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    page = ready = None
    try:
        while time.perf_counter() - t0 < timeout and proc.poll() is None:
            if page is None:
                answer = get(f"http://127.0.0.1:{port}/")
                if answer is not None and answer[0] == 200:
                    page = time.perf_counter() - t0
            if page is not None:
                answer = get(f"http://127.0.0.1:{port}/api/engine")
                if answer is None or answer[0] == 404:  # no such route: warm before listening
                    ready = page
                elif answer[0] == 200 and json.loads(answer[1])["state"] == "ready":
                    ready = time.perf_counter() - t0
                if ready is not None:
                    break
            time.sleep(0.1)
    finally:
        proc.terminate()
        proc.wait(timeout=20)
    return {"page": page, "ready": ready}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tree", action="append", type=Path,
                        help="checkout to start (repeatable; default this one)")
    parser.add_argument("--timeout", type=float, default=300.0)
    parser.add_argument("--port", type=int, default=8128,
                        help="port of the cold start (the warm one uses the next)")
    args = parser.parse_args()
    rows = []
    for tree in args.tree or [HERE]:
        with tempfile.TemporaryDirectory(prefix="cold-start-") as tmp:
            cache = Path(tmp)
            cold = start(tree.resolve(), cache, args.port, args.timeout)
            warm = start(tree.resolve(), cache, args.port + 1, args.timeout)
        rows.append((str(tree), cold, warm))
    show = lambda s: "-" if s is None else f"{s:7.1f}"  # noqa: E731
    print(f"{'tree':<28} {'cold: page':>11} {'cold: ready':>12} {'warm: page':>11} "
          f"{'warm: ready':>12}   (seconds from start, empty numba cache first)")
    for tree, cold, warm in rows:
        print(f"{tree:<28} {show(cold['page']):>11} {show(cold['ready']):>12} "
              f"{show(warm['page']):>11} {show(warm['ready']):>12}")


if __name__ == "__main__":
    main()
