"""Writing a robot in the format its file extension names (docs/format.md).

:data:`EXPORTERS` maps a suffix to a writer ``(assembly, path, **options) ->
summary`` that writes the file (and any beside it, such as meshes). An
unknown suffix is refused with a sentence naming the known ones.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from app.engine.errors import ModelError
from app.engine.files import assembly_to_dict, write_json_atomic
from app.engine.model import Assembly
from app.formats.meshes import SOLID_SUFFIXES, write_solid
from app.formats.mjcf import write_mjcf

Writer = Callable[..., str]


def _json(assembly: Assembly, path: Path, **_: object) -> str:
    write_json_atomic(path, assembly_to_dict(assembly))
    return "self-contained"


WRITERS: dict[str, Writer] = {
    ".json": _json,
    ".xml": write_mjcf,
    **dict.fromkeys(SOLID_SUFFIXES, write_solid),
}


def export_assembly(assembly: Assembly, path: Path | str, **options: object) -> str:
    """Write ``assembly`` to ``path`` in the format its extension names; a summary."""
    path = Path(path)
    writer = WRITERS.get(path.suffix.lower())
    if writer is None:
        raise ModelError(f"cannot export to '{path}': the extension must be one of "
                         f"{', '.join(sorted(WRITERS))}")
    return writer(assembly, path, **options)
