"""The workspace's ``imports/``: which import folders the saved files still use.

Every robot imported with its files (app.formats.bundle) gets a folder
``imports/NAME/``; the parts' meshes refer to files in it, and a Save into the
workspace keeps those references (``../imports/NAME/...``). Nothing removes a
folder by itself. :func:`import_folders` lists each one with its size and the
saved files (``robots/*.json`` and ``parts/*.json`` of the workspace) whose
meshes lie in it; :func:`remove_unused` removes those that none uses.

A file is read as JSON and every ``"mesh"`` item's ``"file"`` is resolved from
the file's folder (docs/format.md, "A shape's mesh"). A file that is not valid
JSON counts as using every folder whose ``imports/NAME/`` it mentions in its text,
so a broken file never loses its meshes. An import open in a running builder and
not yet saved is no saved file: it counts as unused (save it first).
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from app.engine.errors import ModelError

SAVED = ("robots", "parts")


@dataclass(frozen=True)
class ImportFolder:
    """One folder of ``imports/``: its files, their bytes, and the saved files using
    it (paths relative to the workspace, sorted)."""

    path: Path
    files: int
    bytes: int
    used_by: tuple[str, ...]

    @property
    def name(self) -> str:
        return self.path.name


def _mesh_files(data: object) -> Iterator[str]:
    """Every ``mesh`` item's ``file`` anywhere in a JSON document."""
    if isinstance(data, dict):
        mesh = data.get("mesh")
        for item in mesh if isinstance(mesh, list) else [mesh]:
            if isinstance(item, dict) and isinstance(item.get("file"), str):
                yield item["file"]
        for value in data.values():
            yield from _mesh_files(value)
    elif isinstance(data, list):
        for value in data:
            yield from _mesh_files(value)


def _uses(saved: Path, folders: list[Path]) -> set[Path]:
    """The folders of ``folders`` that the saved file ``saved`` refers to."""
    try:
        text = saved.read_text(encoding="utf-8")
        data = json.loads(text)
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        raw = saved.read_bytes().decode("utf-8", errors="replace")
        return {f for f in folders if f"imports/{f.name}/" in raw}
    used = set()
    for file in _mesh_files(data):
        target = (saved.parent / file).resolve()
        used |= {f for f in folders if target.is_relative_to(f.resolve())}
    return used


def import_folders(workspace: Path) -> list[ImportFolder]:
    """Each folder of ``workspace/imports/`` (by name) with its size and users."""
    root = workspace / "imports"
    if not root.is_dir():
        return []
    folders = sorted(p for p in root.iterdir() if p.is_dir() and not p.is_symlink())
    users: dict[Path, list[str]] = {f: [] for f in folders}
    for kind in SAVED:
        for saved in sorted((workspace / kind).glob("*.json")):
            if saved.is_file() and not saved.is_symlink():
                for f in _uses(saved, folders):
                    users[f].append(saved.relative_to(workspace).as_posix())
    out = []
    for f in folders:
        files = [p for p in f.rglob("*") if p.is_file() and not p.is_symlink()]
        out.append(ImportFolder(f, len(files), sum(p.stat().st_size for p in files),
                                tuple(sorted(users[f]))))
    return out


def remove_unused(workspace: Path) -> list[ImportFolder]:
    """Remove every folder of ``workspace/imports/`` that no saved file uses; the ones
    removed. ModelError when one cannot be removed (the others are removed)."""
    removed, failed = [], []
    for folder in import_folders(workspace):
        if folder.used_by:
            continue
        try:
            shutil.rmtree(folder.path)
            removed.append(folder)
        except OSError as e:
            failed.append(f"imports/{folder.name} ({e.strerror or e})")
    if failed:
        raise ModelError(f"could not remove {', '.join(failed)}")
    return removed
