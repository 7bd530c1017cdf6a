"""The project's own robot files: an assembly or a chain, told apart by ``format``.

An assembly file (``robot-builder.assembly``) is read by the engine
(:mod:`app.engine.files`); a chain file (``robot-builder.chain``: D-H,
modified D-H or elementary transforms, book 9.3) opens as its stick-figure
assembly (:func:`app.kinematics.chain.chain_to_assembly`). Both are defined in
docs/format.md. Everything that opens "a robot file" (the CLI, the server, the
tests) goes through here, so a chain opens wherever an assembly does.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from app.engine import files
from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.engine.resources import PARTS_DIR
from app.kinematics.chain import FORMAT as CHAIN_FORMAT
from app.kinematics.chain import chain_from_dict, chain_to_assembly


def assembly_from_dict(
    data: object, *, library: Path | None = PARTS_DIR, base: Path | str | None = None
) -> Assembly:
    """Build and check an assembly from a robot file's JSON object (assembly or chain);
    ``base`` is the folder of the file (mesh paths are relative to it)."""
    if isinstance(data, Mapping) and data.get("format") == CHAIN_FORMAT:
        return chain_to_assembly(chain_from_dict(data))
    return files.assembly_from_dict(data, library=library, base=base)


def load_assembly(path: Path | str, *, library: Path | None = PARTS_DIR) -> Assembly:
    """Load and check a robot file (assembly or chain, or another tool's format by
    its extension, e.g. a URDF); errors name the file."""
    from app.formats.registry import READERS  # registry imports the format modules

    reader = READERS.get(Path(path).suffix.lower())
    if reader is not None:
        return reader(Path(path)).assembly
    try:
        return assembly_from_dict(files.read_json(path), library=library,
                                  base=Path(path).parent)
    except ModelError as e:
        raise e if e.source else e.with_source(str(path)) from None
