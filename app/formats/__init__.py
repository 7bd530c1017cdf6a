"""Robot description formats: the project's own files, and other tools' (docs/format.md).

Above the engine and kinematics: a format reads a file into an
:class:`~app.engine.model.Assembly` or writes one out; nothing below imports it.
"""

from app.formats.native import assembly_from_dict, load_assembly

__all__ = ["assembly_from_dict", "load_assembly"]
