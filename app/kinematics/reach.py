"""Reachability and capability maps over a voxel grid (docs/conventions.md, "Reach maps").

A map asks, for the centre of every voxel of a grid around the robot, whether
the tool can be put there, and how well:

- **position only**: the tool's point can be placed at the centre (index 1 or 0);
- **orientations**: the reachability index, the fraction of R tool
  orientations (:func:`sphere_orientations`: approach axes spread evenly on
  the sphere, each with its own turn about the approach axis, as Zacharias'
  capability maps) that the tool can take with its point at the centre;

plus the best manipulability found among the answers (Yoshikawa, of the
position rows of the Jacobian when position only, of all six otherwise; 0
where nothing was reached). A voxel is reachable when its centre is.

Every answer comes from the project's batch IK (:func:`app.kinematics.ik.solve_ik_batch`)
and is checked again here by forward kinematics: a voxel is never claimed
unless the tool, posed at the answer, is within ``TOL.ik_position`` metres and
``TOL.ik_orientation`` radians of the target.

Voxels whose centre lies outside the reach sphere (:func:`reach_sphere`, a
bound no configuration exceeds) are skipped without solving. Within a block
of voxels (:func:`map_voxels`) the solving runs in three waves, coarse to
fine (voxels whose grid coordinates are all multiples of 4, then of 2, then
the rest): a problem of a later wave starts from the answer of its nearest
solved neighbour for the same orientation (with few random restarts), one
without such a neighbour from the robot's home with more. The waves depend
only on the block's voxels and its seed, so a block gives the same answer
wherever it is computed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.engine.rotations import rotation_vector
from app.engine.tolerances import TOL
from app.engine.transforms import Array
from app.kinematics.chain import Chain, assembly_to_chain, forward
from app.kinematics.ik import solve_ik_batch
from app.kinematics.jacobian import Kinematics, dexterity_of, parse_tool

#: Random restarts for a problem with no solved neighbour, and for one seeded
#: from a neighbour's answer (bench/reach.py measures what they cost and find).
RESTARTS, SEEDED_RESTARTS = 8, 2
#: A problem left unreached beside reached neighbours is tried again from up to
#: this many of their answers, in up to EDGE_PASSES passes (each from what the last found).
EDGE_SEEDS, EDGE_PASSES = 3, 4
#: A neighbour seeds a problem when its centre is at most this many voxels away.
SEED_REACH = 4.5
#: Neighbours looked at per voxel for a seed.
NEIGHBOURS = 8
#: At most this many voxels in one grid.
MAX_VOXELS = 20_000_000
#: The waves: grid coordinates all multiples of 4, then of 2, then the rest.
_STRIDES = (4, 2, 1)


@dataclass(frozen=True)
class Grid:
    """A box of cubic voxels: ``origin`` (3,) the centre of voxel (0, 0, 0)
    (metres, world), ``voxel`` the edge (m), ``shape`` voxels along x, y, z.
    Voxel (i, j, k) is centred at ``origin + voxel · (i, j, k)``."""

    origin: Array
    voxel: float
    shape: tuple[int, int, int]

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    def coordinates(self) -> NDArray[np.int64]:
        """(size, 3) grid coordinates of every voxel, C order (z fastest)."""
        return np.indices(self.shape).reshape(3, -1).T.astype(np.int64)

    def centres(self, coords: ArrayLike | None = None) -> Array:
        """World centres (n, 3) of the voxels at ``coords`` (default: all)."""
        c = self.coordinates() if coords is None else np.asarray(coords)
        return self.origin + self.voxel * c


@dataclass(frozen=True)
class Sphere:
    """centre (3,) world (m) and radius (m): no tool point is farther from centre."""

    centre: Array
    radius: float


@dataclass(frozen=True, eq=False)
class VoxelMap:
    """index (n,) in [0, 1]; manipulability (n,), the best found (0 where none
    was reached); q (n, J) the answer with that manipulability (NaN where none)."""

    index: Array
    manipulability: Array
    q: Array


def tool_chain(kin: Kinematics) -> Chain:
    """The one tool's path as a chain (a chain's own, or the assembly's limb path)."""
    if len(kin.tools) != 1:
        raise ModelError(f"a reach map is of one tool, not {len(kin.tools)}")
    if isinstance(kin.model, Chain):
        return kin.model
    assert isinstance(kin.model, Assembly)  # Kinematics holds a chain or an assembly
    limb, point = parse_tool(kin.tools[0]).resolve(kin.model)
    return assembly_to_chain(kin.model, kin.model.limbs[limb].name, point)


def reach_sphere(kin: Kinematics) -> Sphere:
    """A sphere the tool point never leaves: centred on the first joint's
    origin (fixed in the world), of radius the sum of the distances between
    consecutive joint origins and the tool point (each is constant, for the
    two are fixed in one link), plus each prismatic joint's largest travel.

    A tool that no joint moves, or a prismatic joint without limits, has no
    such bound: a ModelError says so."""
    chain = tool_chain(kin)
    if chain.dof == 0:
        raise ModelError("the tool is on no movable joint: it reaches only one point")
    lim = chain.limits[chain.prismatic]
    if not np.all(np.isfinite(lim)):
        raise ModelError("a prismatic joint without limits has no reach bound; give --bounds")
    T, _, points = forward(chain, np.zeros(chain.dof), with_axes=True, check=False)
    path = np.vstack([points, T[:3, 3]])
    radius = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    radius += float(np.abs(lim).max(axis=1).sum()) if len(lim) else 0.0
    return Sphere(points[0].copy(), radius)


def make_grid(voxel: float, lower: ArrayLike, upper: ArrayLike) -> Grid:
    """The voxels of edge ``voxel`` (m) whose centres cover the box lower..upper:
    voxel centres on multiples of ``voxel`` (so that maps of one size line up),
    from the first at or above ``lower`` to the last at or below ``upper``."""
    if not isinstance(voxel, int | float) or isinstance(voxel, bool) or not np.isfinite(voxel):
        raise ModelError(f"the voxel size must be a number of metres, not {voxel!r}")
    if voxel <= 0:
        raise ModelError(f"the voxel size must be above 0 m, not {voxel}")
    lo, hi = np.asarray(lower, dtype=np.float64), np.asarray(upper, dtype=np.float64)
    if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite(lo) & np.isfinite(hi)):
        raise ModelError("bounds must be six finite numbers X0,Y0,Z0,X1,Y1,Z1 (metres)")
    if np.any(lo >= hi):
        raise ModelError("bounds must have each lower corner coordinate below the upper one")
    first = np.ceil(lo / voxel - 1e-9)
    last = np.floor(hi / voxel + 1e-9)
    counts = np.maximum(last - first + 1, 0)
    if np.any(counts < 1):
        raise ModelError(f"the bounds hold no voxel centre at {voxel} m spacing")
    if float(np.prod(counts)) > MAX_VOXELS:
        raise ModelError(
            f"{int(np.prod(counts)):,} voxels of {voxel} m is over the {MAX_VOXELS:,} limit; "
            "use a larger voxel or smaller bounds"
        )
    shape = (int(counts[0]), int(counts[1]), int(counts[2]))
    return Grid(first * voxel, float(voxel), shape)


def grid_around(kin: Kinematics, voxel: float) -> Grid:
    """The grid over the box around the reach sphere."""
    s = reach_sphere(kin)
    return make_grid(voxel, s.centre - s.radius, s.centre + s.radius)


def within_reach(grid: Grid, sphere: Sphere) -> NDArray[np.int64]:
    """Grid coordinates (n, 3) of the voxels whose centre lies in the sphere, C order."""
    coords = grid.coordinates()
    inside = np.linalg.norm(grid.centres(coords) - sphere.centre, axis=1) <= sphere.radius
    return coords[inside]


def sphere_orientations(n: int) -> Array:
    """n tool orientations (n, 3, 3), rotations from the tool frame to the world.

    Approach axes (the tool's z) point from n points of a Fibonacci sphere
    (evenly spread) towards its centre; orientation i is turned about its
    approach axis by ``2 pi · frac(i · sqrt 2)``, so that the turns spread
    too. Deterministic: the same n gives the same set."""
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 10_000:
        raise ModelError(f"the number of orientations must be a whole number 1 to 10000, not {n!r}")
    i = np.arange(n) + 0.5
    zc = 1 - 2 * i / n
    azimuth = np.pi * (1 + np.sqrt(5)) * i
    r = np.sqrt(np.clip(1 - zc**2, 0, None))
    z = -np.stack([r * np.cos(azimuth), r * np.sin(azimuth), zc], axis=-1)
    helper = np.where(np.abs(z[:, [0]]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    x0 = np.cross(helper, z)
    x0 /= np.linalg.norm(x0, axis=1, keepdims=True)
    y0 = np.cross(z, x0)
    turn = 2 * np.pi * ((np.arange(n) * np.sqrt(2)) % 1.0)
    c, s = np.cos(turn)[:, None], np.sin(turn)[:, None]
    x, y = c * x0 + s * y0, -s * x0 + c * y0
    return np.stack([x, y, z], axis=-1)


def _targets(centres: Array, orientations: Array | None) -> Array:
    """(W·R, 4, 4) poses (voxel-major), or (W, 3) positions when position only."""
    if orientations is None:
        return centres
    W, R = len(centres), len(orientations)
    T = np.zeros((W, R, 4, 4))
    T[..., :3, :3] = orientations[None]
    T[..., :3, 3] = centres[:, None]
    T[..., 3, 3] = 1.0
    return T.reshape(W * R, 4, 4)


def checked(kin: Kinematics, targets: Array, q: Array) -> tuple[NDArray[np.bool_], Array]:
    """Forward kinematics' verdict on answers q (n, J) for targets (n, 3) or
    (n, 4, 4): reached (n,), and the manipulability at q (n,) (position rows
    only for position targets)."""
    if not len(q):
        return np.zeros(0, dtype=bool), np.zeros(0)
    T, jac = kin.forward_jacobian(q, check=False)
    T, jac = T[:, 0], jac[:, 0]
    if targets.ndim == 2:
        ok = np.linalg.norm(T[:, :3, 3] - targets, axis=1) <= TOL.ik_position
        return ok, dexterity_of(jac[:, :3]).manipulability
    pos = np.linalg.norm(T[:, :3, 3] - targets[:, :3, 3], axis=1)
    rel = targets[:, :3, :3] @ np.swapaxes(T[:, :3, :3], 1, 2)
    ori = np.linalg.norm(rotation_vector(rel), axis=1)
    ok = (pos <= TOL.ik_position) & (ori <= TOL.ik_orientation)
    return ok, dexterity_of(jac).manipulability


def _tree(points: NDArray[np.int64]) -> Any:
    """A scipy k-d tree of grid coordinates (imported here: the server starts without it)."""
    from scipy.spatial import cKDTree

    return cKDTree(points)


def _wave_seed(seed: int, wave: int, part: int) -> int:
    return int(np.random.SeedSequence([seed, wave, part]).generate_state(1, np.uint64)[0] >> 1)


def _retry_edges(
    kin: Kinematics,
    coords: NDArray[np.int64],
    centres: Array,
    orientations: Array | None,
    reached: NDArray[np.bool_],
    manip: Array,
    answers: Array,
) -> None:
    """The edge of what was reached, again: every problem not reached that
    has reached neighbours (the 26 around its voxel) starts from up to
    ``EDGE_SEEDS`` of their answers (no random restarts), and again from the
    answers this finds, up to ``EDGE_PASSES`` times. Updates the arrays in place."""
    fresh = reached.copy()
    for _ in range(EDGE_PASSES):
        fresh = _edge_pass(kin, coords, centres, orientations, reached, fresh, manip, answers)
        if not fresh.any():
            return


def _edge_pass(
    kin: Kinematics,
    coords: NDArray[np.int64],
    centres: Array,
    orientations: Array | None,
    reached: NDArray[np.bool_],
    fresh: NDArray[np.bool_],
    manip: Array,
    answers: Array,
) -> NDArray[np.bool_]:
    """One pass of :func:`_retry_edges`, seeded from the ``fresh`` answers:
    what it newly reached (n, R)."""
    n, R = reached.shape
    miss = ~reached
    new = np.zeros_like(reached)
    rows = np.flatnonzero(miss.any(axis=1))
    if not rows.size or not fresh.any():
        return new
    k = min(27, n)
    dist, near = _tree(coords).query(coords[rows], k=k, distance_upper_bound=1.8)
    dist, near = dist.reshape(len(rows), k), near.reshape(len(rows), k)
    valid = np.isfinite(dist)
    nb = np.where(valid, near, 0)
    good = fresh[nb] & valid[..., None] & miss[rows][:, None, :]  # (W, k, R)
    rank = np.cumsum(good, axis=1) - 1
    problems, seeds = [], []
    for t in range(EDGE_SEEDS):
        sel = good & (rank == t)
        has = np.argwhere(sel.any(axis=1))  # (m, 2): (row position, orientation)
        pick = nb[has[:, 0], np.argmax(sel, axis=1)[has[:, 0], has[:, 1]]]
        problems.append(np.column_stack([rows[has[:, 0]], has[:, 1]]))
        seeds.append(answers[pick, has[:, 1]])
    todo = np.vstack(problems)
    if not len(todo):
        return new
    start = np.vstack(seeds)
    if orientations is None:
        targets = centres[todo[:, 0]]
    else:
        targets = np.zeros((len(todo), 4, 4))
        targets[:, :3, :3] = orientations[todo[:, 1]]
        targets[:, :3, 3] = centres[todo[:, 0]]
        targets[:, 3, 3] = 1.0
    result = solve_ik_batch(kin, targets, seeds=start, restarts=0)
    ok, m = checked(kin, targets, result.q)
    ok &= result.success
    hit = np.flatnonzero(ok)
    _, first = np.unique(todo[hit, 0] * R + todo[hit, 1], return_index=True)  # first seed
    v, r = todo[hit[first], 0], todo[hit[first], 1]
    reached[v, r], manip[v, r], answers[v, r] = True, m[hit[first]], result.q[hit[first]]
    new[v, r] = True
    return new


def map_voxels(
    kin: Kinematics,
    grid: Grid,
    coords: ArrayLike,
    orientations: Array | None = None,
    *,
    restarts: int = RESTARTS,
    seeded_restarts: int = SEEDED_RESTARTS,
    seed: int = 0,
) -> VoxelMap:
    """The map of the voxels at grid coordinates ``coords`` (n, 3): position
    only when ``orientations`` is None, else the index over orientations
    (R, 3, 3). ``seed`` fixes the random restarts: the same arguments give
    the same map, byte for byte."""
    coords = np.asarray(coords, dtype=np.int64).reshape(-1, 3)
    n, R, J = len(coords), 1 if orientations is None else len(orientations), kin.dof
    centres = grid.centres(coords)
    reached = np.zeros((n, R), dtype=bool)
    manip = np.zeros((n, R))
    answers = np.full((n, R, J), np.nan)
    level = np.full(n, len(_STRIDES) - 1)
    for w in range(len(_STRIDES) - 2, -1, -1):
        level[np.all(coords % _STRIDES[w] == 0, axis=1)] = w
    done = np.zeros(0, dtype=np.int64)
    for w in range(len(_STRIDES)):
        rows = np.flatnonzero(level == w)
        if not rows.size:
            continue
        targets = _targets(centres[rows], orientations)
        seeds = np.full((len(rows), R, J), np.nan)
        alone = np.ones((len(rows), R), dtype=bool)  # no solved neighbour at all
        if done.size:
            tree = _tree(coords[done])
            k = min(NEIGHBOURS, done.size)
            dist, near = tree.query(coords[rows], k=k, distance_upper_bound=SEED_REACH)
            dist, near = dist.reshape(len(rows), k), near.reshape(len(rows), k)
            valid = np.isfinite(dist)
            nb = done[np.where(valid, near, 0)]  # (W, k) voxel rows of the neighbours
            good = reached[nb] & valid[..., None]  # (W, k, R), nearest first
            first = np.argmax(good, axis=1)  # (W, R)
            has = good.any(axis=1)
            pick = np.take_along_axis(nb, first, axis=1)  # (W, R)
            seeds[has] = answers[pick[has], np.nonzero(has)[1]]
            alone[valid.any(axis=1)] = False
        flat = seeds.reshape(len(rows) * R, J)
        q = np.empty_like(flat)
        success = np.zeros(len(flat), dtype=bool)
        has_seed = ~np.isnan(flat[:, 0])
        lonely = alone.reshape(-1)
        parts = (  # seeded; beside neighbours none of which reached; with no solved neighbour
            (has_seed, seeded_restarts), (~has_seed & ~lonely, seeded_restarts), (lonely, restarts)
        )
        for part, (sel, tries) in enumerate(parts):
            idx = np.flatnonzero(sel)
            if not idx.size:
                continue
            result = solve_ik_batch(
                kin, targets[idx], seeds=flat[idx] if part == 0 else None,
                restarts=tries, rng=_wave_seed(seed, w, part),
            )
            q[idx], success[idx] = result.q, result.success
        ok, m = checked(kin, targets, q)
        ok &= success
        reached[rows] = ok.reshape(-1, R)
        manip[rows] = np.where(ok, m, 0.0).reshape(-1, R)
        answers[rows] = np.where(ok[:, None], q, np.nan).reshape(-1, R, J)
        done = np.concatenate([done, rows])
    _retry_edges(kin, coords, centres, orientations, reached, manip, answers)
    best = np.argmax(np.where(reached, manip, -1.0), axis=1)
    q_best = answers[np.arange(n), best]
    return VoxelMap(reached.mean(axis=1), manip[np.arange(n), best], q_best)
