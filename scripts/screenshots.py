"""Screenshots of the builder for the docs: docs/builder-1280x800.png and
docs/builder-1920x1080.png, and docs/builder-ur5.png (an imported URDF drawn with
its meshes), taken in Debian's headless Chromium by Playwright.

    .venv/bin/python scripts/screenshots.py

The real server on free ports opens the Puma from the shipped library, with a
throwaway workspace (nothing is saved); the waist is selected in the limb tree, the
3D view is given a few seconds to draw (SwiftShader, no GPU). Then the UR5 of
example-robot-data (a test dependency) is imported from its URDF, posed, and
drawn as solids and lines together.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
os.environ["ROBOT_BUILDER_WORKSPACE"] = tempfile.mkdtemp(prefix="robot-builder-shots-")

from playwright.sync_api import sync_playwright  # noqa: E402

from app.engine.resources import ROBOTS_DIR  # noqa: E402
from app.formats import load_assembly  # noqa: E402
from app.server.run import Builder  # noqa: E402
from tests.server.browser import CHROMIUM_ARGS  # noqa: E402

SIZES = ((1280, 800), (1920, 1080))
#: The UR5's pose in the picture (joint names of its URDF), radians.
UR5_POSE = {"shoulder_lift_joint": -1.0, "elbow_joint": 1.2, "wrist_1_joint": -0.8}


def settle(page) -> None:
    """Give viser's client time to draw, and close its notice of software WebGL."""
    page.wait_for_timeout(6000)
    notice = page.frame_locator("#viewer").locator("[class*=closeButton]")
    if notice.count():
        notice.first.click()
        page.wait_for_timeout(800)


def ur5_shot(chromium) -> None:
    """The UR5 imported from example-robot-data's URDF, with its meshes."""
    from app.formats.urdf import read_urdf
    from tests.formats.references import robots_dir

    urdf = robots_dir() / "ur_description/urdf/ur5_robot.urdf"
    b = Builder(read_urdf(urdf).assembly, file=None, port=0).start()
    try:
        page = chromium.new_page(viewport={"width": 1280, "height": 800})
        page.goto(b.url)
        page.wait_for_function("window.builder && window.builder.drawn.revision >= 0")
        for url, body in (("/api/values", {"values": UR5_POSE}), ("/api/view", {"draw": "both"})):
            page.request.put(b.url.rstrip("/") + url, data=body)
        page.request.post(b.url.rstrip("/") + "/api/view/fit")
        settle(page)
        out = REPO / "docs" / "builder-ur5.png"
        page.screenshot(path=str(out))
        print(f"wrote {out.relative_to(REPO)}")
    finally:
        b.stop()


def main() -> None:
    b = Builder(load_assembly(ROBOTS_DIR / "puma.json"), file="library/puma", port=0).start()
    try:
        with sync_playwright() as p:
            chromium = p.chromium.launch(executable_path="/usr/bin/chromium",
                                         args=CHROMIUM_ARGS)
            for width, height in SIZES:
                page = chromium.new_page(viewport={"width": width, "height": height})
                page.goto(b.url)
                page.wait_for_function("window.builder && window.builder.drawn.revision >= 0")
                page.get_by_test_id("limb-waist").click()
                settle(page)
                out = REPO / "docs" / f"builder-{width}x{height}.png"
                page.screenshot(path=str(out))
                print(f"wrote {out.relative_to(REPO)}")
                page.close()
            b.stop()
            ur5_shot(chromium)
            chromium.close()
    finally:
        b.stop()


if __name__ == "__main__":
    main()
