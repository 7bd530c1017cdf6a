"""The book's own posing procedure (9.5), kept as a reference.

Assemble every part at its datum, then take each hinge in turn (parents
first) and apply its rotation about the hinge line, in world coordinates, to
the part that owns the hinge and to every part attached to it. It gives the
same poses as :mod:`app.engine.pose` but costs O(limbs x subtree); the tests check
the two agree, and ``bench/pose.py`` measures the difference.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.model import Assembly
from app.engine.pose import compiled
from app.engine.transforms import Array, rotation_about_line, translation


def subtrees(assembly: Assembly) -> list[NDArray[np.int64]]:
    """For each limb, itself and all its descendants (limb positions)."""
    children: list[list[int]] = [[] for _ in assembly.limbs]
    for i, p in enumerate(assembly.parent_index.tolist()):
        if p >= 0:
            children[p].append(i)
    out: list[NDArray[np.int64]] = []
    for i in range(len(assembly.limbs)):
        stack, seen = [i], []
        while stack:
            k = stack.pop()
            seen.append(k)
            stack.extend(children[k])
        out.append(np.array(seen, dtype=np.int64))
    return out


def book_limb_transforms(
    assembly: Assembly,
    q: ArrayLike | None = None,
    subtree: list[NDArray[np.int64]] | None = None,
) -> Array:
    """World transforms (L, 4, 4) by the book's hinge-by-hinge procedure."""
    c = compiled(assembly)
    q = assembly.joint_values() if q is None else np.asarray(q, dtype=np.float64)
    subtree = subtrees(assembly) if subtree is None else subtree
    T = c.attach.copy()
    for i in assembly.order.tolist():  # assemble at the datum, parents first
        if c.parent[i] >= 0:
            T[i] = T[c.parent[i]] @ c.attach[i]
    m = c.moving  # the free joints, then the mimics (each follows a free one)
    joint_of = {int(limb): k for k, limb in enumerate(m.limb)}
    values = m.values(q)
    for i in assembly.order.tolist():
        k = joint_of.get(i)
        if k is None:
            continue
        Tp = T[c.parent[i]]
        p0 = Tp[:3, :3] @ m.hinge_point[k] + Tp[:3, 3]
        axis = Tp[:3, :3] @ m.hinge_dir[k]
        d = values[k] - m.datum[k]
        G = rotation_about_line(p0, axis, d) if m.kind[k] == 0 else translation(d * axis)
        T[subtree[i]] = G @ T[subtree[i]]  # the owner and everything attached to it
    return T
