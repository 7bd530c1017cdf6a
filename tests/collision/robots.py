"""Robots for the collision tests: one with every collision kind, a skeleton one."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import trimesh

from app.engine.files import assembly_from_dict


def _T(xyz=(0, 0, 0), rx=0.0) -> list[list[float]]:
    c, s = np.cos(rx), np.sin(rx)
    return [[1, 0, 0, xyz[0]], [0, c, -s, xyz[1]], [0, s, c, xyz[2]], [0, 0, 0, 1]]


def every_kind(folder: Path, **extra) -> object:
    """Six limbs in a chain, each part's own ``collision`` one kind (box, cylinder,
    sphere, capsule, a mesh file as its hull, the default capsules of a skeleton),
    long enough to fold into one another."""
    rng = np.random.default_rng(3)
    blob = trimesh.Trimesh(rng.normal(size=(40, 3)) * [0.04, 0.03, 0.06]).convex_hull
    blob.apply_translation([0.0, 0.0, 0.15])
    blob.export(folder / "blob.stl")
    stick = [[0, 0, 0], [0, 0, 0.3], [0.05, 0, 0.3]]
    lines = [[0, 1], [1, 2]]
    shapes = {
        "base": {"points": stick, "lines": lines,
                 "collision": [{"box": [0.2, 0.16, 0.1], "transform": _T((0, 0, 0.05))}]},
        "cyl": {"points": stick, "lines": lines,
                "collision": {"cylinder": [0.035, 0.24], "transform": _T((0, 0, 0.15))}},
        "ball": {"points": stick, "lines": lines,
                 "collision": [{"sphere": 0.05, "transform": _T((0, 0.01, 0.2))},
                               {"box": [0.04, 0.04, 0.12], "transform": _T((0, 0, 0.08), 0.3)}]},
        "cap": {"points": stick, "lines": lines,
                "collision": [{"capsule": [0.03, 0.22], "transform": _T((0, 0, 0.15), 0.2)}]},
        "blob": {"points": stick, "lines": lines, "collision": [{"file": "blob.stl"}]},
        "bare": {"points": [[0, 0, 0], [0, 0, 0.25], [0.05, 0, 0.25], [0.0, 0.08, 0.2]],
                 "lines": [[0, 1], [1, 2], [1, 3]]},
    }
    names = ["base", "cyl", "ball", "cap", "blob", "bare"]
    limbs = [{"name": "base", "shape": "base"}]
    for parent, name in itertools.pairwise(names):
        limbs.append({"name": name, "shape": name, "parent": parent, "parent_points": [1, 2],
                      "points": [0, 2], "joint": "revolute", "limits": [-2.6, 2.6]})
    return assembly_from_dict({"name": "every kind", "shapes": shapes, "limbs": limbs,
                               **extra}, library=None, base=folder)
