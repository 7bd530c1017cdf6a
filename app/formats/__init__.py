"""Robot description formats: the project's own files, and other tools' (docs/format.md).

Above the engine and kinematics: a format reads a file into an
:class:`~app.engine.model.Assembly` or writes one out; nothing below imports it.
Public names imported when first used (app.engine.lazy): opening the project's
own files loads no trimesh.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from app.engine.lazy import exports

if TYPE_CHECKING:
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
__getattr__, __dir__ = exports(__name__, {
    "app.formats.native": ["assembly_from_dict", "load_assembly"],
    "app.formats.registry": [
        "READERS",
        "WRITERS",
        "export_assembly",
        "import_robot",
        "reader_for",
        "writer_for",
    ],
})
