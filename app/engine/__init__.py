"""The parts-and-hinges core (book 9.5, transforms of 9.2): the bottom layer.

Model (shapes, limbs, assemblies), posing, rotations and transforms, files,
edits, tolerances and errors, and a limb's drive (its motor and gearbox, book
9.1, which the file stores). It imports no other layer of ``app``; see
docs/architecture.md. The public names below are imported when first used
(app.engine.lazy); posing one pose is ``app.engine.pose.pose`` (or ``app.pose``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from app.engine.lazy import exports

if TYPE_CHECKING:
    from app.engine.errors import ModelError
    from app.engine.files import (
        assembly_from_dict,
        assembly_to_dict,
        load_shape,
        read_json,
        save_assembly,
    )
    from app.engine.model import Assembly, Limb, Shape
    from app.engine.pose import Pose, iter_pose_batch, limb_transforms, pose_batch, world_points
    from app.engine.resources import PARTS_DIR, ROBOTS_DIR, WEB_DIR
    from app.engine.tolerances import TOL, Tolerances

__all__ = [
    "PARTS_DIR",
    "ROBOTS_DIR",
    "TOL",
    "WEB_DIR",
    "Assembly",
    "Limb",
    "ModelError",
    "Pose",
    "Shape",
    "Tolerances",
    "assembly_from_dict",
    "assembly_to_dict",
    "iter_pose_batch",
    "limb_transforms",
    "load_shape",
    "pose_batch",
    "read_json",
    "save_assembly",
    "world_points",
]
__getattr__, __dir__ = exports(__name__, {
    "app.engine.errors": ["ModelError"],
    "app.engine.files": [
        "assembly_from_dict",
        "assembly_to_dict",
        "load_shape",
        "read_json",
        "save_assembly",
    ],
    "app.engine.model": ["Assembly", "Limb", "Shape"],
    "app.engine.pose": ["Pose", "iter_pose_batch", "limb_transforms", "pose_batch", "world_points"],
    "app.engine.resources": ["PARTS_DIR", "ROBOTS_DIR", "WEB_DIR"],
    "app.engine.tolerances": ["TOL", "Tolerances"],
})
