"""Click to result in the builder page: add a limb, import a robot, open one, undo.

    .venv/bin/python -m bench.page_actions              # 5 rounds of each
    .venv/bin/python -m bench.page_actions --rounds 3 --no-viser

Headless Chromium (Playwright, Debian's /usr/bin/chromium) on the real server (the
Puma, a temporary workspace). Each time is taken inside the page with
``performance.now()``: from the button's click (``element.click()`` in the page) to
the first animation frame at which the result is on screen: the new limb's button in
the tree, the imported robot's name in the toolbar, the opened robot's file label,
the undone limb gone from the tree. Imports: a JSON file (``import``), a zip of
a small URDF package with an STL and an OBJ mesh (``import zip``, the tests'
robot of tests/formats/packages.py) and a zip of example-robot-data's UR5 URDF
with its seven COLLADA meshes, 6.4 MB (``import UR5 zip``, when installed; beside
it ``open UR5``, the same robot opened from its JSON in the workspace, which
reads and draws the same meshes: the difference is what the zip costs).
``--no-viser`` removes the 3D view's iframe first (its WebGL runs on
SwiftShader, on the page's main thread). Goal: 300 ms.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import statistics
import tempfile
import zipfile
from pathlib import Path

from app.engine.files import ROBOTS_DIR, assembly_to_dict, save_assembly
from app.formats import load_assembly
from app.formats.bundle import import_bundle
from app.server.run import Builder

GOAL_MS = 300.0
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]

# The page asks before dropping unsaved changes (Open, New, Import): answered Discard at
# once, within the click (no dialog on a saved robot, or on a page that never asks).
DISCARD = ";document.querySelector('[data-testid=\"unsaved-discard\"]')?.click()"

# Click, then wait frame by frame until `done()` is true; the time in milliseconds.
TIMED = """async ([click, done]) => {
  const t0 = performance.now();
  (new Function(click))();
  const ok = new Function(`return (${done})`);
  while (!ok()) {
    if (performance.now() - t0 > 20000) return -1;
    await new Promise((r) => requestAnimationFrame(r));
  }
  return performance.now() - t0;
}"""


def ur5_zip() -> bytes | None:
    """example-robot-data's UR5 URDF and its visual meshes, zipped as a ROS package tree
    (``package://example-robot-data/robots/...``), or None when it is not installed."""
    try:
        from tests.formats.references import robots_dir

        root = robots_dir()
    except Exception:  # the test extra is not installed
        return None
    desc = root / "ur_description"
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(desc / "urdf" / "ur5_robot.urdf",
                "example-robot-data/robots/ur_description/urdf/ur5_robot.urdf")
        for mesh in sorted((desc / "meshes" / "ur5" / "visual").iterdir()):
            z.write(mesh, f"example-robot-data/robots/ur_description/meshes/ur5/visual/{mesh.name}")
    return buffer.getvalue()


def import_zip(page, name: str, data: bytes, robot_name: str) -> float:
    """Click to result of importing the zip ``data`` (a file input's change)."""
    page.evaluate("""([name, bytes]) => {
        window.__file = new File([new Uint8Array(bytes)], name); }""", [name, list(data)])
    return page.evaluate(TIMED, [
        "const dt = new DataTransfer(); dt.items.add(window.__file);"
        "const i = document.getElementById('import-file'); i.files = dt.files;"
        "i.dispatchEvent(new Event('change'))" + DISCARD,
        f"document.getElementById('robot-name').value === {json.dumps(robot_name)}"
        " && window.builder.drawn.revision === window.builder.state().revision"])


def rounds(page, n: int, scara: dict, zips: list[tuple[str, str, bytes, str]]
           ) -> dict[str, list[float]]:
    times: dict[str, list[float]] = {"add limb": [], "import": [], "open": [], "undo": []}
    for what, *_ in zips:
        times[what] = []
    if any(what == "import UR5 zip" for what, *_ in zips):
        times["open UR5"] = []
    for k in range(n):
        name = f"bench{k}"
        page.fill("#add-name", name)
        times["add limb"].append(page.evaluate(TIMED, [
            "document.getElementById('add-submit').click()",
            f"!!document.querySelector('[data-testid=\"limb-{name}\"]')"]))
        times["undo"].append(page.evaluate(TIMED, [
            "document.getElementById('undo').click()",
            f"!document.querySelector('[data-testid=\"limb-{name}\"]')"]))
        data = {**scara, "name": f"imported {k}"}
        page.evaluate("""text => { window.__file = new File([text], 'scara.json'); }""",
                      json.dumps(data))
        times["import"].append(page.evaluate(TIMED, [
            "const dt = new DataTransfer(); dt.items.add(window.__file);"
            "const i = document.getElementById('import-file'); i.files = dt.files;"
            "i.dispatchEvent(new Event('change'))" + DISCARD,
            f"document.getElementById('robot-name').value === 'imported {k}'"]))
        for what, name, data, robot_name in zips:
            times[what].append(import_zip(page, name, data, robot_name))
        if "open UR5" in times:  # the same robot from its JSON: what the zip adds
            page.evaluate("""() => { document.getElementById('robot-select').value =
                'workspace/ur5'; window.confirm = () => true; }""")
            times["open UR5"].append(page.evaluate(TIMED, [
                "document.getElementById('open').click()" + DISCARD,
                "window.builder.state().file === 'workspace/ur5'"
                " && window.builder.drawn.revision === window.builder.state().revision"]))
        page.evaluate("""() => { const s = document.getElementById('robot-select');
            s.value = [...s.options].find((o) => o.textContent.startsWith('puma')
                                          || o.value.endsWith('puma')).value; }""")
        page.evaluate("window.confirm = () => true")
        times["open"].append(page.evaluate(TIMED, [
            "document.getElementById('open').click()" + DISCARD,
            "window.builder.state().assembly.name.startsWith('Puma')"
            " && window.builder.drawn.revision === window.builder.state().revision"]))
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--no-viser", action="store_true", help="remove the 3D view's iframe")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    workspace = Path(tempfile.mkdtemp(prefix="bench-workspace-"))
    os.environ["ROBOT_BUILDER_WORKSPACE"] = str(workspace)
    scara = assembly_to_dict(load_assembly(ROBOTS_DIR / "scara.json"))
    from tests.formats.packages import package_zip

    zips = [("import zip", "pkg.zip", package_zip(), "packaged")]
    ur5 = ur5_zip()
    if ur5 is not None:
        zips.append(("import UR5 zip", "ur5.zip", ur5, "ur5"))
        imported, _ = import_bundle([("ur5.zip", ur5)], workspace / "imports")
        (workspace / "robots").mkdir(parents=True)
        save_assembly(imported.assembly, workspace / "robots" / "ur5.json")
    b = Builder(load_assembly(ROBOTS_DIR / "puma.json"), file="puma", port=0).start()
    try:
        with sync_playwright() as p:
            chromium = p.chromium.launch(executable_path="/usr/bin/chromium",
                                         args=CHROMIUM_ARGS)
            page = chromium.new_page(viewport={"width": 1280, "height": 800})
            page.goto(b.url)
            page.wait_for_function("window.builder && window.builder.drawn.revision >= 0")
            if args.no_viser:
                page.evaluate("document.getElementById('viewer').remove()")
            else:
                page.wait_for_timeout(2000)  # let viser's client load its scene
            times = rounds(page, args.rounds, scara, zips)
            chromium.close()
    finally:
        b.stop()
    print(f"click to result, ms ({args.rounds} rounds, 1280x800"
          f"{', no 3D view' if args.no_viser else ''}; goal {GOAL_MS:.0f} ms)")
    print(f"{'action':<15} {'median':>8} {'max':>8}")
    for what, ts in times.items():
        print(f"{what:<15} {statistics.median(ts):8.0f} {max(ts):8.0f}")


if __name__ == "__main__":
    main()
