"""Posing an assembly: the attach transform A, the joint transform J and
``T_limb = T_parent · J · A`` (docs/format.md, "How a limb is placed").

Everything is computed from the joint values every time, so nothing drifts
however long the sliders are dragged. Each joint's local ``J·A`` is its
attach transform plus two constant matrices weighted by sin d and 1 - cos d
(Rodrigues folded in once, per joint); the tree is then composed level by
level or by pointer doubling (ceil(log2 depth) vectorised passes), whichever
a cost model finds cheaper, never one Python step per limb. The batched form
poses ``N`` joint-value sets at once and works in chunks to bound its memory.
"""

from __future__ import annotations

import warnings
import weakref
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.errors import ModelError
from app.engine.model import Assembly, Structure
from app.engine.tolerances import TOL
from app.engine.transforms import Array, rotation_about_axis, rotation_about_line, transform_from

_REVOLUTE, _PRISMATIC = 0, 1


def attach_rotation(u: ArrayLike, v: ArrayLike) -> Array:
    """The smallest rotation taking unit ``u`` onto unit ``v`` (docs/format.md, attach).

    About ``u × v`` by the angle with cosine ``u·v`` and sine ``|u × v|``; the
    identity when parallel; when opposite, half a turn about ``unit(u × e)``
    with ``e`` the coordinate axis of u's smallest component (first on a tie).
    u, v : (..., 3), broadcast; returns (..., 3, 3), one vectorised pass.

    Near opposite (``u·v < 0``) the axis from a short cross product carries a
    rounding error of about 1e-16 / |u × v| along u, which Rodrigues would turn
    into as much error in ``R u``; there the same rotation is built from the
    frames ``[u, n × u, n]`` and ``[v, n × v, n]`` (n made exactly normal to
    u), so ``R u = v`` to rounding however close to opposite they are.
    """
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    u, v = np.broadcast_arrays(u, v)
    axis = np.cross(u, v)
    s = np.linalg.norm(axis, axis=-1)
    c = np.einsum("...i,...i->...", u, v)
    parallel = s <= TOL.parallel
    e = np.eye(3)[np.argmin(np.abs(u), axis=-1)]
    flip = np.cross(u, e)  # the half-turn axis, used where u and v are opposite
    axis = np.where(parallel[..., None], flip, axis)
    norm = np.linalg.norm(axis, axis=-1)
    unit = axis / np.where(norm > 0, norm, 1.0)[..., None]
    R = rotation_about_axis(unit, np.where(parallel, np.pi, np.arctan2(s, c)))
    near = ~parallel & (c < 0)
    if np.any(near):  # rebuilt from frames about n, exactly normal to u
        uu, vv = u[near], v[near]
        n = unit[near]
        n = n - np.einsum("ki,ki->k", n, uu)[:, None] * uu
        n /= np.linalg.norm(n, axis=-1)[:, None]
        Fu = np.stack([uu, np.cross(n, uu), n], axis=-1)
        Fv = np.stack([vv, np.cross(n, vv), n], axis=-1)
        R[near] = Fv @ np.swapaxes(Fu, -1, -2)
    return np.where((parallel & (c > 0))[..., None, None], np.eye(3), R)


def attach_transform(p0: ArrayLike, p1: ArrayLike, q0: ArrayLike, q1: ArrayLike) -> Array:
    """A: turns the limb so Q0→Q1 lines up with P0→P1, then moves Q0 onto P0.

    Each point (..., 3), broadcast; returns (..., 4, 4)."""
    p0, p1, q0, q1 = (np.asarray(x, dtype=np.float64) for x in (p0, p1, q0, q1))
    u = (q1 - q0) / np.linalg.norm(q1 - q0, axis=-1, keepdims=True)
    v = (p1 - p0) / np.linalg.norm(p1 - p0, axis=-1, keepdims=True)
    R = attach_rotation(u, v)
    return transform_from(R, p0 - np.einsum("...ij,...j->...i", R, q0))


@dataclass(frozen=True, eq=False)
class Compiled:
    """What posing needs of an assembly, precomputed once per (immutable) assembly.

    attach : (L, 4, 4) A for each limb (a root's own transform)
    hinge_point, hinge_dir : (J, 3) P0 and unit v of each joint, parent coordinates
    joint_limb : (J,) limb of each joint; kind : (J,) 0 revolute, 1 prismatic
    datum : (J,); parent : (L,) -1 for roots
    point_owner : (P,) limb of each shape point; local_points : (P, 3); offsets : (L + 1,)
    levels : the non-root limbs grouped by depth; doubling_sizes : limbs still
    unfinished at each pointer-doubling pass (for choosing the cheaper way)
    swing, fold : (J, 4, 4) the joint's local transform ``J·A`` is
    ``A + α swing + β fold`` (see :func:`local_joint_transforms`)
    moving : the same for every joint that moves, the J free ones first (in
    joint-vector order) then the mimics; its ``source``, ``gain`` and
    ``offset`` give each one's value ``gain · q[source] + offset``
    """

    attach: Array
    hinge_point: Array
    hinge_dir: Array
    joint_limb: NDArray[np.int64]
    kind: NDArray[np.int64]
    datum: Array
    parent: NDArray[np.int64]
    point_owner: NDArray[np.int64]
    local_points: Array
    offsets: NDArray[np.int64]
    levels: tuple[NDArray[np.int64], ...]
    doubling_sizes: tuple[int, ...]
    swing: Array
    fold: Array
    moving: Moving


@dataclass(frozen=True, eq=False)
class Moving:
    """Every joint that moves (K = J free + mimics), for posing and Jacobians.

    limb, kind, datum, hinge_point, hinge_dir, swing, fold : as in :class:`Compiled`,
    (K, ...); source : (K,) the column of q each follows; gain, offset : (K,),
    so the values are ``q[:, source] * gain + offset`` (1 and 0 for a free joint);
    free : J, the free joints (the first J rows).
    """

    limb: NDArray[np.int64]
    kind: NDArray[np.int64]
    datum: Array
    hinge_point: Array
    hinge_dir: Array
    swing: Array
    fold: Array
    source: NDArray[np.int64]
    gain: Array
    offset: Array
    free: int

    def values(self, q: Array) -> Array:
        """(..., J) joint vectors -> (..., K) the value of every moving joint."""
        return q[..., self.source] * self.gain + self.offset

    def spread(self, columns: Array) -> Array:
        """(..., K) per moving joint -> (..., J): each mimic's column, times its
        gain, added to its source's (the chain rule for a Jacobian)."""
        E = np.zeros((len(self.source), self.free))
        E[np.arange(len(self.source)), self.source] = self.gain
        return columns @ E


_CACHE: weakref.WeakKeyDictionary[Structure, Compiled] = weakref.WeakKeyDictionary()


def _compiled(assembly: Assembly) -> Compiled:
    # Keyed on the assembly's structure token: shared by assemblies that differ
    # only in joint values (which Compiled does not hold), dropped with them.
    found = _CACHE.get(assembly.structure)
    if found is None:
        found = _CACHE[assembly.structure] = _compile(assembly)
    return found


def _compile(assembly: Assembly) -> Compiled:
    L = len(assembly.limbs)
    attach = np.tile(np.eye(4), (L, 1, 1))
    hinge = np.zeros((L, 2, 3))
    # Gather every child's four hinge points (one Python step per limb, no maths),
    # then build all attach transforms in one vectorised call.
    children, P, Q = [], np.zeros((L, 2, 3)), np.zeros((L, 2, 3))
    for i, limb in enumerate(assembly.limbs):
        if limb.parent is None:
            if limb.transform is not None:
                attach[i] = np.asarray(limb.transform, dtype=np.float64)
            continue
        # Assembly.create refuses a child without both hinge pairs
        assert limb.parent_points is not None and limb.points is not None
        parent_points = assembly.shapes[assembly.limbs[assembly.index[limb.parent]].shape].points
        P[i] = parent_points[list(limb.parent_points)]
        Q[i] = assembly.shapes[limb.shape].points[list(limb.points)]
        children.append(i)
    if children:
        k = np.array(children)
        attach[k] = attach_transform(P[k, 0], P[k, 1], Q[k, 0], Q[k, 1])
        hinge[k, 0] = P[k, 0]
        hinge[k, 1] = (P[k, 1] - P[k, 0]) / np.linalg.norm(P[k, 1] - P[k, 0], axis=1)[:, None]
        for i in (i for i in children if assembly.limbs[i].twist):
            twist = assembly.limbs[i].twist
            attach[i] = rotation_about_line(hinge[i, 0], hinge[i, 1], twist) @ attach[i]
    joints = assembly.joint_index
    J = len(joints)
    mimics = np.array(assembly.mimics, dtype=np.int64)
    every = np.concatenate([joints, mimics]).astype(np.int64)
    kinds = np.array(
        [_PRISMATIC if assembly.limbs[i].joint == "prismatic" else _REVOLUTE for i in every],
        dtype=np.int64,
    )
    datum = np.array([assembly.limbs[i].datum for i in every], dtype=np.float64)
    column = {name: k for k, name in enumerate(assembly.joint_names)}
    follow = [assembly.limbs[i].mimic for i in mimics]
    source = np.concatenate([np.arange(J), [column[m.limb] for m in follow]]).astype(np.int64)
    gain = np.concatenate([np.ones(J), [m.multiplier for m in follow]]).astype(np.float64)
    offset = np.concatenate([np.zeros(J), [m.offset for m in follow]]).astype(np.float64)
    sf = _swing_and_fold(attach[every], hinge[every, 0], hinge[every, 1], kinds)
    moving = Moving(every, kinds, datum, hinge[every, 0], hinge[every, 1], sf["swing"],
                    sf["fold"], source, gain, offset, J)
    depth_max = int(assembly.depth.max()) if L else 0
    shape_points = [assembly.shapes[limb.shape].points for limb in assembly.limbs]
    counts = np.array([len(p) for p in shape_points], dtype=np.int64)
    return Compiled(
        attach=attach,
        hinge_point=moving.hinge_point[:J],
        hinge_dir=moving.hinge_dir[:J],
        joint_limb=joints,
        kind=kinds[:J],
        datum=datum[:J],
        parent=assembly.parent_index,
        point_owner=np.repeat(np.arange(L), counts),
        local_points=np.concatenate(shape_points) if L else np.zeros((0, 3)),
        offsets=np.concatenate([[0], np.cumsum(counts)]),
        levels=_levels(assembly.depth, depth_max),
        doubling_sizes=_doubling_sizes(assembly.parent_index),
        swing=moving.swing[:J],
        fold=moving.fold[:J],
        moving=moving,
    )


def _levels(depth: NDArray[np.int64], depth_max: int) -> tuple[NDArray[np.int64], ...]:
    """The limbs of each depth 1..depth_max, in file order: one stable sort and a split
    (a pass over every limb per depth would cost a long chain its length squared)."""
    order = np.argsort(depth, kind="stable")
    bounds = np.searchsorted(depth[order], np.arange(1, depth_max + 2))
    return tuple(order[bounds[k] : bounds[k + 1]] for k in range(depth_max))


def _swing_and_fold(A: Array, p0: Array, v: Array, kinds: NDArray[np.int64]) -> dict:
    """Constant parts of ``J·A`` per joint: A (J, 4, 4), p0 and unit v (J, 3).

    Revolute, with K = [v]x and Rodrigues ``R = I + sin d K + (1 - cos d) K²``:
    ``J·A = [R Ra, R (ta - p0) + p0] = A + sin d [K Ra, K (ta - p0)]
    + (1 - cos d) [K² Ra, K² (ta - p0)]``. Prismatic: ``J·A = A + d [0, v]``.
    """
    K = np.zeros((len(v), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    K -= np.swapaxes(K, 1, 2)
    arm = np.concatenate([A[:, :3, :3], (A[:, :3, 3] - p0)[..., None]], axis=2)  # (J, 3, 4)
    swing, fold = np.zeros((len(v), 4, 4)), np.zeros((len(v), 4, 4))
    swing[:, :3] = K @ arm
    fold[:, :3] = K @ swing[:, :3]
    slide = kinds == _PRISMATIC
    swing[slide] = 0.0
    swing[slide, :3, 3] = v[slide]
    fold[slide] = 0.0
    return {"swing": swing, "fold": fold}


def _doubling_sizes(parent: NDArray[np.int64]) -> tuple[int, ...]:
    anc, sizes = parent.copy(), []
    active = np.flatnonzero(anc >= 0)
    while active.size:
        sizes.append(int(active.size))
        anc[active] = anc[anc[active]]
        active = active[anc[active] >= 0]
    return tuple(sizes)


def compiled(assembly: Assembly) -> Compiled:
    """The precomputed posing data of ``assembly`` (cached for its lifetime)."""
    return _compiled(assembly)


def local_joint_transforms(c: Compiled | Moving, d: Array, attach: Array | None = None) -> Array:
    """``J·A`` of every joint for moves ``d`` (J, n) = value - datum: (J, n, 4, 4).

    ``A + α swing + β fold`` with α = sin d, β = 1 - cos d = 2 sin²(d/2)
    (revolute) or α = d, β = 0 (prismatic): two fused updates, no matrix built
    and multiplied per joint and value set. ``c`` a :class:`Compiled` (the free
    joints) or its :class:`Moving` (every joint that moves; then ``attach``,
    the (L, 4, 4) attach transforms, is needed).
    """
    revolute = (c.kind == _REVOLUTE)[:, None]
    alpha = np.where(revolute, np.sin(d), d)[..., None, None]
    beta = np.where(revolute, 2.0 * np.sin(0.5 * d) ** 2, 0.0)[..., None, None]
    if isinstance(c, Moving):
        assert attach is not None, "a Moving needs its limbs' attach transforms"
        A = attach[c.limb, None]
    else:
        A = c.attach[c.joint_limb, None]
    return A + alpha * c.swing[:, None] + beta * c.fold[:, None]


#: Cost model for choosing how to compose the tree: seconds per numpy call
#: and per 4x4 product (measured on the 2-core CI machine; only ratios matter).
_CALL_COST, _PRODUCT_COST = 15e-6, 0.12e-6


def compose_tree(local: Array, c: Compiled, method: str | None = None) -> Array:
    """World transforms from local ones: ``T_i = T_parent(i) · local_i``.

    local : (L, n, 4, 4), limbs first so each gather copies whole blocks.
    Two exact ways, the cheaper one chosen by a cost model: level by level
    (one vectorised step per tree depth: the fewest products, best for big
    batches), or pointer doubling (every pass multiplies each unfinished limb
    by its current ancestor's product and jumps two steps up, so depth D takes
    ceil(log2 D) passes: the fewest numpy calls, best for one deep pose).
    ``method`` forces ``"levels"`` or ``"doubling"``.
    """
    n = local.shape[1]
    by_level = len(c.levels) * _CALL_COST + sum(map(len, c.levels)) * n * _PRODUCT_COST
    doubling = sum(_CALL_COST + k * n * _PRODUCT_COST for k in c.doubling_sizes)
    M = np.array(local, dtype=np.float64, copy=True)
    if method == "levels" or (method is None and by_level <= doubling):
        for idx in c.levels:
            M[idx] = M[c.parent[idx]] @ M[idx]
        return M
    anc = c.parent.copy()
    active = np.flatnonzero(anc >= 0)
    while active.size:
        M[active] = M[anc[active]] @ M[active]
        anc[active] = anc[anc[active]]
        active = active[anc[active] >= 0]
    return M


def _check_q(assembly: Assembly, q: Array) -> Array:
    J = len(assembly.joint_names)
    if q.shape[-1:] != (J,):
        raise ModelError(
            f"expected {J} joint values per set ({', '.join(assembly.joint_names)}), "
            f"got shape {q.shape}"
        )
    if not np.all(np.isfinite(q)):
        raise ModelError("joint values must be finite numbers")
    return q


#: How world transforms are composed from local ones: (local (L, n, 4, 4), Compiled) ->
#: world (L, n, 4, 4); :func:`compose_tree` here, a compiled one where a layer above has
#: one (app.collision.compose).
Compose = Callable[[Array, Compiled], Array]


def _pose_q(assembly: Assembly, q: Array, compose: Compose | None = None) -> Array:
    """q (n, J) -> world transforms (L, n, 4, 4), limbs first."""
    c = _compiled(assembly)
    local = np.empty((len(c.attach), len(q), 4, 4))
    local[...] = c.attach[:, None]
    m = c.moving
    if len(m.limb):
        local[m.limb] = local_joint_transforms(m, (m.values(q) - m.datum).T, c.attach)
    return (compose or compose_tree)(local, c)


def limb_transforms(assembly: Assembly, q: ArrayLike | None = None) -> Array:
    """World transform of every limb, in file order: (L, 4, 4).

    q : (J,) joint values in ``assembly.joint_names`` order; default the
    assembly's own values.
    """
    q = assembly.joint_values() if q is None else np.asarray(q, dtype=np.float64)
    return _pose_q(assembly, _check_q(assembly, q)[None])[:, 0]


#: Working memory of one chunk of a batch: small enough to stay in cache.
DEFAULT_CHUNK_BYTES = 32 * 2**20


def iter_pose_batch(
    assembly: Assembly, q: ArrayLike, *, chunk_bytes: int = DEFAULT_CHUNK_BYTES,
    compose: Compose | None = None,
) -> Iterator[tuple[slice, Array]]:
    """Pose many joint-value sets, a chunk at a time: yields ``(rows, (n, L, 4, 4))``.

    q : (N, J). Each chunk's working memory stays near ``chunk_bytes``. ``compose``:
    how the local transforms are composed (default :func:`compose_tree`; it may
    compose ``local`` in place).
    """
    q = _check_q(assembly, np.atleast_2d(np.asarray(q, dtype=np.float64)))
    per_set = max(1, len(assembly.limbs)) * 16 * 8 * 3  # local, world and a temporary
    step = max(1, chunk_bytes // per_set)
    for start in range(0, len(q), step):
        rows = slice(start, min(start + step, len(q)))
        yield rows, np.moveaxis(_pose_q(assembly, q[rows], compose), 0, 1)


def pose_batch(
    assembly: Assembly, q: ArrayLike, *, chunk_bytes: int = DEFAULT_CHUNK_BYTES
) -> Array:
    """World transforms for every set of joint values: q (N, J) -> (N, L, 4, 4).

    Computed in chunks of about ``chunk_bytes`` into one output array; use
    :func:`iter_pose_batch` when even the output would not fit.
    """
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    out = np.empty((len(q), len(assembly.limbs), 4, 4))
    for rows, chunk in iter_pose_batch(assembly, q, chunk_bytes=chunk_bytes):
        out[rows] = chunk
    return out


@dataclass(frozen=True, eq=False)
class Pose:
    """A solved pose: limb transforms (L, 4, 4) and all world points (P, 3).

    ``points_of(i)`` is limb i's slice of ``points``, in its shape's point order.
    """

    assembly: Assembly
    transforms: Array
    points: Array

    def points_of(self, limb: int) -> Array:
        o = _compiled(self.assembly).offsets
        return self.points[o[limb] : o[limb + 1]]


def world_points(assembly: Assembly, transforms: Array) -> Array:
    """Every shape point in world coordinates, one vectorised transform: (..., P, 3)."""
    c = _compiled(assembly)
    T = transforms[..., c.point_owner, :, :]
    return np.einsum("...pij,pj->...pi", T[..., :3, :3], c.local_points) + T[..., :3, 3]


def pose(assembly: Assembly, q: ArrayLike | None = None) -> Pose:
    """Pose ``assembly`` at ``q`` (default its own values): transforms and world points."""
    T = limb_transforms(assembly, q)
    return Pose(assembly, T, world_points(assembly, T))


def solve(assembly: Assembly, q: ArrayLike | None = None) -> Pose:
    """The old name of :func:`pose`, kept for one release (DeprecationWarning)."""
    warnings.warn("app.engine.pose.solve is now pose (the old name goes in the next release)",
                  DeprecationWarning, stacklevel=2)
    return pose(assembly, q)
