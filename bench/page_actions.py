"""Click to result in the builder page, one column per checkout of the code.

    .venv/bin/python -m bench.page_actions                       # this checkout, 3 rounds
    .venv/bin/python -m bench.page_actions --checkout /tmp/before --checkout .
    .venv/bin/python -m bench.page_actions --rounds 5 --no-viser

For each checkout (a folder holding ``app/`` and ``web/``; default: this one) the
builder is started as its own process (``python -m app.cli serve`` with that folder on
``PYTHONPATH``, port 8180 on) over one temporary workspace that holds the Puma, the
seven-axis arm (robots/arm7.json, "iiwa-like", drawn as lines) and example-robot-data's
Panda imported with its ten COLLADA meshes (drawn as solids), and driven by headless
Chromium (Playwright, Debian's /usr/bin/chromium, 1280x800, the 3D view's WebGL on
SwiftShader; in a process of its own where the checkout frames it from the other
loopback name, docs/builder.md). Each time is taken inside the page with
``performance.now()``, from the click (``element.click()`` or the input's event,
dispatched in the page) to the first animation frame at which the result is on screen:

- ``add limb``: the new limb's button in the tree and the editor showing it;
- ``undo``: that limb gone from the tree;
- ``apply limits``: new limits typed for the forearm, Apply, until the session's
  revision is drawn and the status says so;
- ``slider``: a joint slider's input event until the projection is drawn at the
  revision that moved it;
- ``import``: a JSON file, until the robot's name is in the toolbar and it is drawn;
- ``open``: the Puma from the Open list, until it is drawn;
- ``IK drag arm7`` / ``IK drag Panda``: per move of a Shift-drag in the projection
  (the "Drag target" box): a pointer move, until the page has the IK's answer and has
  drawn it; the moves come one after the other (latencies, not queueing);
- ``playback``: Play of the Puma's home -> work motion at 1x (three times) until the
  page shows its end, against the motion's duration (1.00 is on time); ``playback
  start``: the click to the first frame drawn (ms); ``playback pace``: the first frame
  drawn to the last, against the duration (1.00: once started, it plays at its speed).

The machine is shared: the figures are noisy (the load is printed); compare the
columns of one run. Goals (docs/builder.md): every click 300 ms, undo and the slider
50 ms, an IK move with meshes 50 ms, playback on time.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PORT = 8180  # the bench's own range: 8180-8189
GOALS = {"undo": 50.0, "slider": 50.0, "IK drag Panda": 50.0}
GOAL_MS = 300.0
PLAYS = 3  # plays of the motion, each timed
RATIOS = ("playback", "playback pace", "playback frames")
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]

# The page asks before dropping unsaved changes (Open, New, Import): answered Discard at
# once, within the click (no dialog on a saved robot, or on a page that never asks).
DISCARD = ";document.querySelector('[data-testid=\"unsaved-discard\"]')?.click()"
DRAWN = "window.builder.drawn.revision === window.builder.state().revision"

# One animation frame, resolved once that frame's own callbacks (the page's drawing among
# them) and its rendering have run: a test made then sees what the frame put on screen. (A
# test inside a frame callback runs before the callbacks the page asked for during that
# frame's wait, and counted a frame late what that frame drew.)
FRAME = ("() => new Promise((r) => requestAnimationFrame(() => setTimeout(r, 0)))")

# Click, then wait frame by frame until `done()` is true; the time in milliseconds.
TIMED = """async ([click, done]) => {
  const frame = __FRAME__;
  const t0 = performance.now();
  (new Function(click))();
  const ok = new Function(`return (${done})`);
  while (!ok()) {
    if (performance.now() - t0 > 10000) return -1;
    await frame();
  }
  return performance.now() - t0;
}""".replace("__FRAME__", FRAME)


def panda_zip() -> bytes:
    """example-robot-data's Panda URDF and its visual meshes, zipped as a ROS package."""
    import io

    from tests.formats.references import robots_dir

    desc = robots_dir() / "panda_description"
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
        inside = "example-robot-data/robots/panda_description"
        z.write(desc / "urdf" / "panda.urdf", f"{inside}/urdf/panda.urdf")
        for mesh in sorted((desc / "meshes" / "visual").iterdir()):
            z.write(mesh, f"{inside}/meshes/visual/{mesh.name}")
    return buffer.getvalue()


def make_workspace() -> Path:
    """A workspace with the Puma, arm7 and the meshed Panda (imported once, by this
    checkout's code: the files are read the same by every checkout)."""
    from app.engine.files import ROBOTS_DIR, save_assembly
    from app.formats.bundle import import_bundle

    workspace = Path(tempfile.mkdtemp(prefix="bench-workspace-"))
    (workspace / "robots").mkdir(parents=True)
    for name in ("puma", "arm7"):
        shutil.copy(ROBOTS_DIR / f"{name}.json", workspace / "robots" / f"{name}.json")
    imported, _ = import_bundle([("panda.zip", panda_zip())], workspace / "imports")
    save_assembly(imported.assembly, workspace / "robots" / "panda.json")
    return workspace


class Server:
    """``python -m app.cli serve`` of one checkout, on its own port."""

    def __init__(self, checkout: Path, workspace: Path, port: int) -> None:
        env = {**os.environ, "PYTHONPATH": str(checkout), "ROBOT_BUILDER_WORKSPACE": str(workspace)}
        self.url = f"http://127.0.0.1:{port}/"
        # its messages to a file (a pipe nobody reads would stall a talkative server)
        self.log = tempfile.TemporaryFile()  # noqa: SIM115 - open while the server runs
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "serve", "puma", "--port", str(port),
             "--workspace", str(workspace)],
            cwd=checkout, env=env, stdout=subprocess.DEVNULL, stderr=self.log)
        deadline = time.monotonic() + 120
        while True:
            try:
                with urllib.request.urlopen(f"{self.url}api/engine", timeout=2) as r:
                    if json.load(r)["state"] in ("ready", "failed"):
                        break
            except OSError:
                pass
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the server of {checkout} did not start: {self.said()}")
            time.sleep(0.3)

    def call(self, method: str, path: str, body: object = None) -> object:
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(f"{self.url}api/{path}", data=data, method=method,
                                     headers={"Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=60) as r:
                return json.load(r)
        except urllib.error.HTTPError as e:
            raise RuntimeError(f"{method} /api/{path}: {e.code} {e.read()[:300]!r}; "
                               f"the server said: {self.said()}") from None

    def said(self) -> str:
        """The last of what the server wrote to stderr."""
        self.log.seek(0)
        return self.log.read().decode(errors="replace")[-3000:]

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.log.close()


def timed(page, click: str, done: str) -> float:
    t = page.evaluate(TIMED, [click, done])
    print(f"  {click[:60]!r}: {t:.0f} ms", file=sys.stderr, flush=True)
    return t


def open_robot(page, value: str) -> float:
    """Open ``value`` (workspace/name) from the Open list; click to drawn."""
    page.evaluate("v => { document.getElementById('robot-select').value = v; }", value)
    return timed(page, "document.getElementById('open').click()" + DISCARD,
                 f"window.builder.state().file === {json.dumps(value)} && {DRAWN}"
                 " && !window.builder.busy()")


def edit_round(page, k: int, times: dict[str, list[float]], scara: str) -> None:
    name = f"bench{k}"
    page.fill("#add-name", name)
    times["add limb"].append(timed(
        page, "document.getElementById('add-submit').click()",
        f"!!document.querySelector('[data-testid=\"limb-{name}\"]')"
        f" && document.getElementById('limb-selected').textContent === '{name}' && {DRAWN}"))
    times["undo"].append(timed(
        page, "document.getElementById('undo').click()",
        f"!document.querySelector('[data-testid=\"limb-{name}\"]') && {DRAWN}"))
    page.click('[data-testid="limb-forearm"]')
    page.fill("#limb-min", f"{-100 - k}")
    page.fill("#limb-max", f"{100 + k}")
    page.evaluate("window.__r = window.builder.state().revision")
    times["apply limits"].append(timed(
        page, "document.getElementById('limb-apply').click()",
        f"window.builder.state().revision > window.__r && {DRAWN} && !window.builder.busy()"))
    for step in range(5):  # slider moves one after the other
        page.evaluate("window.__r = window.builder.state().revision")
        times["slider"].append(timed(
            page, "const s = document.querySelector('[data-testid=\"slider-upper_arm\"]');"
            f"s.value = {10 + 5 * step + k}; s.dispatchEvent(new Event('input'))",
            "window.builder.drawn.revision > window.__r"))
    page.evaluate("text => { window.__file = new File([text], 'scara.json'); }", scara)
    times["import"].append(timed(
        page, "const dt = new DataTransfer(); dt.items.add(window.__file);"
        "const i = document.getElementById('import-file'); i.files = dt.files;"
        "i.dispatchEvent(new Event('change'))" + DISCARD,
        f"document.getElementById('robot-name').value === 'imported {k}' && {DRAWN}"))
    times["open"].append(open_robot(page, "workspace/puma"))


DRAG = """async ([moves, dx]) => {
  const c = document.getElementById('projection');
  const r = c.getBoundingClientRect();
  const x0 = r.left + r.width / 2, y0 = r.top + r.height / 2;
  const ev = (type, x, y) => c.dispatchEvent(new PointerEvent(type, {
    bubbles: true, clientX: x, clientY: y, pointerId: 1, shiftKey: true, isPrimary: true }));
  const ik = window.builderIK;
  // wait until the panel has the tool's reading
  const t = performance.now();
  const frame = __FRAME__;
  while (!ik.reading) { if (performance.now() - t > 20000) return []; await frame(); }
  ev('pointerdown', x0, y0);
  const out = [];
  for (let i = 1; i <= moves; i++) {
    const answered = ik.answered, t0 = performance.now();
    ev('pointermove', x0 + dx * i, y0);
    const b = window.builder;
    while (!(ik.answered > answered && b.drawn.revision === b.state().revision)) {
      if (performance.now() - t0 > 20000) { ev('pointerup', x0, y0); return out; }
      await frame();
    }
    out.push(performance.now() - t0);
  }
  ev('pointerup', x0 + dx * moves, y0);
  return out;
}""".replace("__FRAME__", FRAME)


def drag(page, server: Server, robot: str, draw: str, moves: int) -> list[float]:
    open_robot(page, f"workspace/{robot}")
    server.call("PUT", "view", {"draw": draw})
    page.wait_for_timeout(1500)  # viser's client draws the robot
    return page.evaluate(DRAG, [moves, 2])


PLAY = """async () => {
  const frame = __FRAME__;
  const play = document.getElementById('play');
  const t0 = performance.now();
  let frames = 0, seen = window.builder.drawn.revision, first = null;
  play.click();
  while (performance.now() - t0 < 30000) {
    await frame();
    if (window.builder.drawn.revision !== seen) {
      frames++;
      seen = window.builder.drawn.revision;
      if (first === null) first = performance.now() - t0;
    }
    const s = window.motion.status;
    if (!s.playing && s.t >= s.duration - 1e-9 && performance.now() - t0 > 50
        && window.builder.drawn.revision === window.builder.state().revision) break;
  }
  return [performance.now() - t0, frames, first];
}""".replace("__FRAME__", FRAME)


def playback(page, server: Server) -> tuple[float, float, int, float]:
    """(wall ms, duration ms, frames drawn, ms to the first frame drawn) of the Puma's
    home -> work at 1x."""
    open_robot(page, "workspace/puma")
    plan = server.call("POST", "motion/plan", {"keyframes": ["home", "work"]})
    assert isinstance(plan, dict)
    page.wait_for_function("() => !document.getElementById('play').disabled")
    page.wait_for_timeout(500)
    wall, frames, first = page.evaluate(PLAY)
    return wall, plan["duration"] * 1000, frames, wall if first is None else first


def measure(checkout: Path, workspace: Path, port: int, rounds: int, moves: int,
            no_viser: bool) -> dict[str, list[float]]:
    from playwright.sync_api import sync_playwright

    from app.engine.files import ROBOTS_DIR, assembly_to_dict
    from app.formats import load_assembly

    scara = assembly_to_dict(load_assembly(ROBOTS_DIR / "scara.json"))
    times: dict[str, list[float]] = {k: [] for k in (
        "add limb", "undo", "apply limits", "slider", "import", "open",
        "IK drag arm7", "IK drag Panda", "playback start", "playback", "playback pace",
        "playback frames")}
    server = Server(checkout, workspace, port)
    try:
        with sync_playwright() as p:
            chromium = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
            page = chromium.new_page(viewport={"width": 1280, "height": 800})
            page.on("dialog", lambda d: d.accept())
            page.goto(server.url)
            page.wait_for_function("window.builder && window.builder.drawn.revision >= 0")
            if no_viser:
                page.evaluate("document.getElementById('viewer').remove()")
            else:
                page.wait_for_timeout(2000)  # let viser's client load its scene
            for k in range(rounds):
                edit_round(page, k, times, json.dumps({**scara, "name": f"imported {k}"}))
            times["IK drag arm7"] = drag(page, server, "arm7", "lines", moves)
            times["IK drag Panda"] = drag(page, server, "panda", "solids", moves)
            for _ in range(PLAYS):
                wall, duration, frames, first = playback(page, server)
                times["playback"].append(wall / duration)
                times["playback pace"].append((wall - first) / duration)
                times["playback start"].append(first)
                times["playback frames"].append(frames / (wall / 1000))
            chromium.close()
    finally:
        server.stop()
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkout", action="append", type=Path,
                    help="a folder with app/ and web/ (repeatable: a column each; default: this)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--moves", type=int, default=15, help="IK drag moves per robot")
    ap.add_argument("--no-viser", action="store_true", help="remove the 3D view's iframe")
    args = ap.parse_args()
    checkouts = [c.resolve() for c in (args.checkout or [REPO])]
    workspace = make_workspace()
    columns = []
    try:
        for i, checkout in enumerate(checkouts):
            load = os.getloadavg()[0]
            own = workspace.with_name(f"{workspace.name}-{i}")  # a journal of its own
            shutil.copytree(workspace, own)
            try:
                columns.append((checkout, load, measure(checkout, own, PORT + i, args.rounds,
                                                        args.moves, args.no_viser)))
            finally:
                shutil.rmtree(own, ignore_errors=True)
    finally:
        shutil.rmtree(workspace, ignore_errors=True)
    print(f"click to result, median (max) ms; {args.rounds} rounds, 1280x800"
          f"{', no 3D view' if args.no_viser else ''}; goal {GOAL_MS:.0f} ms "
          "(undo, slider, IK drag Panda 50 ms; playback: wall time / duration, 1.00 on time)")
    for i, (checkout, load, _) in enumerate(columns):
        print(f"  [{i}] {checkout} (load {load:.2f})")
    print(f"{'action':<16}" + "".join(f"{f'[{i}]':>18}" for i in range(len(columns))))
    for what in columns[0][2]:
        cells = []
        for _, _, times in columns:
            ts = times.get(what) or []
            if not ts:
                cells.append(f"{'-':>18}")
            elif what in RATIOS:
                cells.append(f"{statistics.median(ts):>10.2f} ({max(ts):>5.2f})")
            else:
                cells.append(f"{statistics.median(ts):>10.0f} ({max(ts):>5.0f})")
        print(f"{what:<16}" + "".join(cells))
    print(f"playback ({PLAYS} plays): start, click to the first frame drawn (ms); playback, "
          "click to the last frame drawn / the motion's duration; pace, first to last frame "
          "drawn / duration (1.00: the motion plays at its own speed once started); frames, "
          "frames drawn a second while playing")


if __name__ == "__main__":
    main()
