"""Small robots with drives and keyframes for the motion tests."""

from __future__ import annotations

import math

import numpy as np

from app.engine.model import Assembly
from app.formats import assembly_from_dict

MOTOR = {"voltage": 24, "stall_torque": 0.5, "no_load_rpm": 6000, "resistance": 2,
         "rotor_inertia": 1e-5}


def planar_arm(l1: float = 1.0, l2: float = 0.8, keyframes: dict | None = None) -> Assembly:
    """Two links turning about vertical axes: the tool (the tip of link 2) moves in
    the plane z = 0 at ``(l1 cos q1 + l2 cos(q1 + q2), l1 sin q1 + l2 sin(q1 + q2))``."""
    drive = {"motor": MOTOR, "ratio": 100, "mechanism": "gear", "load": 0.5}
    return assembly_from_dict({
        "name": "planar arm",
        "shapes": {
            "post": {"points": [[0, 0, 0], [0, 0, 0.5]], "lines": [[0, 1]]},
            "link1": {"points": [[0, 0, 0], [0, 0, 0.5], [l1, 0, 0], [l1, 0, 0.5]],
                      "lines": [[0, 2]]},
            "link2": {"points": [[0, 0, 0], [0, 0, 0.5], [l2, 0, 0]], "lines": [[0, 2]]},
        },
        "limbs": [
            {"name": "post", "shape": "post"},
            {"name": "shoulder", "shape": "link1", "parent": "post", "parent_points": [0, 1],
             "points": [0, 1], "drive": drive},
            {"name": "elbow", "shape": "link2", "parent": "shoulder", "parent_points": [2, 3],
             "points": [0, 1], "value": 1.0, "drive": {**drive, "ratio": 50}},
        ],
        "keyframes": keyframes or {"a": {"shoulder": 0.0, "elbow": 1.0},
                                   "b": {"shoulder": 1.2, "elbow": 0.4},
                                   "c": {"shoulder": -0.5, "elbow": 2.0}},
    }, library=None)


def planar_tip(q: np.ndarray, l1: float = 1.0, l2: float = 0.8) -> np.ndarray:
    """(N, 3) the tool point of :func:`planar_arm`, worked out by hand."""
    q = np.atleast_2d(q)
    a, b = q[:, 0], q[:, 0] + q[:, 1]
    return np.stack([l1 * np.cos(a) + l2 * np.cos(b), l1 * np.sin(a) + l2 * np.sin(b),
                     np.zeros(len(q))], -1)


def planar_ik(x: float, y: float, l1: float = 1.0, l2: float = 0.8, elbow: float = 1.0):
    """Joint values putting the tool of :func:`planar_arm` at (x, y): the law of cosines."""
    c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    q2 = elbow * math.acos(max(-1.0, min(1.0, c2)))
    q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    return q1, q2
