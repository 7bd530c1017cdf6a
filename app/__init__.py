"""Robot Builder: parts on hinges, posed, projected and moved (book chapter 9).

The public names of the engine; conventions are in docs/conventions.md.
"""

from app.errors import ModelError
from app.files import (
    assembly_from_dict,
    assembly_to_dict,
    load_assembly,
    load_shape,
    save_assembly,
)
from app.model import Assembly, Limb, Shape
from app.pose import Pose, iter_pose_batch, limb_transforms, pose_batch, solve
from app.tolerances import TOL, Tolerances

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
    "pose_batch",
    "save_assembly",
    "solve",
]
