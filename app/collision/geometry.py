"""The limbs' collision geometry as coal objects, with bounding spheres (docs/collision.md).

Each limb's items come from app.formats.collision_geometry (a part's
``collision``, else its mesh, else capsules along its lines). A mesh file is
its convex hull (trimesh); box, cylinder, sphere and capsule are coal's own
primitives (a coal Box takes full edge lengths, a Cylinder and a Capsule
radius and full length along z, as the file does). Every geometry carries a
bounding sphere in its own coordinates, for the broad phase (a hull's is its
smallest enclosing sphere, trimesh's ``minimum_nsphere``), and a bounding box
(a primitive's own, a hull's smallest oriented one, trimesh's
``bounding_box_oriented``), for the broad phase's second test.

The pairs checked are every pair of limbs that both have geometry and are not
allowed (:attr:`~app.engine.model.Assembly.allowed_pairs`: limb/parent and the
assembly's ``allowed_collisions``), each limb pair standing for all pairs of
their geometries. The model is cached per assembly structure (a slider move
keeps it). Metres; ``p_limb = local @ p_geometry``.
"""

from __future__ import annotations

import threading
import weakref
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import coal
import numpy as np
import trimesh
from numpy.typing import NDArray

from app.engine.errors import ModelError
from app.engine.model import Assembly, MeshItem, Structure
from app.formats.collision_geometry import item_hull, limb_collision_items

_MODELS: weakref.WeakKeyDictionary[Structure, dict] = weakref.WeakKeyDictionary()
#: Most pairs of geometries one robot may have to check (memory and time bound).
MAX_GEOMETRY_PAIRS = 250_000


@dataclass(frozen=True, eq=False)
class Workspace:
    """coal objects one check at a time reuses (one transform per geometry)."""

    transforms: list[coal.Transform3s]
    request: coal.DistanceRequest
    result: coal.DistanceResult
    verdict_request: coal.CollisionRequest
    verdict: coal.CollisionResult
    lock: threading.Lock


@dataclass(frozen=True, eq=False)
class CollisionModel:
    """The collision geometry of one assembly structure.

    ``owner`` (G,) the limb of each geometry; ``local`` (G, 4, 4) its place in the
    limb's shape coordinates; ``center`` (G, 3), ``radius`` (G,) its bounding sphere
    in its own coordinates; ``geometries`` the coal objects. ``pairs`` (K, 2) the limb
    pairs checked (file order, lower index first), ``pair_names`` their names;
    ``geom_a``, ``geom_b`` (P,) every geometry pair checked, grouped by limb pair,
    ``starts`` (K,) where each limb pair's geometry pairs begin (K empty: no pair);
    ``solvers`` coal's distance of each geometry pair, made the first time it is needed;
    ``box`` (G, 4, 4) each bounding box's place in its geometry's coordinates, ``half``
    (G, 3) its half edge lengths.
    """

    limb_names: tuple[str, ...]
    owner: NDArray[np.int64]
    local: NDArray[np.float64]
    center: NDArray[np.float64]
    radius: NDArray[np.float64]
    kinds: tuple[str, ...]
    geometries: tuple[coal.CollisionGeometry, ...]
    pairs: NDArray[np.int64]
    geom_a: NDArray[np.int64]
    geom_b: NDArray[np.int64]
    geom_pair: NDArray[np.int64]
    starts: NDArray[np.int64]
    solvers: dict[int, coal.ComputeDistance]
    box: NDArray[np.float64]
    half: NDArray[np.float64]

    @cached_property
    def pair_names(self) -> tuple[tuple[str, str], ...]:
        return tuple((self.limb_names[a], self.limb_names[b]) for a, b in self.pairs.tolist())

    @cached_property
    def geom_lists(self) -> tuple[list[int], list[int]]:
        """``geom_a`` and ``geom_b`` as Python lists (read once per narrow-phase call)."""
        return self.geom_a.tolist(), self.geom_b.tolist()

    @cached_property
    def workspace(self) -> Workspace:
        """Reusable coal transforms and request/result objects, with the lock guarding them."""
        verdict = coal.CollisionRequest()
        verdict.enable_contact = False  # the verdict alone: GJK, no EPA for a depth
        return Workspace([coal.Transform3s() for _ in self.geometries], coal.DistanceRequest(),
                         coal.DistanceResult(), verdict, coal.CollisionResult(),
                         threading.Lock())

    @cached_property
    def colliders(self) -> list[coal.ComputeCollision]:
        """coal's collide of each geometry pair (``geom_a``, ``geom_b`` order), made the
        first time a verdict is asked."""
        g = self.geometries
        return [coal.ComputeCollision(g[a], g[b]) for a, b in zip(*self.geom_lists, strict=True)]

    @cached_property
    def limb_spheres(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(L, 3) centres in the limbs' shape coordinates and (L,) radii of a sphere around
        each limb's geometries' bounding spheres (radius 0 at the origin for a limb without
        geometry, which is in no pair)."""
        c = np.einsum("gij,gj->gi", self.local[:, :3, :3], self.center) + self.local[:, :3, 3]
        L = len(self.limb_names)
        centre, radius = np.zeros((L, 3)), np.zeros(L)
        for i in np.unique(self.owner).tolist():
            mine = self.owner == i
            r = self.radius[mine, None]
            centre[i] = ((c[mine] - r).min(axis=0) + (c[mine] + r).max(axis=0)) / 2
            radius[i] = float((np.linalg.norm(c[mine] - centre[i], axis=1) + r[:, 0]).max())
        return centre, radius

    @property
    def colliding_limbs(self) -> tuple[str, ...]:
        """The limbs that have collision geometry."""
        return tuple(self.limb_names[i] for i in sorted(set(self.owner.tolist())))


def collision_model(assembly: Assembly, *, radius: float | None = None,
                    base: Path | str | None = None) -> CollisionModel:
    """The collision geometry of ``assembly`` (cached per structure and radius).

    ``radius``: of the default capsules along lines (default the mesh export's tube
    radius); ``base`` resolves relative mesh files that name no folder of their own.
    A mesh file that cannot be read, or whose hull is flat, is a ModelError naming it.
    """
    key = (radius, None if base is None else str(base))
    cached = _MODELS.setdefault(assembly.structure, {})
    if key not in cached:
        cached[key] = _build(assembly, radius, base)
    return cached[key]


def _build(assembly: Assembly, radius: float | None, base: Path | str | None) -> CollisionModel:
    owner, local, center, rad, kinds, geoms, boxes, halves = [], [], [], [], [], [], [], []
    for i, items in enumerate(limb_collision_items(assembly, radius)):
        limb = assembly.limbs[i]
        for k, item in enumerate(items):
            g, T, c, r, box, half = _geometry(
                item, f"limb '{limb.name}' (shape '{limb.shape}'): collision item {k}", base)
            boxes.append(box)
            halves.append(half)
            owner.append(i)
            local.append(T)
            center.append(c)
            rad.append(r)
            kinds.append(item.kind)
            geoms.append(g)
    owner_a = np.array(owner, dtype=np.int64)
    ga_, gb_ = _geometry_pairs(assembly, owner_a)
    key = owner_a[ga_] * len(assembly.limbs) + owner_a[gb_]
    order = np.argsort(key, kind="stable")  # each limb pair's geometry pairs together
    ga_, gb_, key = ga_[order], gb_[order], key[order]
    keys, first, gp_ = np.unique(key, return_index=True, return_inverse=True)
    pairs = np.column_stack([keys // len(assembly.limbs), keys % len(assembly.limbs)])
    names = [lb.name for lb in assembly.limbs]
    return CollisionModel(
        tuple(names), owner_a, np.array(local).reshape(-1, 4, 4),
        np.array(center).reshape(-1, 3), np.array(rad, dtype=np.float64), tuple(kinds),
        tuple(geoms), pairs.astype(np.int64).reshape(-1, 2), ga_, gb_,
        gp_.astype(np.int64).ravel(), first.astype(np.int64), {},
        np.array(boxes, dtype=np.float64).reshape(-1, 4, 4),
        np.array(halves, dtype=np.float64).reshape(-1, 3))


def _geometry_pairs(assembly: Assembly, owner: NDArray[np.int64]
                    ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Every pair (g, h) of geometries of two limbs that may collide, g < h, grouped by
    limb pair in file order (``owner`` is non-decreasing); a ModelError past
    MAX_GEOMETRY_PAIRS."""
    L = len(assembly.limbs)
    counts = np.bincount(owner, minlength=L)
    total = (int(counts.sum()) ** 2 - int((counts ** 2).sum())) // 2
    if total > MAX_GEOMETRY_PAIRS:
        raise ModelError(
            f"the robot has {total:,} pairs of collision geometry to check, over the limit "
            f"of {MAX_GEOMETRY_PAIRS:,}: give its parts fewer collision items (a capsule "
            'per limb, say), or "collision": [] to the parts that never touch')
    allowed = np.zeros((L, L), dtype=bool)
    for pair in assembly.allowed_pairs:
        a, b = (assembly.index[n] for n in pair)
        allowed[a, b] = allowed[b, a] = True
    ends = np.cumsum(counts)
    out_a, out_b = [], []
    for a in np.flatnonzero(counts).tolist():
        ia = np.arange(ends[a] - counts[a], ends[a])
        ib = np.flatnonzero((owner > a) & ~allowed[a][owner])
        A, B = np.meshgrid(ia, ib, indexing="ij")
        out_a.append(A.ravel())
        out_b.append(B.ravel())
    ga = np.concatenate(out_a) if out_a else np.zeros(0, dtype=np.int64)
    gb = np.concatenate(out_b) if out_b else np.zeros(0, dtype=np.int64)
    return ga.astype(np.int64), gb.astype(np.int64)


def _geometry(item: MeshItem, where: str, base: Path | str | None
              ) -> tuple[coal.CollisionGeometry, NDArray, NDArray, float, NDArray, NDArray]:
    """(coal geometry, its transform in the shape, bounding-sphere centre, radius, bounding
    box's transform in the geometry, its half edges)."""
    s = item.size
    T = np.asarray(item.transform, dtype=np.float64)
    eye, zero = np.eye(4), np.zeros(3)
    if item.kind == "box":
        return (coal.Box(*s), T, zero, float(np.linalg.norm(s) / 2), eye,
                np.asarray(s, dtype=np.float64) / 2)
    if item.kind == "cylinder":
        return (coal.Cylinder(s[0], s[1]), T, zero, float(np.hypot(s[0], s[1] / 2)), eye,
                np.array([s[0], s[0], s[1] / 2]))
    if item.kind == "sphere":
        return coal.Sphere(s[0]), T, zero, float(s[0]), eye, np.full(3, float(s[0]))
    if item.kind == "capsule":
        return (coal.Capsule(s[0], s[1]), T, zero, float(s[0] + s[1] / 2), eye,
                np.array([s[0], s[0], s[0] + s[1] / 2]))
    hull = item_hull(item, where, base)
    vertices = np.asarray(hull.vertices, dtype=np.float64)
    points = coal.StdVec_Vec3s()
    points.extend(list(vertices))
    faces = coal.StdVec_Triangle()
    faces.extend([coal.Triangle(int(a), int(b), int(c)) for a, b, c in hull.faces])
    c, _ = trimesh.nsphere.minimum_nsphere(vertices)  # the smallest enclosing sphere
    box = hull.bounding_box_oriented.primitive  # the smallest oriented box around it
    return (coal.Convex(points, faces), np.eye(4), np.asarray(c, dtype=np.float64),
            float(np.linalg.norm(vertices - c, axis=1).max()),
            np.asarray(box.transform, dtype=np.float64),
            np.asarray(box.extents, dtype=np.float64) / 2)

