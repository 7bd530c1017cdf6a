"""The dynamics tests' own robots: a walker (two legs and an arm on one body: a tree),
with revolute and prismatic joints, twists and datums, a mimic finger, a payload, and
every kind of inertial (explicit, density of primitives and of the tube skeleton, a
mass alone)."""

from __future__ import annotations

import math

from app.engine.files import assembly_from_dict
from app.engine.model import Assembly

EXPLICIT = {"mass": 2.5, "com": [0.02, -0.01, 0.15],
            "inertia": [0.031, 0.027, 0.012, 0.0012, -0.0021, 0.0008]}


def _shapes() -> dict:
    bar = [[0, 0, 0], [0, 0, 0.4], [0.1, 0, 0.4], [0, 0.1, 0], [0.05, 0.05, 0.2]]
    return {
        "body": {"points": [[0, 0, 0], [0.3, 0, 0], [0, 0.2, 0], [0.3, 0.2, 0], [0.15, 0.1, 0.1],
                            [0.15, 0.1, 0.3]],
                 "lines": [[0, 1], [1, 3], [3, 2], [2, 0], [4, 5]], "inertial": EXPLICIT},
        "thigh": {"points": bar, "lines": [[0, 1], [1, 2], [0, 3]],
                  "inertial": {"density": 2700}},
        "shin": {"points": bar, "lines": [[0, 1], [1, 2]],
                 "mesh": [{"box": [0.05, 0.04, 0.4],
                           "transform": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.2],
                                         [0, 0, 0, 1]]},
                          {"cylinder": [0.03, 0.1],
                           "transform": [[0, 0, 1, 0.05], [0, 1, 0, 0], [-1, 0, 0, 0.4],
                                         [0, 0, 0, 1]]}],
                 "inertial": {"density": 1200}},
        "slide": {"points": bar, "lines": [[0, 1]], "inertial": {"mass": 0.8}},
        "finger": {"points": [[0, 0, 0], [0, 0, 0.05], [0.01, 0, 0.05]], "lines": [[0, 1]],
                   "inertial": {"mass": 0.05, "com": [0, 0, 0.03],
                                "inertia": [2e-5, 2e-5, 1e-5, 0, 0, 0]}},
    }


def walker(payload: bool = True) -> Assembly:
    c, s = math.cos(0.3), math.sin(0.3)
    limbs = [
        {"name": "body", "shape": "body",
         "transform": [[c, -s, 0, 0.1], [s, c, 0, -0.2], [0, 0, 1, 0.8], [0, 0, 0, 1]]},
        {"name": "hip_l", "shape": "thigh", "parent": "body", "parent_points": [0, 1],
         "points": [0, 3], "value": 0.4, "twist": 0.3},
        {"name": "knee_l", "shape": "shin", "parent": "hip_l", "parent_points": [1, 2],
         "points": [0, 3], "value": -0.7, "datum": 0.2},
        {"name": "hip_r", "shape": "thigh", "parent": "body", "parent_points": [2, 3],
         "points": [3, 0], "value": 0.1},
        {"name": "knee_r", "shape": "shin", "parent": "hip_r", "parent_points": [1, 2],
         "points": [0, 3], "value": 0.5},
        {"name": "mast", "shape": "slide", "parent": "body", "parent_points": [4, 5],
         "points": [0, 1], "joint": "prismatic", "value": 0.1, "limits": [-0.2, 0.3]},
        {"name": "wrist", "shape": "thigh", "parent": "mast", "parent_points": [1, 2],
         "points": [0, 4], "value": 0.2, "twist": -0.6, "effort": 12.0, "velocity": 3.0},
        {"name": "finger_a", "shape": "finger", "parent": "wrist", "parent_points": [1, 2],
         "points": [0, 1], "joint": "prismatic", "value": 0.01, "limits": [0, 0.04]},
        {"name": "finger_b", "shape": "finger", "parent": "wrist", "parent_points": [1, 2],
         "points": [0, 1], "joint": "prismatic", "twist": math.pi,
         "mimic": {"limb": "finger_a", "multiplier": -1.0, "offset": 0.005}},
        {"name": "tool", "shape": "finger", "parent": "wrist", "parent_points": [4, 1],
         "points": [0, 1], "joint": "fixed"},
    ]
    if payload:
        limbs[6]["payload"] = {"mass": 1.5, "com": [0.05, 0.02, 0.35]}
    return assembly_from_dict({"name": "walker", "shapes": _shapes(), "limbs": limbs},
                              library=None)


def massless_link() -> Assembly:
    """A chain whose middle limb has no mass (it carries a massive one on its own joint)."""
    shapes = _shapes()
    shapes["ghost"] = {"points": shapes["thigh"]["points"], "lines": [[0, 1]]}
    limbs = [
        {"name": "base", "shape": "body"},
        {"name": "a", "shape": "ghost", "parent": "base", "parent_points": [4, 5],
         "points": [0, 1], "value": 0.3},
        {"name": "b", "shape": "slide", "parent": "a", "parent_points": [1, 2],
         "points": [0, 1], "value": -0.4},
    ]
    return assembly_from_dict({"name": "ghost", "shapes": shapes, "limbs": limbs},
                              library=None)
