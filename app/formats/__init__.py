"""Robot description formats: the project's own files, and other tools' (docs/format.md).

Above the engine and kinematics: a format reads a file into an
:class:`~app.engine.model.Assembly` or writes one out; nothing below imports it.
"""

from app.formats.native import assembly_from_dict, load_assembly
from app.formats.registry import (
    READERS,
    WRITERS,
    export_assembly,
    import_robot,
    reader_for,
    writer_for,
)

__all__ = [
    "READERS",
    "WRITERS",
    "assembly_from_dict",
    "export_assembly",
    "import_robot",
    "load_assembly",
    "reader_for",
    "writer_for",
]
