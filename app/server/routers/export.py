"""Download the edited robot in a format: ``GET /api/export?format=FORMAT``.

FORMAT is one of EXPORT_FORMATS (``json``, ``urdf``, ``xml`` for MJCF, and the
solids ``glb``, ``gltf``, ``stl``, ``obj``, ``ply``; docs/format.md). The
robot is written into a temporary folder by the format's writer (the formats
registry, keyed by file extension); a format that writes one file answers
that file, one that writes files beside it (meshes) answers a zip of them all.
``radius`` (metres) sizes the tubes and spheres of parts without a mesh.
"""

from __future__ import annotations

import io
import tempfile
import zipfile
from pathlib import Path
from typing import Annotated
from urllib.parse import quote

from fastapi import APIRouter, Query, Response

from app.engine.errors import ModelError
from app.formats import WRITERS, export_assembly
from app.server.deps import SessionDep

router = APIRouter(prefix="/api", tags=["export"])

MEDIA = {
    ".json": "application/json",
    ".urdf": "application/xml",
    ".xml": "application/xml",
    ".glb": "model/gltf-binary",
    ".gltf": "model/gltf+json",
    ".stl": "model/stl",
    ".obj": "model/obj",
    ".ply": "application/octet-stream",
    ".zip": "application/zip",
}


def download_stem(file: str | None, robot_name: str) -> str:
    """The name an export downloads as, without its extension: the robot's file name
    when it has one (``puma``), else its name made safe for a file."""
    if file:
        return file.rsplit("/", 1)[-1]
    stem = "".join(ch if ch.isalnum() or ch in "-_ " else "-" for ch in robot_name).strip()
    return stem or "robot"


def _disposition(name: str) -> str:
    """``attachment`` with an ASCII fallback and the UTF-8 name (RFC 6266)."""
    plain = "".join(ch if ch.isascii() and ch.isprintable() and ch not in '"\\' else "_"
                    for ch in name)
    return f"attachment; filename=\"{plain}\"; filename*=UTF-8''{quote(name)}"


@router.get("/export", summary="Download the robot as JSON, URDF, MJCF or a solid",
            response_class=Response)
def export(
    session: SessionDep,
    format: Annotated[str, Query(max_length=8, description="json, urdf, xml (MJCF), glb, "
                                 "gltf, stl, obj or ply")] = "json",
    radius: Annotated[float | None, Query(gt=0, description="tube radius, metres")] = None,
) -> Response:
    suffix = "." + format.lower().lstrip(".")
    if suffix not in WRITERS:
        known = ", ".join(s[1:] for s in sorted(WRITERS))
        raise ModelError(f"format must be one of {known}, not {format!r}")
    change = session.current()
    assembly = change.assembly
    stem = download_stem(change.file, assembly.name)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        main = folder / f"{stem}{suffix}"
        export_assembly(assembly, main, **({} if radius is None else {"radius": radius}))
        written = [main, *sorted(p for p in folder.rglob("*") if p.is_file() and p != main)]
        if len(written) == 1:
            body, name = written[0].read_bytes(), written[0].name
        else:
            buffer = io.BytesIO()
            with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
                for path in written:
                    z.write(path, path.relative_to(folder).as_posix())
            body, name = buffer.getvalue(), f"{stem}{suffix.replace('.', '-')}.zip"
    return Response(body, media_type=MEDIA[Path(name).suffix],
                    headers={"Content-Disposition": _disposition(name)})
