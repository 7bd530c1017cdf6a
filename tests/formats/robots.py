"""Robots written for the format tests: trees, prismatic and fixed joints, several roots,
non-zero datums (and, where the engine has them, twists and mimics)."""

from __future__ import annotations

import numpy as np

from app.engine.model import Assembly, Limb, Shape

#: An L-shaped bar: hinge points 0 -> 1 along z, a side arm to 2, a point off the lines.
BAR = Shape.create("bar", [[0, 0, 0], [0, 0, 0.3], [0.2, 0, 0.3], [0.1, 0.05, 0.15]],
                   [[0, 1], [1, 2]], "#4a90d9")
#: A crooked bracket: no hinge along a coordinate axis.
CROOK = Shape.create("crook", [[0.01, 0.02, 0], [0.11, -0.03, 0.2], [-0.1, 0.15, 0.25]],
                     [[0, 1], [1, 2], [2, 0]], "#e07b39")


def _root_transform(angle: float, offset) -> tuple:
    c, s = np.cos(angle), np.sin(angle)
    T = np.array([[c, -s, 0, offset[0]], [s, c, 0, offset[1]], [0, 0, 1, offset[2]], [0, 0, 0, 1]])
    return tuple(map(tuple, T.tolist()))


def tree() -> Assembly:
    """A body with two legs of three limbs each (revolute, prismatic and fixed mixed)."""
    limbs = [Limb("body", "crook")]
    for side, pp in (("left", (0, 1)), ("right", (1, 2))):
        limbs += [
            Limb(f"{side}_hip", "bar", "body", pp, (0, 1), "revolute", 0.3, 0.1, (-1.5, 1.5)),
            Limb(f"{side}_knee", "crook", f"{side}_hip", (1, 2), (0, 2), "prismatic", 0.05,
                 0.0, (-0.1, 0.2)),
            Limb(f"{side}_foot", "bar", f"{side}_knee", (2, 1), (1, 3), "fixed"),
        ]
    limbs.append(Limb("tail", "bar", "body", (2, 0), (3, 0), "revolute", -0.4, 0.2))
    return Assembly.create("test tree", {"bar": BAR, "crook": CROOK}, limbs)


def several_roots() -> Assembly:
    """Two arms on roots of their own, one moved and turned by its transform."""
    limbs = [
        Limb("base_a", "bar"),
        Limb("arm_a", "crook", "base_a", (1, 2), (0, 1), "revolute", 0.7, 0.0, (-3.0, 3.0)),
        Limb("base_b", "bar", transform=_root_transform(0.9, (0.5, -0.2, 0.1))),
        Limb("slide_b", "bar", "base_b", (0, 2), (0, 1), "prismatic", 0.1, -0.05, (-0.2, 0.3)),
        Limb("arm_b", "crook", "slide_b", (1, 3), (2, 1), "revolute", 1.1, 0.4),
    ]
    return Assembly.create("two roots", {"bar": BAR, "crook": CROOK}, limbs)


def opposite_hinge() -> Assembly:
    """A limb attached against its hinge (the half-turn case of the attach rule)."""
    limbs = [
        Limb("base", "bar"),
        Limb("flip", "bar", "base", (1, 0), (0, 1), "revolute", 0.5, 0.0, (-2.0, 2.0)),
        Limb("fixed", "crook", "flip", (2, 1), (1, 0), "fixed"),
    ]
    return Assembly.create("opposite", {"bar": BAR, "crook": CROOK}, limbs)


TEST_ROBOTS = {"tree": tree, "several_roots": several_roots, "opposite_hinge": opposite_hinge}
