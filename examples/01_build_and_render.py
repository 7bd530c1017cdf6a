"""Build a two-link arm in Python (parts, limbs, hinges) and draw it to PNG and SVG.

Shows: :class:`app.Shape` (a part: points and the lines between them),
:class:`app.Limb` (a part placed on its parent: the limb's two ``points`` sit on
the parent's two ``parent_points``, and the line through them is the hinge),
:func:`app.pose` (every limb's world transform) and the views' ``render_png`` /
``render_svg``. The robot is saved as an assembly file too, which
``robot-builder render FILE -o arm.png`` or the builder (``robot-builder serve``) opens.

Run from anywhere, with the project installed (or ``PYTHONPATH`` at the checkout)::

    python examples/01_build_and_render.py [OUT_DIR]

OUT_DIR defaults to $ROBOT_BUILDER_EXAMPLES_OUT, else a new temporary folder.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from app import Assembly, Limb, Shape, pose, save_assembly
from app.views import View, render_png, render_svg


def out_dir() -> Path:
    """The folder given as the first argument, $ROBOT_BUILDER_EXAMPLES_OUT, or a new temp dir."""
    given = sys.argv[1] if len(sys.argv) > 1 else os.environ.get("ROBOT_BUILDER_EXAMPLES_OUT")
    path = Path(given) if given else Path(tempfile.mkdtemp(prefix="robot-builder-example-"))
    path.mkdir(parents=True, exist_ok=True)
    return path


def bar(name: str, length: float, width: float, color: str) -> Shape:
    """A flat bar along x from 0 to ``length``: an outline of four corners, and two
    points on each end's hinge line (points 4, 5 at x=0 and 6, 7 at x=length, along z)."""
    w = width / 2
    points = [[0, -w, 0], [length, -w, 0], [length, w, 0], [0, w, 0],
              [0, 0, 0], [0, 0, 0.1], [length, 0, 0], [length, 0, 0.1]]
    lines = [[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [6, 7]]
    return Shape.create(name, points, lines, color)


def build() -> Assembly:
    """A base post with two links on vertical hinges (a planar arm, metres and radians)."""
    post = Shape.create("post", [[0, 0, 0], [0, 0, 0.3], [0, 0, 0.4]], [[0, 1], [1, 2]],
                        "#777777")
    shapes = {"post": post, "upper": bar("upper", 0.35, 0.06, "#3b7dd8"),
              "fore": bar("fore", 0.25, 0.04, "#d8843b")}
    limbs = [
        Limb("base", "post"),
        # the upper link's hinge line (its points 4, 5) sits on the post's top (1 -> 2)
        Limb("shoulder", "upper", parent="base", parent_points=(1, 2), points=(4, 5),
             value=0.4, limits=(-2.5, 2.5)),
        # the forearm's hinge (4, 5) on the upper link's far end (6, 7)
        Limb("elbow", "fore", parent="shoulder", parent_points=(6, 7), points=(4, 5),
             value=1.1, limits=(-2.5, 2.5)),
    ]
    return Assembly.create("two-link arm", shapes, limbs)


def main() -> int:
    out = out_dir()
    arm = build()
    posed = pose(arm)
    tip = posed.transforms[2] @ np.array([0.25, 0, 0, 1.0])  # the forearm's far end
    expected = 0.35 * np.array([np.cos(0.4), np.sin(0.4)]) \
        + 0.25 * np.array([np.cos(1.5), np.sin(1.5)])  # planar arm: angles add
    print(f"joints {arm.joint_names}, tip at {np.round(tip[:3], 4).tolist()} m "
          f"(closed form x, y {np.round(expected, 4).tolist()})")
    save_assembly(arm, out / "arm.json")
    (out / "arm.png").write_bytes(render_png(arm, view=View("perspective", 2.0, math.radians(30),
                                             math.radians(20)), width=640, height=480,
                                             title=arm.name))
    (out / "arm_top.svg").write_text(render_svg(arm, view=View("top")), encoding="utf-8")
    for name in ("arm.json", "arm.png", "arm_top.svg"):
        print(f"wrote {out / name} ({(out / name).stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
