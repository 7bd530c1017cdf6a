"""Robots written for the format tests: trees, prismatic and fixed joints, several roots,
non-zero datums (and, where the engine has them, twists and mimics)."""

from __future__ import annotations

import numpy as np

from app.engine.model import Assembly, Limb, MeshItem, Mimic, Shape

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


def twisted() -> Assembly:
    """Twists on a revolute, a prismatic and a fixed joint (frames no two points fix)."""
    limbs = [
        Limb("base", "bar"),
        Limb("turn", "crook", "base", (1, 2), (0, 1), "revolute", 0.4, 0.1, (-2.0, 2.0),
             twist=0.8),
        Limb("slide", "bar", "turn", (1, 2), (0, 3), "prismatic", 0.02, 0.0, (-0.1, 0.1),
             twist=-1.3),
        Limb("tip", "crook", "slide", (2, 3), (2, 0), "fixed", twist=2.9),
    ]
    return Assembly.create("twisted", {"bar": BAR, "crook": CROOK}, limbs)


def gripper() -> Assembly:
    """A wrist and two fingers, the second a mimic of the first (multiplier -1, an offset),
    and a revolute mimic with its own datum (MuJoCo's polycoef counts from the refs)."""
    limbs = [
        Limb("palm", "bar"),
        Limb("wrist", "crook", "palm", (1, 2), (0, 1), "revolute", 0.2, 0.3, (-1.0, 1.0)),
        Limb("left", "bar", "wrist", (1, 2), (0, 1), "prismatic", 0.01, 0.0, (0.0, 0.04)),
        Limb("right", "bar", "wrist", (2, 1), (0, 1), "prismatic", 0.0, 0.005, (-0.04, 0.0),
             mimic=Mimic("left", -1.0, 0.002), joint_name="right_finger_joint"),
        Limb("thumb", "crook", "palm", (0, 2), (1, 2), "revolute", 0.0, -0.2,
             mimic=Mimic("wrist", 0.5, 0.1)),
    ]
    return Assembly.create("gripper", {"bar": BAR, "crook": CROOK}, limbs)


TEST_ROBOTS.update(twisted=twisted, gripper=gripper)


def meshed(folder) -> Assembly:
    """Parts with every kind of body: a mesh file (OBJ, scaled and placed), a box, a
    cylinder and a sphere; the file is written into ``folder``."""
    import trimesh

    mesh = trimesh.creation.annulus(r_min=0.5, r_max=1.0, height=0.4, sections=16)
    (folder / "ring.obj").write_text(mesh.export(file_type="obj"))
    T = np.eye(4)
    T[:3, 3] = [0.0, 0.0, 0.15]
    ring = MeshItem.create("ring", "file", file="ring.obj", scale=[0.1, 0.1, 0.2],
                           transform=T, base=str(folder))
    box = MeshItem.create("box", "box", size=[0.05, 0.04, 0.3], transform=T)
    cyl = MeshItem.create("cyl", "cylinder", size=[0.03, 0.2],
                          transform=[[1, 0, 0, 0.1], [0, 0, -1, 0], [0, 1, 0, 0.3], [0, 0, 0, 1]])
    ball = MeshItem.create("ball", "sphere", size=[0.04])
    shapes = {
        "ringed": Shape.create("ringed", BAR.points, BAR.lines, "#50a860", (ring,)),
        "boxed": Shape.create("boxed", BAR.points, BAR.lines, "#c94f7c", (box, ball)),
        "pipe": Shape.create("pipe", CROOK.points, CROOK.lines, None, (cyl,)),
        "bar": BAR,
    }
    limbs = [
        Limb("base", "ringed"),
        Limb("upper", "boxed", "base", (1, 2), (0, 1), "revolute", 0.5, 0.0, (-2.0, 2.0)),
        Limb("fore", "pipe", "upper", (1, 2), (0, 1), "revolute", -0.3, 0.0, twist=0.4),
        Limb("hand", "bar", "fore", (1, 2), (0, 1), "prismatic", 0.05, 0.0, (0.0, 0.1)),
        Limb("ring2", "ringed", "hand", (1, 2), (1, 0), "fixed"),
    ]
    return Assembly.create("meshed", shapes, limbs)
