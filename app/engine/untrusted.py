"""Checks on what comes from outside, made before the work they bound (docs/security.md).

One place for the rules every reader of a user's file and every route shares:

- **JSON text** (:func:`parse_json`): nested at most MAX_JSON_DEPTH deep (counted
  on the text, outside strings, before anything is parsed: 5,000 brackets would
  otherwise overflow the parser's stack), integers of at most MAX_INT_DIGITS
  digits (Python refuses to convert more than 4,300; far fewer are already
  past every bound of app.engine.bounds).
- **Mesh files** (:func:`check_mesh_bytes`): their triangle and vertex counts read
  from the header (binary STL, PLY, glTF/GLB) or counted in the text (OBJ, ASCII
  STL) at C speed, before trimesh parses anything, so a file over MAX_TRIANGLES
  or MAX_VERTICES costs no memory; an OBJ face index 0 (OBJ counts from 1) is
  refused too. :func:`check_mesh_arrays` checks what a parse gave: coordinates
  finite and within MAX_MESH_COORDINATE, indices in range, some triangle of
  non-zero area.
- **Paths** (:func:`inside_any`): a path resolved (links followed) inside one of
  the given folders.
- **Disk errors** (:func:`disk_refusal`): a write the disk refused as one status
  and one sentence naming the user's file and what to do (never a temporary's name).
- **Leftovers** (:func:`remove_leftovers`): what a write or an upload killed part
  way leaves (``.NAME.*.tmp`` temporaries, ``.partial-*`` folders of uploads).

Each refusal is a ModelError with one sentence naming the file.
"""

from __future__ import annotations

import errno
import json
import re
import shutil
import struct
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from app.engine.errors import ModelError

#: Deepest nesting of JSON arrays and objects a file or a request may have (an
#: assembly file needs 7).
MAX_JSON_DEPTH = 64
#: Most digits of an integer in JSON (every bound of app.engine.bounds is far inside).
MAX_INT_DIGITS = 40
#: Largest mesh file read or uploaded (bytes): one limit for POST /api/meshes, a zip's
#: member and a file a part names.
MAX_MESH_BYTES = 64 * 2**20
#: Most triangles and vertices one mesh file may have (a part's body).
MAX_TRIANGLES = 2_000_000
MAX_VERTICES = 3 * MAX_TRIANGLES
#: Most nodes of a glTF scene (each may draw a mesh again: a bomb by instancing).
MAX_MESH_NODES = 10_000
#: Largest mesh coordinate, in the file's own units (a millimetre file of a 1000 m robot).
MAX_MESH_COORDINATE = 1e6
#: The temporaries of atomic writes (``.NAME.*.tmp``) and the folders uploads unpack
#: into before they are complete (``.partial-*``).
TMP_SUFFIX = ".tmp"
PARTIAL_PREFIX = ".partial-"

#: Every line of an OBJ but its faces (``f ...``, however indented).
_NOT_FACE = re.compile(rb"(?m)^(?![ \t]*f[ \t])[^\n]*\n?")
_DIGITS = re.compile(rb"[0-9]{%d,}" % (MAX_INT_DIGITS + 1))
_OPEN = np.zeros(256, dtype=np.int8)
_OPEN[[ord("["), ord("{")]] = 1
_OPEN[[ord("]"), ord("}")]] = -1


def _outside_strings(data: bytes) -> np.ndarray:
    """The bytes of JSON ``data`` with every string's content (quotes included) made
    spaces: a quote counts unless an odd run of backslashes precedes it. Vectorised."""
    a = np.frombuffer(data, dtype=np.uint8)
    n = np.arange(len(a), dtype=np.int64)
    slash = a == ord("\\")
    last_plain = np.maximum.accumulate(np.where(slash, -1, n))  # last non-backslash so far
    quotes = np.flatnonzero(a == ord('"'))
    before = quotes - 1
    run = np.where(before >= 0, before - last_plain[np.maximum(before, 0)], 0)
    real = quotes[run % 2 == 0]
    inside = np.zeros(len(a) + 1, dtype=np.int8)
    inside[real] = 1
    in_string = (np.cumsum(inside[:-1], dtype=np.int64) % 2 == 1)
    in_string[real] = True  # the quotes themselves
    out = a.copy()
    out[in_string] = ord(" ")
    return out


def json_problem(text: str | bytes) -> str | None:
    """What makes JSON ``text`` too hostile to parse, found on the text (outside strings)
    without parsing it, vectorised: nesting over MAX_JSON_DEPTH, a whole number of over
    MAX_INT_DIGITS digits; None when there is neither. The words follow a name
    ("r.json is nested ...", "the request body is nested ...")."""
    data = text.encode("utf-8", "surrogatepass") if isinstance(text, str) else text
    bare = _outside_strings(data)
    steps = _OPEN[bare]
    moves = steps[steps != 0]
    if len(moves):
        depth = int(np.cumsum(moves, dtype=np.int64).max())
        if depth > MAX_JSON_DEPTH:
            return f"is nested {depth} deep, over the limit of {MAX_JSON_DEPTH}"
    raw = bare.tobytes()
    for run in _DIGITS.finditer(raw):  # a long run of digits: a whole number, not a float's
        start, end = run.span()
        if raw[start - 1 : start] not in (b".", b"e", b"E", b"+") and \
                raw[end : end + 1] not in (b".", b"e", b"E"):
            return (f"has a whole number of {end - start} digits, over the limit of "
                    f"{MAX_INT_DIGITS}")
    return None


def _whole(text: str) -> int:
    digits = len(text.lstrip("-"))
    if digits > MAX_INT_DIGITS:
        raise ModelError(f"has a whole number of {digits} digits, over the limit of "
                         f"{MAX_INT_DIGITS}")
    return int(text)


def parse_json(text: str | bytes) -> object:
    """``text`` parsed as JSON, or a ModelError (one sentence): not JSON, nested over
    MAX_JSON_DEPTH, an integer of over MAX_INT_DIGITS digits (:func:`json_problem`)."""
    problem = json_problem(text)
    if problem:
        raise ModelError(problem)
    try:  # bytes are UTF-8 (json.loads would also take UTF-16 and UTF-32)
        return json.loads(text.decode("utf-8") if isinstance(text, bytes) else text,
                          parse_int=_whole)
    except ModelError:
        raise
    except json.JSONDecodeError as e:
        raise ModelError(f"is not valid JSON ({e.msg} at line {e.lineno} column {e.colno})"
                         ) from None
    except UnicodeDecodeError:
        raise ModelError("is not UTF-8 text") from None
    except (RecursionError, ValueError) as e:  # json_problem makes these unlikely
        raise ModelError(f"cannot be read as JSON ({str(e)[:80]})") from None


# -- mesh files ----------------------------------------------------------------------
def _ply_counts(data: bytes) -> tuple[int, int] | None:
    end = data.find(b"end_header", 0, 65536)
    if not data.startswith(b"ply") or end < 0:
        return None
    header = data[:end].decode("ascii", "replace")
    counts = dict(re.findall(r"element\s+(vertex|face)\s+(\d{1,19})", header))
    # a PLY face may be a polygon: at most (the bytes of the file) triangles more
    return int(counts.get("vertex", 0)), int(counts.get("face", 0))


def _gltf_counts(document: object) -> tuple[int, int] | None:
    """Upper bounds from a glTF's accessors: every mesh as often as nodes use it."""
    if not isinstance(document, dict):
        return None
    accessors, meshes = document.get("accessors", []), document.get("meshes", [])
    nodes = document.get("nodes", [])
    if not all(isinstance(x, list) for x in (accessors, meshes, nodes)):
        return None

    def count(index: object) -> int:
        if isinstance(index, int) and 0 <= index < len(accessors):
            found = accessors[index]
            if isinstance(found, dict) and isinstance(found.get("count"), int):
                return int(found["count"])
        return 0

    per_mesh = []
    for mesh in meshes:
        v = t = 0
        for prim in (mesh.get("primitives", []) if isinstance(mesh, dict) else []):
            if not isinstance(prim, dict):
                continue
            attributes = prim.get("attributes")
            verts = count(attributes.get("POSITION")) if isinstance(attributes, dict) else 0
            v += verts
            t += (count(prim["indices"]) if "indices" in prim else verts) // 3
        per_mesh.append((v, t))
    if len(nodes) > MAX_MESH_NODES:
        raise ModelError(f"{len(nodes):,} scene nodes, over the limit of {MAX_MESH_NODES:,}")
    uses = [n.get("mesh") for n in nodes if isinstance(n, dict)]
    used = [per_mesh[m] for m in uses if isinstance(m, int) and 0 <= m < len(per_mesh)]
    used = used or per_mesh
    return sum(v for v, _ in used), sum(t for _, t in used)


def mesh_counts(data: bytes, suffix: str) -> tuple[int, int] | None:
    """(vertices, triangles) of a mesh file's bytes, upper bounds read from its header
    (binary STL, PLY, glTF, GLB) or counted in its text (OBJ, ASCII STL) without
    parsing it; None when the kind is not one of these (trimesh judges it). A glTF of
    over MAX_MESH_NODES nodes is a ModelError (the words follow the file's name)."""
    kind = suffix.lower().lstrip(".")
    if kind == "stl":
        n = struct.unpack("<I", data[80:84])[0] if len(data) >= 84 else 0
        if len(data) >= 84 and (84 + 50 * n == len(data) or data[:5].lower() != b"solid"):
            return 3 * n, n  # binary: the header's count
        n = data.count(b"endfacet")
        return 3 * n, n
    if kind == "obj":
        # every "v " however indented: an upper bound of the vertex lines
        verts = data.count(b"v ") + data.count(b"v\t")
        if data.count(b"f ") + data.count(b"f\t") > MAX_TRIANGLES:  # cheap first look
            return verts, data.count(b"f ") + data.count(b"f\t")
        # a face of n corners is fanned into n - 2 triangles: at most the blanks of its
        # line less 2 (one polygon line of a million corners is a million triangles)
        faces = _NOT_FACE.sub(b"", data)
        lines = faces.count(b"\n") + (not faces.endswith(b"\n") and len(faces) > 0)
        return verts, max(faces.count(b" ") + faces.count(b"\t") - 2 * lines, 0)
    if kind == "ply":
        return _ply_counts(data)
    if kind == "glb":
        if len(data) < 20 or data[:4] != b"glTF":
            return None
        length = struct.unpack("<I", data[12:16])[0]
        return _gltf_counts(_document(data[20 : 20 + length]))
    if kind == "gltf":
        return _gltf_counts(_document(data))
    return None


def _document(data: bytes) -> object:
    """A glTF's JSON, or None when it is not JSON (trimesh then says what is wrong)."""
    try:
        return parse_json(data)
    except ModelError:
        return None


_OBJ_ZERO = re.compile(rb"^f[ \t][^\n]*?(?<=[ \t])0(?=[/ \t\r\n]|$)", re.M)


def check_mesh_bytes(data: bytes, suffix: str, name: str) -> None:
    """Refuse (ModelError naming ``name``) a mesh file over MAX_MESH_BYTES, over
    MAX_TRIANGLES or MAX_VERTICES by its header or its counted lines, or an OBJ with
    a face index 0, before it is parsed."""
    if len(data) > MAX_MESH_BYTES:
        raise ModelError(f"mesh file '{name}' is {len(data):,} bytes, over the limit of "
                         f"{MAX_MESH_BYTES:,}")
    try:
        counts = mesh_counts(data, suffix)
    except ModelError as e:  # a count over a limit before the totals (glTF nodes)
        raise ModelError(f"mesh file '{name}' has {e.message}") from None
    if counts is not None:
        verts, tris = counts
        if tris > MAX_TRIANGLES:
            raise ModelError(f"mesh file '{name}' has {tris:,} triangles, over the limit of "
                             f"{MAX_TRIANGLES:,}")
        if verts > MAX_VERTICES:
            raise ModelError(f"mesh file '{name}' has {verts:,} vertices, over the limit of "
                             f"{MAX_VERTICES:,}")
    if suffix.lower().lstrip(".") == "obj" and _OBJ_ZERO.search(data):
        raise ModelError(f"mesh file '{name}' has a face with vertex index 0 (OBJ counts "
                         "vertices from 1)")


def check_mesh_arrays(vertices: np.ndarray, faces: np.ndarray, name: str) -> None:
    """Refuse a parsed mesh whose vertices are not finite or beyond MAX_MESH_COORDINATE,
    whose faces index past its vertices, or whose every triangle has zero area."""
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces)
    if len(F) == 0:
        raise ModelError(f"mesh file '{name}' holds no triangles")
    if len(F) > MAX_TRIANGLES:
        raise ModelError(f"mesh file '{name}' has {len(F):,} triangles, over the limit of "
                         f"{MAX_TRIANGLES:,}")
    if not np.all(np.isfinite(V)):
        raise ModelError(f"mesh file '{name}' has a non-finite vertex")
    if len(V) and float(np.abs(V).max()) > MAX_MESH_COORDINATE:
        raise ModelError(f"mesh file '{name}' has a vertex {float(np.abs(V).max()):g} from "
                         f"the origin, beyond the limit of {MAX_MESH_COORDINATE:g}")
    if F.min() < 0 or F.max() >= len(V):
        raise ModelError(f"mesh file '{name}' has a face naming a vertex it does not have")
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    if not np.any(np.linalg.norm(np.cross(b - a, c - a), axis=1) > 0):
        raise ModelError(f"mesh file '{name}' has no triangle of non-zero area")


# -- paths, disk errors, leftovers ---------------------------------------------------
def inside_any(path: Path | str, roots: Iterable[Path | str]) -> bool:
    """Whether ``path``, resolved (links followed), lies inside one of ``roots``."""
    where = Path(path).resolve()
    return any(where.is_relative_to(Path(r).resolve()) for r in roots)


#: What a full disk and a folder that may not be written look like.
DISK_FULL = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG})
READ_ONLY = frozenset({errno.EROFS, errno.EACCES, errno.EPERM})


def disk_refusal(e: OSError, shown: str) -> tuple[int, str]:
    """(status, sentence) for a write the disk refused: 507 when it is full, 409 when
    the folder is read-only, else 500; ``shown`` names the user's file."""
    if e.errno in DISK_FULL:
        return 507, (f"{shown} could not be written: the disk is full; free some space and "
                     "try again (the old file, if any, is whole)")
    if e.errno in READ_ONLY:
        return 409, (f"{shown} could not be written: its folder is read-only "
                     f"({e.strerror or 'permission denied'}); make the workspace writable "
                     "or start the server with another one (the old file, if any, is whole)")
    return 500, f"{shown} could not be written: {e.strerror or type(e).__name__}"


def remove_leftovers(folder: Path, *, recursive: bool = False) -> list[str]:
    """Delete what writes and uploads killed part way left in ``folder`` (and, with
    ``recursive``, every folder under it): ``.NAME.*.tmp`` files and ``.partial-*``
    folders (never through a link); returns their names."""
    if not folder.is_dir() or folder.is_symlink():
        return []
    gone = []
    entries = folder.rglob(".*") if recursive else folder.glob(".*")
    for p in sorted(entries, key=lambda q: len(q.parts)):
        if p.is_symlink() or not p.exists():
            continue
        if p.is_dir() and p.name.startswith(PARTIAL_PREFIX):
            shutil.rmtree(p, ignore_errors=True)
            gone.append(p.name)
        elif p.is_file() and p.name.endswith(TMP_SUFFIX):
            p.unlink(missing_ok=True)
            gone.append(p.name)
    return gone
