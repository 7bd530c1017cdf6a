"""Self-collision checks of one pose or a batch (docs/collision.md).

Broad phase first, over the whole batch at once (app.collision.broad, compiled
by numba): a lower bound of every geometry pair's distance from bounding
spheres (the limbs', then the geometries') and bounding boxes (the separating
axis test's 15 axes). Only the pairs whose bound is at most ``margin`` go to the
narrow phase, coal's GJK/EPA distance between the two convex geometries
(signed: negative is the depth by which they overlap). The closest pair of
each pose is then found exactly: pairs whose bound is below the smallest
distance found so far are computed, nearest bound first, until none is left.
The verdicts alone (``closest`` false, margin 0) ask coal's boolean collide
instead (GJK without EPA), and stop at a limb pair's first colliding pair.

A pair collides when its signed distance is at most 0 (touching counts).
Metres; poses are joint vectors in ``assembly.joint_names`` order or limb
transforms (N, L, 4, 4) from app.engine.pose.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.collision.broad import broad_phase, relative, survivors
from app.collision.compose import compose_compiled
from app.collision.geometry import CollisionModel, collision_model
from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.engine.pose import iter_pose_batch

#: Most (pose, geometry pair) entries one pass of the broad phase holds (a batch is cut).
CHUNK_PAIRS = 1_000_000


@dataclass(frozen=True, eq=False)
class Collisions:
    """The verdicts of N poses over the K limb pairs checked (``pairs``).

    ``distance`` (N, K) signed metres: exact where ``exact`` is true, else a lower
    bound above the margin (the broad phase proved the pair that far apart);
    ``colliding`` (N, K) bool; ``closest`` (N,) the index of each pose's closest
    pair (-1 when no pair is checked), its distance always exact. From a check of
    the verdicts alone (``closest`` false, margin 0): ``distance`` the broad phase's
    lower bound everywhere (``exact`` false), ``closest`` a colliding pair (the one
    of lowest bound), -1 when none collides.
    """

    pairs: tuple[tuple[str, str], ...]
    distance: NDArray[np.float64]
    exact: NDArray[np.bool_]
    colliding: NDArray[np.bool_]
    closest: NDArray[np.int64]

    def __len__(self) -> int:
        return len(self.closest)

    def colliding_pairs(self, n: int = 0) -> list[tuple[str, str]]:
        """The pairs that collide at pose ``n``, in ``pairs`` order."""
        return [self.pairs[k] for k in np.flatnonzero(self.colliding[n])]

    def colliding_limbs(self, n: int = 0) -> list[str]:
        """Every limb in a colliding pair at pose ``n`` (first appearance order)."""
        return list(dict.fromkeys(name for p in self.colliding_pairs(n) for name in p))

    def closest_pair(self, n: int = 0) -> tuple[tuple[str, str], float] | None:
        """Pose ``n``'s closest pair and its signed distance (metres), None without pairs."""
        k = int(self.closest[n])
        return None if k < 0 else (self.pairs[k], float(self.distance[n, k]))

    def summary(self, n: int = 0) -> dict:
        """Pose ``n`` as the CLI prints it: ``{"colliding", "pairs", "closest"}``."""
        best = self.closest_pair(n)
        return {"colliding": bool(self.colliding[n].any()),
                "pairs": [list(p) for p in self.colliding_pairs(n)],
                "closest": None if best is None else {"pair": list(best[0]),
                                                      "distance": best[1]}}


def check(assembly: Assembly, q: ArrayLike | None = None, *, margin: float = 0.0,
          exact: bool = False, closest: bool = True, boxes: bool = True,
          radius: float | None = None, base: Path | str | None = None) -> Collisions:
    """Check ``assembly`` at joint vectors ``q`` ((J,) or (N, J), default its own values).

    ``margin`` (metres, >= 0): pairs nearer than this get exact distances (beside the
    closest); ``exact``: every pair's distance exact (no broad phase); ``closest``
    false: the verdicts only, coal's boolean collide and no distance (the batched
    checks of IK answers, solutions, clouds and motions: several times faster);
    ``boxes`` false: the broad phase's bounding spheres alone, no boxes' test.
    """
    q = assembly.joint_values() if q is None else np.asarray(q, dtype=np.float64)
    model = collision_model(assembly, radius=radius, base=base)
    parts = [check_transforms(model, T, margin=margin, exact=exact, closest=closest,
                              boxes=boxes)  # each chunk's (n, L, 4, 4) view, not copied
             for _, T in iter_pose_batch(assembly, np.atleast_2d(q), compose=compose_compiled)]
    return parts[0] if len(parts) == 1 else _joined(parts)


def check_transforms(model: CollisionModel, transforms: ArrayLike, *, margin: float = 0.0,
                     exact: bool = False, closest: bool = True,
                     boxes: bool = True) -> Collisions:
    """Check limb transforms ``transforms`` ((L, 4, 4) or (N, L, 4, 4), world) against
    ``model`` (see :func:`check`)."""
    if not (np.isfinite(margin) and margin >= 0):
        raise ModelError(f"margin must be a number of metres of at least 0, not {margin!r}")
    T = np.asarray(transforms, dtype=np.float64)
    T = T[None] if T.ndim == 3 else T
    N, K, P = len(T), len(model.pairs), len(model.geom_a)
    if K == 0:
        empty = np.zeros((N, 0))
        return Collisions((), empty, empty.astype(bool), empty.astype(bool),
                          np.full(N, -1, dtype=np.int64))
    step = max(1, CHUNK_PAIRS // max(P, 1))
    if N > step:  # a chunk of poses at a time, so the (N, P) arrays stay bounded
        return _joined([check_transforms(model, T[i:i + step], margin=margin, exact=exact,
                                         closest=closest, boxes=boxes)
                        for i in range(0, N, step)])
    bound, R, t = broad_phase(model, T, margin, boxes and not exact, tight=closest)
    if not (closest or exact or margin > 0):
        return _verdicts(model, bound, R, t)
    need = np.ones((N, P), dtype=bool) if exact else bound <= margin
    d = np.full((N, P), np.nan)
    rows, cols = np.nonzero(need)
    with model.workspace.lock:
        narrow = _Narrow(model, R, t)
        for n, p in zip(rows.tolist(), cols.tolist(), strict=True):
            d[n, p] = narrow(n, p)
        for n in range(N) if closest else ():  # the closest pair, exactly
            _closest(narrow, n, need[n], d[n], bound[n])
    ex = np.where(need, d, np.inf)
    lb = np.where(need, np.inf, bound)
    ex_min = np.minimum.reduceat(ex, model.starts, axis=1)  # (N, K)
    lb_min = np.minimum.reduceat(lb, model.starts, axis=1)
    distance = np.minimum(ex_min, lb_min)
    colliding = ex_min <= 0.0
    nearest = np.argmin(np.where(ex_min <= lb_min, distance, np.inf), axis=1)
    if not closest:  # only a colliding pose's deepest pair is known to be its closest
        nearest = np.where(colliding.any(axis=1), nearest, -1)
    return Collisions(model.pair_names, distance, ex_min <= lb_min, colliding, nearest)


def _joined(parts: list[Collisions]) -> Collisions:
    """The checks of consecutive batches as one."""
    return Collisions(parts[0].pairs, *(np.concatenate([getattr(c, f) for c in parts])
                                        for f in ("distance", "exact", "colliding", "closest")))


def _verdicts(model: CollisionModel, bound: NDArray[np.float64], R: NDArray[np.float64],
              t: NDArray[np.float64]) -> Collisions:
    """The verdicts alone: coal's boolean collide (no depth, no distance) on the geometry
    pairs the broad phase left within 0, each limb pair's lowest bound first, and none
    more of a limb pair once one of its pairs collides at that pose; each pair as b
    placed in a's coordinates (one transform to hand over). ``distance`` is the broad
    phase's lower bound."""
    N, K = len(bound), len(model.pairs)
    rows, distance = survivors(bound, 0.0, model.starts)
    colliding = np.zeros((N, K), dtype=bool)
    Rr, tr = relative(R, t, rows, model.geom_a, model.geom_b)
    work, solvers = model.workspace, model.colliders
    origin, there = coal.Transform3s(), coal.Transform3s()
    request, result = work.verdict_request, work.verdict
    keys = (rows[:, 0] * K + rows[:, 1]).tolist()  # pose n, limb pair k: n K + k
    hits: list[int] = []
    with work.lock:  # one loop, no call but coal's (the per-call cost is Python's)
        for key, p, Rm, tm in zip(keys, rows[:, 2].tolist(), list(Rr), list(tr), strict=True):
            if hits and hits[-1] == key:
                continue
            there.setRotation(Rm)
            there.setTranslation(tm)
            result.clear()
            if solvers[p](origin, there, request, result):
                hits.append(key)
    colliding.flat[hits] = True
    nearest = np.where(colliding.any(axis=1),
                       np.argmin(np.where(colliding, distance, np.inf), axis=1), -1)
    return Collisions(model.pair_names, distance, np.zeros((N, K), dtype=bool), colliding,
                      nearest)


def _closest(narrow: _Narrow, n: int, done: NDArray[np.bool_], d: NDArray[np.float64],
             bound: NDArray[np.float64]) -> None:
    """Compute pose ``n``'s pairs (in place in ``d``, marked in ``done``) whose bound is
    below the smallest distance known, nearest bound first, until none is left."""
    best = float(d[done].min()) if done.any() else np.inf
    left = np.flatnonzero(~done & (bound < best))
    for b, p in sorted(zip(bound[left].tolist(), left.tolist(), strict=True)):
        if b >= best:
            break
        d[p] = narrow(n, p)
        done[p] = True
        best = min(best, d[p])


class _Narrow:
    """coal's signed distance of geometry pair ``p`` at pose ``n``, transforms set lazily."""

    def __init__(self, model: CollisionModel, R: NDArray[np.float64],
                 t: NDArray[np.float64]) -> None:
        self.model = model
        self.R, self.t = R, t  # (N, G, 3, 3), (N, G, 3): each [n, g] contiguous
        work = model.workspace
        self.tf, self.request, self.result = work.transforms, work.request, work.result
        self.at = [-1] * len(model.geometries)
        self.solvers = model.solvers
        self.ga, self.gb = model.geom_lists

    def _place(self, n: int, g: int) -> coal.Transform3s:
        if self.at[g] != n:
            self.tf[g].setRotation(self.R[n, g])
            self.tf[g].setTranslation(self.t[n, g])
            self.at[g] = n
        return self.tf[g]

    def __call__(self, n: int, p: int) -> float:
        a, b = self.ga[p], self.gb[p]
        solver = self.solvers.get(p)
        if solver is None:
            g = self.model.geometries
            solver = self.solvers[p] = coal.ComputeDistance(g[a], g[b])
        self.result.clear()
        return float(solver(self._place(n, a), self._place(n, b), self.request, self.result))
