"""World transforms composed by numba, for the batched collision checks.

The compiled twin of app.engine.pose ``compose_tree`` (``T_i = T_parent(i) · local_i``,
limbs in an order that puts every parent before its children): one pass over the
poses and limbs with 4x4 products written out, instead of one numpy call per tree
level on stacks of small matrices, whose fixed cost was about half of a batched
verdict's time (docs/collision.md, "Speed"). The products are the same; their sums
may round in another order (1e-16 relative).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from app.engine.pose import Compiled


@njit(cache=True, nogil=True)
def _compose(M, order, parent):  # pragma: no cover - compiled
    """M (L, n, 4, 4) local transforms, composed in place in ``order``."""
    n = M.shape[1]
    out = np.empty((3, 4))
    for i in order:
        p = parent[i]
        for k in range(n):
            for r in range(3):  # the last row stays (0, 0, 0, 1)
                for c in range(4):
                    s = M[p, k, r, 3] if c == 3 else 0.0
                    for t in range(3):
                        s += M[p, k, r, t] * M[i, k, t, c]
                    out[r, c] = s
            for r in range(3):  # (written once every row of the product is made)
                for c in range(4):
                    M[i, k, r, c] = out[r, c]


def compose_compiled(local: NDArray[np.float64], c: Compiled) -> NDArray[np.float64]:
    """``compose_tree(local, c)``, compiled: composes ``local`` (L, n, 4, 4), a fresh
    array of the caller's, in place and returns it (app.engine.pose ``Compose``)."""
    order = np.concatenate(c.levels) if c.levels else np.zeros(0, dtype=np.int64)
    _compose(local, order.astype(np.int64), c.parent.astype(np.int64))
    return local
