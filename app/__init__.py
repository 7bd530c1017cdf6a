"""Robot Builder: parts on hinges, posed, projected and moved (book chapter 9).

The public names of the engine and the project's files, imported when first used
(app.engine.lazy): ``import app.engine.model`` loads no format, numba, trimesh,
FastAPI or viser. Conventions are in docs/conventions.md. ``solve`` is the old
name of ``pose``, kept for one release (it warns).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from app.engine.lazy import exports

if TYPE_CHECKING:
    from app.engine.errors import ModelError
    from app.engine.files import assembly_to_dict, load_shape, save_assembly
    from app.engine.model import Assembly, Limb, Shape
    from app.engine.pose import Pose, iter_pose_batch, limb_transforms, pose, pose_batch, solve
    from app.engine.tolerances import TOL, Tolerances
    from app.formats.native import assembly_from_dict, load_assembly

__all__ = [
    "TOL",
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
    "load_assembly",
    "load_shape",
    "pose",
    "pose_batch",
    "save_assembly",
    "solve",
]
__getattr__, __dir__ = exports(__name__, {
    "app.engine.errors": ["ModelError"],
    "app.engine.files": ["assembly_to_dict", "load_shape", "save_assembly"],
    "app.engine.model": ["Assembly", "Limb", "Shape"],
    "app.engine.pose": ["Pose", "iter_pose_batch", "limb_transforms", "pose", "pose_batch",
                        "solve"],
    "app.engine.tolerances": ["TOL", "Tolerances"],
    "app.formats.native": ["assembly_from_dict", "load_assembly"],
})
