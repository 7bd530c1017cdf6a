"""The broad phase of the self-collision checks, compiled by numba (docs/collision.md).

Over every pose and every geometry pair at once, in one call: each geometry is
carried to the world (``W = T_limb @ local``); a limb pair whose limbs'
bounding spheres (around all their geometries' spheres) are apart by over
``margin`` gives that gap to all its geometry pairs; each pair of the others
gets a lower bound of its distance from its own bounding spheres (``|c_a - c_b| - r_a - r_b``)
and, where that leaves it within ``margin``, from its bounding boxes: the
widest gap between the two boxes' projections on one of the separating axis
test's 15 axes (the 6 face normals and the 9 cross products of one box's
edges with the other's), divided by the axis' length. A gap along any unit
axis is at most the distance between the two sets, so the larger of the two
bounds is kept. The pairs whose bound is at most ``margin`` are the ones the
narrow phase (coal) must compute. Metres; ``p_limb = local @ p_geometry``, a
box's frame ``box`` in its geometry's coordinates, ``half`` its half edges.

Compiled on first use and cached (``NUMBA_CACHE_DIR`` or ``__pycache__``);
``nogil``: the server's collision worker does not hold the interpreter while
it runs.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from app.collision.geometry import CollisionModel

#: Cross products of two edges whose squared length is below this (nearly parallel
#: edges) are no axis.
PARALLEL = 1e-12


@njit(cache=True, nogil=True)
def _world(T, owner, local, box, center, R, t, BR, Bt, C):  # pragma: no cover - compiled
    """Each geometry's world rotation R (N, G, 3, 3) and translation t (N, G, 3), its
    bounding box's, BR and Bt, and its bounding sphere's centre C (N, G, 3)."""
    N, G = T.shape[0], owner.shape[0]
    for n in range(N):
        for g in range(G):
            A = T[n, owner[g]]
            M = local[g]
            for i in range(3):
                for j in range(3):
                    R[n, g, i, j] = A[i, 0] * M[0, j] + A[i, 1] * M[1, j] + A[i, 2] * M[2, j]
                t[n, g, i] = A[i, 0] * M[0, 3] + A[i, 1] * M[1, 3] + A[i, 2] * M[2, 3] + A[i, 3]
            B = box[g]
            for i in range(3):
                for j in range(3):
                    BR[n, g, i, j] = (R[n, g, i, 0] * B[0, j] + R[n, g, i, 1] * B[1, j]
                                      + R[n, g, i, 2] * B[2, j])
                Bt[n, g, i] = (R[n, g, i, 0] * B[0, 3] + R[n, g, i, 1] * B[1, 3]
                               + R[n, g, i, 2] * B[2, 3] + t[n, g, i])
                C[n, g, i] = (R[n, g, i, 0] * center[g, 0] + R[n, g, i, 1] * center[g, 1]
                              + R[n, g, i, 2] * center[g, 2] + t[n, g, i])


@njit(cache=True, nogil=True)
def _box_gap(BR, Bt, half, n, a, b, stop, M, A, s):  # pragma: no cover - compiled
    """The largest gap between the boxes of geometries a and b at pose n over the 15 axes
    (metres; at most 0 when they overlap), or the first one found above ``stop``: in box
    a's frame, ``M = Ra^T Rb``, ``s = Ra^T (tb - ta)``, the face axes' gaps and the edge
    axes' (a_i x b_j, of length ``sqrt(1 - M_ij^2)``, left out when the edges are nearly
    parallel); M, A = |M| and s are scratch arrays."""
    for i in range(3):
        s[i] = (BR[n, a, 0, i] * (Bt[n, b, 0] - Bt[n, a, 0])
                + BR[n, a, 1, i] * (Bt[n, b, 1] - Bt[n, a, 1])
                + BR[n, a, 2, i] * (Bt[n, b, 2] - Bt[n, a, 2]))
        for j in range(3):
            M[i, j] = (BR[n, a, 0, i] * BR[n, b, 0, j] + BR[n, a, 1, i] * BR[n, b, 1, j]
                       + BR[n, a, 2, i] * BR[n, b, 2, j])
            A[i, j] = abs(M[i, j])
    ha, hb = half[a], half[b]
    best = -np.inf
    for i in range(3):  # a's faces
        best = max(best, abs(s[i]) - ha[i] - hb[0] * A[i, 0] - hb[1] * A[i, 1]
                   - hb[2] * A[i, 2])
    for j in range(3):  # b's faces
        best = max(best, abs(s[0] * M[0, j] + s[1] * M[1, j] + s[2] * M[2, j])
                   - ha[0] * A[0, j] - ha[1] * A[1, j] - ha[2] * A[2, j] - hb[j])
    if best > stop:
        return best
    for i in range(3):  # a_i x b_j
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            norm2 = 1.0 - M[i, j] * M[i, j]
            if norm2 > PARALLEL:
                gap = (abs(s[i2] * M[i1, j] - s[i1] * M[i2, j])
                       - ha[i1] * A[i2, j] - ha[i2] * A[i1, j]
                       - hb[j1] * A[i, j2] - hb[j2] * A[i, j1])
                best = max(best, gap / np.sqrt(norm2))
                if best > stop:
                    return best
    return best


@njit(cache=True, nogil=True)
def _bounds(T, limb_center, limb_radius, pairs, starts, C, BR, Bt, radius, half, ga, gb,
            margin, boxes, stop, bound):  # pragma: no cover - compiled
    """Each pose's and pair's lower bound (N, P), written into ``bound``: a limb pair whose
    limbs' spheres are apart by over ``margin`` gives that bound to all its geometry
    pairs; the others' pairs are tested one by one (a box test stops at the first axis
    whose gap is above ``stop``)."""
    N, P = bound.shape
    K, L = pairs.shape[0], limb_center.shape[0]
    M, A, s = np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
    LC = np.empty((L, 3))
    for n in range(N):
        for j in range(L):
            for i in range(3):
                LC[j, i] = (T[n, j, i, 0] * limb_center[j, 0] + T[n, j, i, 1] * limb_center[j, 1]
                            + T[n, j, i, 2] * limb_center[j, 2] + T[n, j, i, 3])
        for k in range(K):
            la, lb = pairs[k, 0], pairs[k, 1]
            end = starts[k + 1] if k + 1 < K else P
            apart = np.sqrt((LC[la, 0] - LC[lb, 0]) ** 2 + (LC[la, 1] - LC[lb, 1]) ** 2
                            + (LC[la, 2] - LC[lb, 2]) ** 2) - limb_radius[la] - limb_radius[lb]
            if apart > margin:
                for p in range(starts[k], end):
                    bound[n, p] = apart
                continue
            for p in range(starts[k], end):
                a, b = ga[p], gb[p]
                d = np.sqrt((C[n, a, 0] - C[n, b, 0]) ** 2 + (C[n, a, 1] - C[n, b, 1]) ** 2
                            + (C[n, a, 2] - C[n, b, 2]) ** 2) - radius[a] - radius[b]
                if d <= margin and boxes:
                    d = max(d, _box_gap(BR, Bt, half, n, a, b, stop, M, A, s))
                bound[n, p] = d


def broad_phase(model: CollisionModel, transforms: NDArray[np.float64], margin: float,
                boxes: bool = True, tight: bool = True
                ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Lower bounds of the distance of every geometry pair of ``model`` at every pose (see
    the module).

    ``transforms`` (N, L, 4, 4) the limbs in the world (a strided view will do);
    ``boxes`` false: the spheres alone; ``tight`` false: a box test stops at the first
    axis that parts the pair by over ``margin`` (enough to leave it out; true: the
    widest gap, the tightest bound). Returns ``bound`` (N, P) metres, and each
    geometry's world rotation (N, G, 3, 3) and translation (N, G, 3), contiguous per
    pose and geometry (for coal).
    """
    T = np.asarray(transforms, dtype=np.float64)
    N, G, P = len(T), len(model.owner), len(model.geom_a)
    R, t = np.empty((N, G, 3, 3)), np.empty((N, G, 3))
    BR, Bt, C = np.empty((N, G, 3, 3)), np.empty((N, G, 3)), np.empty((N, G, 3))
    _world(T, model.owner, model.local, model.box, model.center, R, t, BR, Bt, C)
    bound = np.empty((N, P))
    limb_center, limb_radius = model.limb_spheres
    _bounds(T, limb_center, limb_radius, model.pairs, model.starts, C, BR, Bt, model.radius,
            model.half, model.geom_a, model.geom_b, float(margin), bool(boxes),
            np.inf if tight else float(margin), bound)
    return bound, R, t


@njit(cache=True, nogil=True)
def _survivors(bound, margin, starts, lowest):  # pragma: no cover - compiled
    """Each limb pair's lowest bound (N, K) into ``lowest``; the geometry pairs at most
    ``margin`` as (pose, limb pair, geometry pair) rows, each limb pair's lowest bound
    first."""
    N, P = bound.shape
    K = starts.shape[0]
    count = 0
    for n in range(N):
        for p in range(P):
            if bound[n, p] <= margin:
                count += 1
    out = np.empty((count, 3), dtype=np.int64)
    row = 0
    for n in range(N):
        for k in range(K):
            end = starts[k + 1] if k + 1 < K else P
            low = np.inf
            first = row
            for p in range(starts[k], end):
                b = bound[n, p]
                low = min(low, b)
                if b <= margin:  # insertion by bound among this limb pair's rows
                    at = row
                    while at > first and bound[n, out[at - 1, 2]] > b:
                        out[at, 2] = out[at - 1, 2]
                        at -= 1
                    out[at, 2] = p
                    out[row, 0] = n
                    out[row, 1] = k
                    row += 1
            lowest[n, k] = low
    return out


def survivors(bound: NDArray[np.float64], margin: float, starts: NDArray[np.int64]
              ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """The geometry pairs ``bound`` (N, P) leaves within ``margin``: (M, 3) rows of (pose,
    limb pair, geometry pair), by pose and limb pair, each limb pair's lowest bound first;
    and each limb pair's lowest bound (N, K), its geometry pairs grouped from ``starts``."""
    lowest = np.empty((len(bound), len(starts)))
    return _survivors(bound, float(margin), starts, lowest), lowest


@njit(cache=True, nogil=True)
def _relative(R, t, rows, ga, gb, Rr, tr):  # pragma: no cover - compiled
    for m in range(rows.shape[0]):
        n, p = rows[m, 0], rows[m, 2]
        a, b = ga[p], gb[p]
        for i in range(3):
            tr[m, i] = (R[n, a, 0, i] * (t[n, b, 0] - t[n, a, 0])
                        + R[n, a, 1, i] * (t[n, b, 1] - t[n, a, 1])
                        + R[n, a, 2, i] * (t[n, b, 2] - t[n, a, 2]))
            for j in range(3):
                Rr[m, i, j] = (R[n, a, 0, i] * R[n, b, 0, j] + R[n, a, 1, i] * R[n, b, 1, j]
                               + R[n, a, 2, i] * R[n, b, 2, j])


def relative(R: NDArray[np.float64], t: NDArray[np.float64], rows: NDArray[np.int64],
             geom_a: NDArray[np.int64], geom_b: NDArray[np.int64]
             ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Geometry b's place in geometry a's coordinates, ``T_a^-1 T_b``, for each row (pose,
    limb pair, geometry pair) of :func:`survivors`: rotations (M, 3, 3), translations
    (M, 3). A pair's verdict and distance are those of a at the origin and b there (one
    transform handed to coal per pair, not two)."""
    Rr, tr = np.empty((len(rows), 3, 3)), np.empty((len(rows), 3))
    _relative(R, t, rows, geom_a, geom_b, Rr, tr)
    return Rr, tr
