"""Opening and editing a long chain (1,000 and 3,000 limbs) through the API, with the 3D view.

    .venv/bin/python bench/big_robot.py                    # 1,000 and 3,000 limbs
    .venv/bin/python bench/big_robot.py --limbs 3000 --repo /work/main   # another checkout

One process as the server has it: the session, viser (and the IK gizmo), the
app, a page's /api/live socket, the compiled kernels warmed first (as the
server does before it listens); the requests through FastAPI's test client. For
each size: ``POST /api/robots/big/open`` (read the file, check it, draw it in
viser, answer the state), then ``PATCH /api/limbs/l7`` (an edit: the robot built and
checked anew, redrawn), then ``PUT /api/values`` (a slider move), each until the
page's live message has arrived. Goal: open and edit under 1 s at 3,000 limbs.
``--repo`` runs the same steps on another checkout's code (its .venv), to compare.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

#: The steps, run in the checkout under test (its own ``app`` package).
STEPS = r'''
import json, sys, time
from pathlib import Path
from fastapi.testclient import TestClient
from app.formats import load_assembly
from app.server.main import create_app
from app.server.state import EditSession
from app.server.viewer import Viewer
robots, parts, n = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3]
session = EditSession(load_assembly(robots / "arm.json", library=parts), file="arm")
viewer = Viewer(session, port=0)
app = create_app(session, viewer=viewer, robots=robots, parts=parts)
try:  # as app.server.run.Builder.start does before it listens
    from app.kinematics import compiled
    from app.kinematics.analytic import warm_up
    compiled.warm()
    warm_up()
except ImportError:  # a checkout from before the compiled engine
    pass
out = {}
with TestClient(app, base_url="http://127.0.0.1") as c, \
        c.websocket_connect("ws://127.0.0.1/api/live") as ws:
    ws.receive_text()
    for step, call in (
        ("open", lambda: c.post(f"/api/robots/big{n}/open")),
        ("edit", lambda: c.patch("/api/limbs/l7", json={"limits": [-2, 2]})),
        ("move", lambda: c.put("/api/values", json={"values": {"l5": 0.5}})),
    ):
        t = time.perf_counter()
        r = call()
        ws.receive_text()
        out[step] = time.perf_counter() - t if r.status_code == 200 else None
viewer.close()
print(json.dumps(out))
'''


def chain_file(n: int) -> dict:
    bar = {"points": [[0, 0, 0], [0, 0.01, 0], [0.01, 0, 0], [0.01, 0.01, 0]],
           "lines": [[0, 1], [0, 2], [2, 3]]}
    limbs = [{"name": "l0", "shape": "bar"}] + [
        {"name": f"l{i}", "shape": "bar", "parent": f"l{i - 1}", "parent_points": [2, 3],
         "points": [0, 1], "joint": "revolute", "value": 0.0, "limits": [-1, 1]}
        for i in range(1, n)]
    return {"format": "robot-builder.assembly", "version": 1, "name": f"chain of {n}",
            "shapes": {"bar": bar}, "limbs": limbs}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--limbs", type=int, nargs="+", default=[1000, 3000])
    parser.add_argument("--repo", type=Path, default=REPO)
    parser.add_argument("--timeout", type=float, default=300.0, help="seconds per size")
    args = parser.parse_args()
    print(f"a chain of N limbs through the API with viser, code of {args.repo}")
    print(f"{'limbs':>6} {'open':>9} {'edit':>9} {'move':>9}")
    with tempfile.TemporaryDirectory() as tmp:
        robots, parts = Path(tmp) / "robots", Path(tmp) / "parts"
        robots.mkdir()
        parts.mkdir()
        (robots / "arm.json").write_text((REPO / "tests" / "data" / "arm.json").read_text())
        for n in args.limbs:
            (robots / f"big{n}.json").write_text(json.dumps(chain_file(n)))
            try:
                done = subprocess.run(
                    [str(args.repo / ".venv" / "bin" / "python"), "-c", STEPS, str(robots),
                     str(parts), str(n)], cwd=args.repo, capture_output=True, text=True,
                    timeout=args.timeout,
                )
                t = json.loads(done.stdout.strip().splitlines()[-1])
                cells = [f"{t[k]:8.2f}s" if t[k] is not None else "  refused" for k in
                         ("open", "edit", "move")]
            except subprocess.TimeoutExpired:
                cells = [f"> {args.timeout:g} s", "", ""]
            except (json.JSONDecodeError, IndexError):
                cells = ["failed", "", ""]
                print(done.stderr[-2000:], file=sys.stderr)
            print(f"{n:>6} {cells[0]:>9} {cells[1]:>9} {cells[2]:>9}")


if __name__ == "__main__":
    main()
