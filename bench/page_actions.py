"""Click to result in the builder page: add a limb, import a robot, open one, undo.

    .venv/bin/python bench/page_actions.py              # 5 rounds of each
    .venv/bin/python bench/page_actions.py --rounds 3 --no-viser

Headless Chromium (Playwright, Debian's /usr/bin/chromium) on the real server (the
Puma, a temporary workspace). Each time is taken inside the page with
``performance.now()``: from the button's click (``element.click()`` in the page) to
the first animation frame at which the result is on screen: the new limb's button in
the tree, the imported robot's name in the toolbar, the opened robot's file label,
the undone limb gone from the tree. ``--no-viser`` removes the 3D view's iframe first
(its WebGL runs on SwiftShader, on the page's main thread). Goal: 300 ms.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
from pathlib import Path

from app.engine.files import ROBOTS_DIR, assembly_to_dict
from app.formats import load_assembly
from app.server.run import Builder

GOAL_MS = 300.0
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]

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


def rounds(page, n: int, scara: dict) -> dict[str, list[float]]:
    times: dict[str, list[float]] = {"add limb": [], "import": [], "open": [], "undo": []}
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
            "i.dispatchEvent(new Event('change'))",
            f"document.getElementById('robot-name').value === 'imported {k}'"]))
        page.evaluate("""() => { const s = document.getElementById('robot-select');
            s.value = [...s.options].find((o) => o.textContent.startsWith('puma')
                                          || o.value.endsWith('puma')).value; }""")
        page.evaluate("window.confirm = () => true")
        times["open"].append(page.evaluate(TIMED, [
            "document.getElementById('open').click()",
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
            times = rounds(page, args.rounds, scara)
            chromium.close()
    finally:
        b.stop()
    print(f"click to result, ms ({args.rounds} rounds, 1280x800"
          f"{', no 3D view' if args.no_viser else ''}; goal {GOAL_MS:.0f} ms)")
    print(f"{'action':<10} {'median':>8} {'max':>8}")
    for what, ts in times.items():
        print(f"{what:<10} {statistics.median(ts):8.0f} {max(ts):8.0f}")


if __name__ == "__main__":
    main()
