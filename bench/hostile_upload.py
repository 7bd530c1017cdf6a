"""A zip of meshes over the triangle limit (issue 23, item 4): time and memory of the
upload and of the drawings after it, this code against another checkout side by side.

    .venv/bin/python bench/hostile_upload.py                         # this checkout
    .venv/bin/python bench/hostile_upload.py --repo /work/main       # and another one
    .venv/bin/python bench/hostile_upload.py --meshes 4 --triangles 8300000   # the audit's

Each checkout runs in a subprocess of its own (its ``app`` on the path): it builds
the zip (a URDF whose links name ``--meshes`` OBJ files of ``--triangles`` faces
each, a few KB zipped), posts it to ``/api/import/files`` through the test client
(no viser), then asks for ``/api/render.png`` twice. It prints the seconds of each
and the growth of the process's peak memory (ru_maxrss). The machine is shared:
figures are noisy, compare the two rows of one run. Before the fix every draw
parsed the meshes again (and the upload answered 200 with no warning); after it the
upload refuses each mesh from its line count and says so, and no draw parses it.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

CHILD = r"""
import io, json, resource, shutil, sys, tempfile, time, zipfile
from pathlib import Path
from fastapi.testclient import TestClient
from app.formats import load_assembly
from app.server.main import create_app
from app.server.state import EditSession

meshes, triangles = int(sys.argv[1]), int(sys.argv[2])
links = "".join(f'<link name="l{k}"><visual><geometry><mesh filename="m{k}.obj"/>'
                f'</geometry></visual></link>' for k in range(meshes))
joints = "".join(f'<joint name="j{k}" type="revolute"><parent link="l{k}"/>'
                 f'<child link="l{k + 1}"/><axis xyz="0 0 1"/></joint>' for k in range(meshes - 1))
obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\n" + b"f 1 2 3\n" * triangles
buffer = io.BytesIO()
with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
    z.writestr("r.urdf", f'<robot name="r">{links}{joints}</robot>')
    for k in range(meshes):
        z.writestr(f"m{k}.obj", obj)
data = buffer.getvalue()
del obj
tmp = Path(tempfile.mkdtemp())
(tmp / "robots").mkdir(); (tmp / "parts").mkdir()
shutil.copy(Path("tests/data/arm.json"), tmp / "robots" / "arm.json")
app = create_app(EditSession(load_assembly(tmp / "robots" / "arm.json")), robots=tmp / "robots",
                 parts=tmp / "parts", workspace=tmp / "ws")
rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
out = {"zip_bytes": len(data)}
with TestClient(app, base_url="http://127.0.0.1") as c:
    t = time.perf_counter()
    r = c.post("/api/import/files", files=[("files", ("big.zip", data))])
    out["upload_s"] = time.perf_counter() - t
    out["status"] = r.status_code
    out["warnings"] = len(r.json().get("warnings", [])) if r.status_code == 200 else -1
    for k in (1, 2):
        t = time.perf_counter()
        c.get("/api/render.png")
        out[f"draw{k}_s"] = time.perf_counter() - t
out["rss_growth_mb"] = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0) / 1024
shutil.rmtree(tmp, ignore_errors=True)
print(json.dumps(out))
"""


def run(repo: Path, meshes: int, triangles: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(repo), "NUMBA_CACHE_DIR": "/tmp/numba-bench"}
    done = subprocess.run([sys.executable, "-c", CHILD, str(meshes), str(triangles)],
                          cwd=repo, env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repo", type=Path, default=None, help="another checkout to compare")
    parser.add_argument("--meshes", type=int, default=1)
    parser.add_argument("--triangles", type=int, default=2_100_000)
    args = parser.parse_args()
    rows = [("this", REPO)] + ([("other", args.repo)] if args.repo else [])
    print(f"{args.meshes} OBJ of {args.triangles:,} triangles in one zip")
    print(f"{'code':6} {'zip KB':>7} {'status':>6} {'warn':>4} {'upload s':>9} {'draw 1 s':>9} "
          f"{'draw 2 s':>9} {'RSS +MB':>8}")
    for label, repo in rows:
        r = run(repo, args.meshes, args.triangles)
        print(f"{label:6} {r['zip_bytes'] / 1024:7.0f} {r['status']:6} {r['warnings']:4} "
              f"{r['upload_s']:9.2f} {r['draw1_s']:9.2f} {r['draw2_s']:9.2f} "
              f"{r['rss_growth_mb']:8.0f}")


if __name__ == "__main__":
    main()
