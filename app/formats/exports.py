"""Writing a robot in the format its file extension names (docs/format.md).

:data:`EXPORTERS` maps a suffix to a writer ``(assembly, path, *, radius) ->
files written`` (the main file first, then any written beside it, such as
meshes). An unknown suffix is refused with a sentence naming the known ones.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from app.engine.errors import ModelError
from app.engine.files import assembly_to_dict, write_json_atomic
from app.engine.model import Assembly
from app.formats.meshes import SOLID_SUFFIXES, export_solid
from app.formats.mjcf import export_mjcf

Exporter = Callable[..., list[Path]]


def _json(assembly: Assembly, path: Path, *, radius: float | None = None) -> list[Path]:
    write_json_atomic(path, assembly_to_dict(assembly))
    return [path]


def _solid(assembly: Assembly, path: Path, *, radius: float | None = None) -> list[Path]:
    export_solid(assembly, path, radius=radius)
    return [path]


def _mjcf(assembly: Assembly, path: Path, *, radius: float | None = None) -> list[Path]:
    return export_mjcf(assembly, path, radius=radius)


EXPORTERS: dict[str, Exporter] = {
    ".json": _json,
    ".xml": _mjcf,
    **{suffix: _solid for suffix in SOLID_SUFFIXES},
}


def export_suffixes() -> tuple[str, ...]:
    """The file extensions a robot can be written as."""
    return tuple(EXPORTERS)


def export_file(assembly: Assembly, path: Path | str, *, radius: float | None = None
                ) -> list[Path]:
    """Write ``assembly`` to ``path`` in the format its extension names; the files written."""
    path = Path(path)
    writer = EXPORTERS.get(path.suffix.lower())
    if writer is None:
        known = ", ".join(EXPORTERS)
        raise ModelError(f"--out '{path.name}': the extension must be one of {known}")
    return writer(assembly, path, radius=radius)
