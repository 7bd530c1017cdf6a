"""The rigid-body tree the dynamics runs on, built once per robot structure.

Each limb is a body whose frame is T_limb (app.engine.pose), carrying its part's
mass and its payload (app.dynamics.mass). Each joint that moves (the free ones,
then the mimics) turns or slides its limb about the hinge line fixed in the
parent (point P0 and unit v in the parent's shape coordinates), so in world
coordinates its motion axis is the spatial vector

- revolute: ``S = (R_p v, (T_p P0) × R_p v)``; prismatic: ``S = (0, R_p v)``

(angular part first, linear part the velocity of the point at the world origin),
with ``T_p`` the parent's world transform. A mimic's value is
``gain · q[source] + offset`` and its torque is carried by its source, times the
gain (docs/dynamics.md). Roots are fixed to the world.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.dynamics.mass import limb_masses
from app.engine.errors import ModelError
from app.engine.model import Assembly, Structure
from app.engine.pose import compiled

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Tree:
    """Arrays for the dynamics kernels (every one contiguous float64 or int64).

    order : (L,) limbs parents first; parent : (L,) -1 for a root; attach : (L, 4, 4);
    joint_of : (L,) the moving joint of each limb or -1; for the K moving joints:
    limb, kind (0 revolute, 1 prismatic), point (K, 3) P0 and axis (K, 3) v in the
    parent's coordinates, swing and fold (K, 4, 4) (J·A = A + α swing + β fold),
    datum, source, gain, offset (K,); free : J, the joint-vector length; mass (L,),
    com (L, 3), inertia (L, 3, 3) in shape coordinates; names : the joint vector's
    limb names; massless : the limbs a joint carries that have no mass.
    """

    order: NDArray[np.int64]
    parent: NDArray[np.int64]
    attach: Array
    joint_of: NDArray[np.int64]
    limb: NDArray[np.int64]
    kind: NDArray[np.int64]
    point: Array
    axis: Array
    swing: Array
    fold: Array
    datum: Array
    source: NDArray[np.int64]
    gain: Array
    offset: Array
    free: int
    mass: Array
    com: Array
    inertia: Array
    names: tuple[str, ...]
    massless: tuple[str, ...]

    def reduce(self, full: Array) -> Array:
        """(..., K) per moving joint -> (..., J): each mimic's entry, times its gain,
        added to its source's (the torque a leader carries for its mimics)."""
        return full @ self.selection()

    @cached_property
    def packed(self) -> tuple[NDArray[np.int64], Array]:
        """The tree as app.dynamics.compiled's two flat arrays: ints ``[L, K, order,
        parent, joint_of, limb, kind, source]`` and reals ``[attach, swing, fold, point,
        axis, datum, gain, offset, mass, com, inertia]``, each flattened."""
        L, K = len(self.parent), len(self.limb)
        ints = np.concatenate([[L, K], self.order, self.parent, self.joint_of, self.limb,
                               self.kind, self.source]).astype(np.int64)
        reals = np.concatenate([x.reshape(-1) for x in (
            self.attach, self.swing, self.fold, self.point, self.axis, self.datum, self.gain,
            self.offset, self.mass, self.com, self.inertia)]).astype(np.float64)
        return ints, reals

    def selection(self) -> Array:
        """(K, J) the matrix E with moving rates ``qd_K = E qd``."""
        E = np.zeros((len(self.source), self.free))
        E[np.arange(len(self.source)), self.source] = self.gain
        return E


def merged(tree: Tree) -> Tree:
    """The same torques and mass matrix from fewer bodies: each limb fixed to its
    parent (no moving joint, not a root) is merged into the nearest ancestor that
    moves (or the root), its mass, centre and inertia combined into that body's
    (parallel axes) and its children's attach, swing, fold and hinge carried into
    that body's coordinates; what no joint carries (a root and all that is fixed to
    it) gets mass 0, as its forces reach no joint. The joints, their order and the
    joint vector are unchanged; the torques agree with ``tree``'s to rounding.
    Bodies here are no longer limbs: for the kernels only (app.dynamics.compiled)."""
    L = len(tree.parent)
    keep = (tree.joint_of >= 0) | (tree.parent < 0)
    body = np.empty(L, dtype=np.int64)      # the kept limb each limb merges into
    rel = np.empty((L, 4, 4))               # limb i's frame in its body's frame
    carried = np.zeros(L, dtype=bool)
    for i in tree.order:
        p = tree.parent[i]
        carried[i] = tree.joint_of[i] >= 0 or (p >= 0 and carried[p])
        if keep[i]:
            body[i], rel[i] = i, np.eye(4)
        else:
            body[i], rel[i] = body[p], rel[p] @ tree.attach[i]
    kept = [int(i) for i in tree.order if keep[i]]
    new = np.full(L, -1, dtype=np.int64)
    new[kept] = np.arange(len(kept))
    n = len(kept)
    parent = np.array([new[body[tree.parent[i]]] if tree.parent[i] >= 0 else -1 for i in kept],
                      dtype=np.int64)
    into = np.array([rel[tree.parent[i]] if tree.parent[i] >= 0 else np.eye(4) for i in kept])
    attach = into @ tree.attach[kept]
    k_of = tree.joint_of[kept]
    moving = np.flatnonzero(k_of >= 0)
    hinge = np.zeros((len(tree.limb), 4, 4))  # each joint's parent frame in its new parent's
    hinge[k_of[moving]] = into[moving]
    R, t = hinge[:, :3, :3], hinge[:, :3, 3]
    mass, com, inertia = np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3, 3))
    for b in range(n):
        members = [i for i in range(L) if body[i] == kept[b] and tree.mass[i] > 0.0]
        m = float(sum(tree.mass[i] for i in members))
        if m == 0.0 or not carried[kept[b]]:
            continue
        centres = [rel[i, :3, :3] @ tree.com[i] + rel[i, :3, 3] for i in members]
        c = sum(tree.mass[i] * x for i, x in zip(members, centres, strict=True)) / m
        total = np.zeros((3, 3))
        for i, x in zip(members, centres, strict=True):
            d = x - c
            total += rel[i, :3, :3] @ tree.inertia[i] @ rel[i, :3, :3].T \
                + tree.mass[i] * (d @ d * np.eye(3) - np.outer(d, d))
        mass[b], com[b], inertia[b] = m, c, total

    def arr(x: ArrayLike, dtype: type = np.float64) -> NDArray:
        return np.ascontiguousarray(np.asarray(x, dtype=dtype))

    return replace(
        tree, order=np.arange(n, dtype=np.int64), parent=parent, attach=arr(attach),
        joint_of=arr(k_of, np.int64), limb=arr(new[tree.limb], np.int64),
        point=arr(np.einsum("kij,kj->ki", R, tree.point) + t),
        axis=arr(np.einsum("kij,kj->ki", R, tree.axis)),
        swing=arr(hinge @ tree.swing), fold=arr(hinge @ tree.fold),
        mass=mass, com=com, inertia=inertia)


_CACHE: weakref.WeakKeyDictionary[Structure, dict[bool, Tree]] = weakref.WeakKeyDictionary()


def tree_of(assembly: Assembly, *, payload: bool = True) -> Tree:
    """The dynamics tree of ``assembly`` (with its limbs' payloads when ``payload``),
    cached per structure (joint values and gravity are given per call)."""
    cached = _CACHE.setdefault(assembly.structure, {})
    if payload in cached:
        return cached[payload]
    c = compiled(assembly)
    m = c.moving
    masses = limb_masses(assembly, payload=payload)
    L = len(assembly.limbs)
    joint_of = np.full(L, -1, dtype=np.int64)
    joint_of[m.limb] = np.arange(len(m.limb))

    def arr(x: ArrayLike, dtype: type = np.float64) -> NDArray:
        return np.ascontiguousarray(np.asarray(x, dtype=dtype))

    # a limb's mass matters to the torques when a joint carries it (roots and what is
    # fixed to them stand on the world): only those are named as massless
    carried = np.zeros(L, dtype=bool)
    for i in assembly.order:
        p = c.parent[i]
        carried[i] = joint_of[i] >= 0 or (p >= 0 and carried[p])
    massless = tuple(n for n in masses.massless if carried[assembly.index[n]])
    out = Tree(
        order=arr(assembly.order, np.int64), parent=arr(c.parent, np.int64),
        attach=arr(c.attach), joint_of=joint_of, limb=arr(m.limb, np.int64),
        kind=arr(m.kind, np.int64), point=arr(m.hinge_point).reshape(-1, 3),
        axis=arr(m.hinge_dir).reshape(-1, 3), swing=arr(m.swing).reshape(-1, 4, 4),
        fold=arr(m.fold).reshape(-1, 4, 4), datum=arr(m.datum), source=arr(m.source, np.int64),
        gain=arr(m.gain), offset=arr(m.offset), free=int(m.free),
        mass=arr(masses.mass), com=arr(masses.com), inertia=arr(masses.inertia),
        names=assembly.joint_names, massless=massless,
    )
    cached[payload] = out
    return out


def _rows(x: ArrayLike, label: str, J: int, names: tuple[str, ...]) -> Array:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1:
        a = a.reshape(1, -1)
    if a.ndim != 2 or a.shape[1] != J:
        raise ModelError(f"{label} must have {J} values per sample "
                         f"({', '.join(names) or 'no joints'}), not shape {a.shape}")
    return a if a.flags.c_contiguous else np.ascontiguousarray(a)


def check_states(tree: Tree, q: ArrayLike, qd: ArrayLike | None = None,
                 qdd: ArrayLike | None = None) -> tuple[Array, Array, Array]:
    """q, q̇, q̈ as (n, J) float arrays (a (J,) one becomes one row; missing rates are
    zero); wrong shapes or non-finite numbers are refused with a sentence. (Lean: one
    call's checks cost a few numpy calls, the sums standing for the finite test.)"""
    J, names = tree.free, tree.names
    Q = _rows(q, "q", J, names)
    out = [Q]
    for label, x in (("qd", qd), ("qdd", qdd)):
        if x is None:
            out.append(np.zeros_like(Q))
            continue
        a = _rows(x, label, J, names)
        if a.shape[0] != Q.shape[0]:
            raise ModelError(f"{label} has {a.shape[0]} samples and q has {Q.shape[0]}")
        out.append(a)
    if not math.isfinite(float(out[0].sum() + out[1].sum() + out[2].sum())):
        for label, a in zip(("q", "qd", "qdd"), out, strict=True):
            if not np.all(np.isfinite(a)):
                raise ModelError(f"{label} has a non-finite number")
    return out[0], out[1], out[2]


def check_gravity_vector(gravity: ArrayLike) -> Array:
    """(3,) finite gravity, m/s²."""
    g = gravity if isinstance(gravity, np.ndarray) and gravity.dtype == np.float64 \
        else np.asarray(gravity, dtype=np.float64)
    if g.shape != (3,) or not math.isfinite(float(g[0] + g[1] + g[2])):
        g = g.reshape(-1)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ModelError("gravity must be 3 finite numbers [gx, gy, gz] in m/s²")
    return g
