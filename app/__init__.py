"""Robot Builder: parts on hinges, posed, projected and moved (book chapter 9).

The public names of the engine; conventions are in docs/conventions.md.
"""

from app.engine.errors import ModelError
from app.engine.files import assembly_to_dict, load_shape, save_assembly
from app.engine.model import Assembly, Limb, Shape
from app.engine.pose import Pose, iter_pose_batch, limb_transforms, pose_batch, solve
from app.engine.tolerances import TOL, Tolerances
from app.formats import assembly_from_dict, load_assembly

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
