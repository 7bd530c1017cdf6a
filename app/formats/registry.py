"""Robot formats by file extension: who reads and who writes each (docs/format.md).

``WRITERS`` maps an extension (lower case, with its dot) to a function
``write(assembly, path, **options) -> str`` that writes the file (atomically)
and returns a one-line summary; ``READERS`` maps an extension to
``read(path, **options) -> Imported`` (the assembly and its warnings; ``options``
a reader does not use are ignored: ``out``, the file the import is written to, for
the mesh files MJCF's reader makes; ``args``, xacro's arguments). A format module
adds its own lines here; :func:`writer_for` and :func:`reader_for` refuse an
unknown extension with a sentence naming the known ones.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from app.engine.errors import ModelError
from app.engine.files import assembly_to_dict, write_json_atomic
from app.engine.model import Assembly
from app.formats.meshes import (
    SOLID_SUFFIXES,
    mesh_folder,
    meshes_beside,
    write_beside,
    write_solid,
)
from app.formats.mjcf import write_mjcf
from app.formats.mjcf_import import read_mjcf
from app.formats.urdf import Imported, read_urdf
from app.formats.urdf_export import write_urdf
from app.formats.xacro_import import read_xacro

Writer = Callable[..., str]
Reader = Callable[..., Imported]


def _read_urdf(path: Path, **_: object) -> Imported:
    return read_urdf(path)


def write_json(assembly: Assembly, path: Path | str, *, carry_meshes: bool = True,
               **_: object) -> str:
    """The self-contained assembly file (every shape embedded) with its parts' mesh
    files beside it in ``STEM_meshes/`` (as STL in each shape's coordinates, the files
    MJCF and URDF write; app.formats.meshes.meshes_beside), named relative to it.
    ``carry_meshes=False`` (an import) leaves the mesh files where they are and names
    them relative to the file."""
    path = Path(path)
    if not path.parent.is_dir():
        raise ModelError(f"cannot write '{path}': the folder '{path.parent}' does not exist")
    carried, files = (meshes_beside(assembly, path.parent, mesh_folder(path)) if carry_meshes
                      else (assembly, {}))
    data = assembly_to_dict(carried, path.parent)
    written = write_beside(path.parent, files)
    write_json_atomic(path, data)
    meshes = f", {len(written)} mesh files beside it" if written else ""
    return f"self-contained, {len(data['shapes'])} shapes{meshes}"


WRITERS: dict[str, Writer] = {
    ".json": write_json,
    ".urdf": write_urdf,
    ".xml": write_mjcf,
    **dict.fromkeys(SOLID_SUFFIXES, write_solid),
}

READERS: dict[str, Reader] = {
    ".urdf": _read_urdf,
    ".xml": read_mjcf,
    ".xacro": read_xacro,
}


def _lookup(table: dict, path: Path | str, verb: str, does: str) -> Callable:
    suffix = Path(path).suffix.lower()
    if suffix not in table:
        shown = f"extension '{suffix}'" if suffix else "no extension"
        raise ModelError(f"cannot {verb} '{path}': it has {shown}, and robot-builder {does} "
                         f"{', '.join(sorted(table))} (the format follows the extension)")
    return table[suffix]


def writer_for(path: Path | str) -> Writer:
    """The writer for ``path``'s extension, or a ModelError naming the known ones."""
    return _lookup(WRITERS, path, "export to", "writes")


def reader_for(path: Path | str) -> Reader:
    """The reader for ``path``'s extension, or a ModelError naming the known ones."""
    return _lookup(READERS, path, "import", "reads")


def export_assembly(assembly: Assembly, path: Path | str, **options: object) -> str:
    """Write ``assembly`` to ``path`` in the format its extension names."""
    return writer_for(path)(assembly, Path(path), **options)


def import_robot(path: Path | str, **options: object) -> Imported:
    """Read another tool's robot file (by its extension) into an assembly; ``options``
    go to the reader (see the module's docstring). xacro ``args`` given for a file of
    another kind are refused."""
    reader = reader_for(path)
    if options.get("args") and reader is not read_xacro:
        raise ModelError(f"--arg is for a .xacro file, and '{path}' is not one")
    return reader(Path(path), **options)
