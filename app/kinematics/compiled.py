"""Compiled forward kinematics, Jacobians, damped least squares and null-space aims.

The same maths as app.kinematics.jacobian and app.kinematics.ik (the numpy
reference), compiled by numba (``@njit(cache=True)``) so that one solve does
not pay numpy's per-call overhead, and batches run in parallel (``prange``).

A :class:`Program` is a :class:`~app.kinematics.jacobian.Kinematics` packed
into flat arrays: per tool k its chain ``F0 · V1(q[c1] + o1) · F1 · ... ·
Vn(q[cn] + on) · Fn`` (a chain's own, or an assembly tool's path written as a
chain, app.kinematics.chain.assembly_to_chain), each move a turn about or a
slide along one coordinate axis, reading joint column c of q. The stacked
error and Jacobian rows are those of app.kinematics.ik: per tool
``[p_target − p; rotation vector of R_target · Rᵀ]`` (m, rad, world frame),
or the first three alone for a position-only target; Jacobian rows ``vx vy vz
wx wy wz``, revolute column ``[c × (p_tool − p); c]``, prismatic ``[c; 0]``.

Numba compiles on first call and keeps the machine code in its cache
(``__pycache__`` beside this file, or ``NUMBA_CACHE_DIR``; when neither is
writable, a folder under the system's temporary directory). :func:`warm`
compiles (or loads) every kernel ahead of use; the server calls it at start.
No linear algebra from LAPACK is used inside the kernels (small Cholesky
factorisations written out), so numba needs nothing beyond numpy here.
"""

from __future__ import annotations

import math
import os
import tempfile
import threading
import time
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.transforms import Array


def _cache_dir() -> None:
    """Point numba's cache somewhere writable before it is imported."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    here = Path(__file__).parent / "__pycache__"
    try:
        here.mkdir(exist_ok=True)
        probe = here / f".numba-probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError:
        os.environ["NUMBA_CACHE_DIR"] = str(Path(tempfile.gettempdir()) / "robot-builder-numba")


_cache_dir()

import numba  # noqa: E402
from numba import njit, prange  # noqa: E402

# numba.config sets its options at run time (from the environment), undeclared for mypy:
if os.environ.get("NUMBA_CACHE_DIR") and not numba.config.CACHE_DIR:  # type: ignore[attr-defined]
    numba.config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]  # type: ignore[attr-defined]

#: Success tolerance fraction a run stops at (as app.kinematics.ik._AIM_BELOW).
_BELOW = 1e-2
#: Batches below this size are solved on the calling thread (no thread start-up).
PARALLEL_FROM = 8
#: Null-space aims: steps at most, the longest step (rad or m), and the size of
#: the aim's gradient projected on the task's null space, relative to the
#: gradient (or 1), below which the aim is at a local optimum.
AIM_STEPS, AIM_REACH, AIM_FLAT = 400, 0.2, 1e-6
#: A joint this near a limit (rad or m) counts as at it: an aim step that would
#: push it out holds it there.
AT_LIMIT = 1e-8
#: Task restoration after an aim step: Gauss-Newton iterations allowed.
_RESTORE = 12
#: Weight of joints the aim does not name, relative to the largest weight:
#: they move freely, the aim's own joints by its Newton step.
_FREE_WEIGHT = 1e-6


@dataclass(frozen=True, eq=False)
class Program:
    """A Kinematics as arrays the kernels read.

    ts : (K + 1,) tool k's moves are ts[k] .. ts[k + 1] − 1; base : (K, 4, 4)
    each tool's F0; after : (S, 4, 4) the constant after each move; col,
    axis : (S,) the joint column and coordinate axis of each move; slide :
    (S,) a slide (else a turn); offset : (S,) added to q; bounds : (7, J)
    lower, upper, wrap (no limits, revolute: wrapped into [-pi, pi)), turn
    (limits a full turn apart: turned by 2 pi back inside), turn base, and the
    low and high of random starts (as app.kinematics.ik.random_q).
    """

    ts: NDArray[np.int64]
    base: Array
    after: Array
    col: NDArray[np.int64]
    axis: NDArray[np.int64]
    slide: NDArray[np.bool_]
    offset: Array
    bounds: Array
    dof: int

    @property
    def tools(self) -> int:
        return len(self.ts) - 1

    @property
    def arrays(self) -> tuple[np.ndarray, ...]:
        return (self.ts, self.base, self.after, self.col, self.axis, self.slide, self.offset)


_PROGRAMS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def program(kin) -> Program | None:
    """The :class:`Program` of a Kinematics (built once, kept with it), or None
    when a tool has no chain (an assembly posed whole by app.engine.pose)."""
    found = _PROGRAMS.get(kin, False)
    if found is not False:
        return found
    from app.kinematics.chain import Chain

    paths = ((kin.model, None),) if isinstance(kin.model, Chain) else kin._paths
    prog = None
    if paths:
        ts: list[int] = [0]
        base: list[Array] = []
        after: list[Array] = []
        col: list[int] = []
        axis: list[int] = []
        slide: list[bool] = []
        offset: list[float] = []
        for chain, cols in paths:
            base.append(chain.constants[0])
            after.extend(chain.constants[1:])
            col.extend(range(chain.dof) if cols is None else cols)
            axis.extend(chain.axis)
            slide.extend(chain.prismatic)
            offset.extend(chain.offset)
            ts.append(len(col))
        from app.kinematics.ik import _FREE_SPAN, _bounds

        b = _bounds(kin)
        J = kin.dof
        reach = np.where(kin.prismatic, _FREE_SPAN[True], _FREE_SPAN[False])
        lo, hi = kin.limits[:, 0], kin.limits[:, 1]
        low = np.where(np.isfinite(lo), lo, np.where(np.isfinite(hi), hi - 2 * reach, -reach))
        high = np.where(np.isfinite(hi), hi, low + 2 * reach)
        bounds = np.array(
            [
                b.lower,
                b.upper,
                np.zeros(J) if b.wrap is None else b.wrap.astype(np.float64),
                np.zeros(J) if b.turn is None else b.turn.astype(np.float64),
                b.base,
                low,
                high,
            ]
        )
        prog = Program(
            np.array(ts, dtype=np.int64),
            np.ascontiguousarray(base, dtype=np.float64).reshape(-1, 4, 4),
            np.ascontiguousarray(after, dtype=np.float64).reshape(-1, 4, 4),
            np.array(col, dtype=np.int64),
            np.array(axis, dtype=np.int64),
            np.array(slide, dtype=np.bool_),
            np.array(offset, dtype=np.float64),
            np.ascontiguousarray(bounds, dtype=np.float64),
            J,
        )
    _PROGRAMS[kin] = prog
    return prog


# -- kernels: forward kinematics and the Jacobian ------------------------------------------
@njit(cache=True)
def _forward(q, prog, M, ax, pt):
    """Tool frames M (K, 3, 4) (top rows of each T) at q (J,); ax, pt (S, 3)
    receive each move's world axis and the origin of the frame before it."""
    ts, base, after, col, axis, slide, offset = prog
    for k in range(len(ts) - 1):
        for r in range(3):
            for c in range(4):
                M[k, r, c] = base[k, r, c]
        for s in range(ts[k], ts[k + 1]):
            a = axis[s]
            i1 = (a + 1) % 3
            i2 = (a + 2) % 3
            for r in range(3):
                ax[s, r] = M[k, r, a]
                pt[s, r] = M[k, r, 3]
            v = q[col[s]] + offset[s]
            if slide[s]:
                for r in range(3):
                    M[k, r, 3] += v * M[k, r, a]
            else:
                cs = math.cos(v)
                sn = math.sin(v)
                for r in range(3):
                    x = M[k, r, i1]
                    y = M[k, r, i2]
                    M[k, r, i1] = cs * x + sn * y
                    M[k, r, i2] = cs * y - sn * x
            F = after[s]
            for r in range(3):
                m0, m1, m2, m3 = M[k, r, 0], M[k, r, 1], M[k, r, 2], M[k, r, 3]
                for c in range(4):
                    M[k, r, c] = m0 * F[0, c] + m1 * F[1, c] + m2 * F[2, c]
                M[k, r, 3] += m3


@njit(cache=True)
def _jacobian(prog, M, ax, pt, rows, jac):
    """The stacked Jacobian jac (K·rows, J) from a pass of :func:`_forward`
    (rows 6: full, 3: position only)."""
    ts, col, slide = prog[0], prog[3], prog[5]
    jac[:] = 0.0
    for k in range(len(ts) - 1):
        px, py, pz = M[k, 0, 3], M[k, 1, 3], M[k, 2, 3]
        r0 = rows * k
        for s in range(ts[k], ts[k + 1]):
            c = col[s]
            cx, cy, cz = ax[s, 0], ax[s, 1], ax[s, 2]
            if slide[s]:
                jac[r0, c] += cx
                jac[r0 + 1, c] += cy
                jac[r0 + 2, c] += cz
            else:
                rx, ry, rz = px - pt[s, 0], py - pt[s, 1], pz - pt[s, 2]
                jac[r0, c] += cy * rz - cz * ry
                jac[r0 + 1, c] += cz * rx - cx * rz
                jac[r0 + 2, c] += cx * ry - cy * rx
                if rows == 6:
                    jac[r0 + 3, c] += cx
                    jac[r0 + 4, c] += cy
                    jac[r0 + 5, c] += cz


@njit(cache=True)
def _store(M, T):
    """The K tool frames M (K, 3, 4) as homogeneous transforms into T (K, 4, 4)."""
    for k in range(M.shape[0]):
        for r in range(3):
            for c in range(4):
                T[k, r, c] = M[k, r, c]
        T[k, 3, 0] = 0.0
        T[k, 3, 1] = 0.0
        T[k, 3, 2] = 0.0
        T[k, 3, 3] = 1.0


@njit(cache=True)
def _fk_jac_batch(Q, prog, T, jac):
    """Forward kinematics T (N, K, 4, 4) and Jacobians jac (N, K·6, J) at Q (N, J)."""
    S = len(prog[3])
    K = len(prog[0]) - 1
    M = np.empty((K, 3, 4))
    ax = np.empty((S, 3))
    pt = np.empty((S, 3))
    for n in range(len(Q)):
        _forward(Q[n], prog, M, ax, pt)
        _jacobian(prog, M, ax, pt, 6, jac[n])
        _store(M, T[n])


@njit(cache=True)
def _fk_batch(Q, prog, T):
    """Forward kinematics alone: T (N, K, 4, 4) at Q (N, J)."""
    S = len(prog[3])
    K = len(prog[0]) - 1
    M = np.empty((K, 3, 4))
    ax = np.empty((S, 3))
    pt = np.empty((S, 3))
    for n in range(len(Q)):
        _forward(Q[n], prog, M, ax, pt)
        _store(M, T[n])


@njit(cache=True)
def _first_bad_pose(T, tol):
    """The first of T (N, 4, 4) that is not a rigid transform (bottom row not
    [0, 0, 0, 1], rotation block not orthonormal within tol or a reflection), or -1."""
    for n in range(len(T)):
        bad = abs(T[n, 3, 0]) > tol or abs(T[n, 3, 1]) > tol or abs(T[n, 3, 2]) > tol
        bad = bad or abs(T[n, 3, 3] - 1.0) > tol
        for i in range(3):
            for j in range(3):
                d = T[n, 0, i] * T[n, 0, j] + T[n, 1, i] * T[n, 1, j] + T[n, 2, i] * T[n, 2, j]
                if abs(d - (1.0 if i == j else 0.0)) > tol:
                    bad = True
        det = (T[n, 0, 0] * (T[n, 1, 1] * T[n, 2, 2] - T[n, 1, 2] * T[n, 2, 1])
               - T[n, 0, 1] * (T[n, 1, 0] * T[n, 2, 2] - T[n, 1, 2] * T[n, 2, 0])
               + T[n, 0, 2] * (T[n, 1, 0] * T[n, 2, 1] - T[n, 1, 1] * T[n, 2, 0]))
        if bad or det < 0:
            return n
    return -1


def first_bad_pose(T: Array, tol: float) -> int:
    """Index of the first of the poses T (N, 4, 4) that is not rigid, or -1
    (as app.engine.transforms.check_transform judges one)."""
    return int(_first_bad_pose(np.ascontiguousarray(T, dtype=np.float64), float(tol)))


# -- kernels: errors ---------------------------------------------------------------------
@njit(cache=True)
def _rotvec(R, out):
    """The rotation vector (axis times angle, [0, pi]) of R (3, 3) into out (3,),
    as app.engine.rotations.rotation_vector (the symmetric part beyond 120 degrees)."""
    vx = 0.5 * (R[2, 1] - R[1, 2])
    vy = 0.5 * (R[0, 2] - R[2, 0])
    vz = 0.5 * (R[1, 0] - R[0, 1])
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    s = math.sqrt(vx * vx + vy * vy + vz * vz)
    angle = math.atan2(s, c)
    if c < -0.5:
        k = 0
        best = R[0, 0] - c
        for i in range(1, 3):
            if R[i, i] - c > best:
                best = R[i, i] - c
                k = i
        n0 = 0.5 * (R[0, k] + R[k, 0]) - (c if k == 0 else 0.0)
        n1 = 0.5 * (R[1, k] + R[k, 1]) - (c if k == 1 else 0.0)
        n2 = 0.5 * (R[2, k] + R[k, 2]) - (c if k == 2 else 0.0)
        norm = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        sign = -1.0 if n0 * vx + n1 * vy + n2 * vz < 0 else 1.0
        f = sign * angle / norm
        out[0], out[1], out[2] = n0 * f, n1 * f, n2 * f
    else:
        f = angle / s if s > 0 else 1.0
        out[0], out[1], out[2] = vx * f, vy * f, vz * f


@njit(cache=True)
def _evaluate(q, prog, gp, gR, pose, M, ax, pt, jac, e, R, w, with_jac=True):
    """Forward kinematics, the stacked Jacobian jac (m, J) (unless not
    ``with_jac``: then :func:`_jacobian` from M, ax, pt gives it later) and
    error e (m,) at q: returns (cost Σe², worst position error, worst
    orientation error). gp (K, 3) and gR (K, 3, 3) the targets; R (3, 3), w (3,)
    scratch."""
    _forward(q, prog, M, ax, pt)
    rows = 6 if pose else 3
    if with_jac:
        _jacobian(prog, M, ax, pt, rows, jac)
    cost = 0.0
    pos = 0.0
    ori = 0.0
    for k in range(len(gp)):
        r0 = rows * k
        d = 0.0
        for i in range(3):
            x = gp[k, i] - M[k, i, 3]
            e[r0 + i] = x
            d += x * x
        pos = max(pos, d)
        cost += d
        if pose:
            for i in range(3):
                for j in range(3):
                    R[i, j] = gR[k, i, 0] * M[k, j, 0] + gR[k, i, 1] * M[k, j, 1] + (
                        gR[k, i, 2] * M[k, j, 2]
                    )
            _rotvec(R, w)
            d = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
            e[r0 + 3], e[r0 + 4], e[r0 + 5] = w[0], w[1], w[2]
            ori = max(ori, d)
            cost += d
    return cost, math.sqrt(pos), math.sqrt(ori)


# -- kernels: joint space ----------------------------------------------------------------
@njit(cache=True)
def _project(q, bounds):
    """Keep q within the limits in place, as app.kinematics.ik._project."""
    two_pi = 2.0 * math.pi
    for j in range(len(q)):
        x = q[j]
        if bounds[2, j] != 0.0:
            x = (x + math.pi) % two_pi - math.pi
        lo, hi = bounds[0, j], bounds[1, j]
        if x < lo or x > hi:
            if bounds[3, j] != 0.0:
                b = bounds[4, j]
                x = b + (x - b) % two_pi
            x = min(max(x, lo), hi)
        q[j] = x


@njit(cache=True)
def _next(state):
    """xorshift64*: the next uniform number in [0, 1) from state (1,) uint64."""
    x = state[0]
    x ^= x >> np.uint64(12)
    x ^= x << np.uint64(25)
    x ^= x >> np.uint64(27)
    state[0] = x
    return float((x * np.uint64(2685821657736338717)) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def _seed_state(seed, i, state):
    """splitmix64 of (seed, problem i): independent streams per problem."""
    z = np.uint64(seed) + np.uint64(i + 1) * np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    state[0] = z if z != np.uint64(0) else np.uint64(1)


@njit(cache=True)
def _cholesky_solve(A, b, x):
    """Solve A x = b for a symmetric positive definite A (n, n) (overwritten by
    its factor); False when A is not positive definite."""
    n = len(b)
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= A[j, k] * A[j, k]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        A[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= A[i, k] * x[k]
        x[i] = s / A[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= A[k, i] * x[k]
        x[i] = s / A[i, i]
    return True


# -- kernels: damped least squares -------------------------------------------------------
@njit(cache=True)
def _lm(q, prog, bounds, gp, gR, pose, max_iter, tol_p, tol_o, W):
    """Damped least squares from q (J,) in place, as app.kinematics.ik._lm on one
    run: returns (cost, position error, orientation error, iterations).

    W is the work space of :func:`_work`. λ starts at 1e-2 times the squared
    error (within [1e-9, 1e-2]), ×0.3 on a kept step, ×5 on a refused one; the
    run stops once within 1 % of the tolerances, or stuck (λ > 1e6, or a kept
    step that gains less than one part in a million), or after max_iter steps.
    """
    M, ax, pt, jac, e, R, w, jac2, e2, A, b, x, qn = W
    J = len(q)
    m = len(e)
    _project(q, bounds)
    cost, pos, ori = _evaluate(q, prog, gp, gR, pose, M, ax, pt, jac, e, R, w)
    lam = min(max(1e-2 * cost, 1e-9), 1e-2)
    it = 0
    cn, pn, on = 0.0, 0.0, 0.0
    while it < max_iter and not (pos <= tol_p * _BELOW and ori <= tol_o * _BELOW):
        for i in range(J):
            s = 0.0
            for r in range(m):
                s += jac[r, i] * e[r]
            b[i] = s
            for j in range(i + 1):
                s = 0.0
                for r in range(m):
                    s += jac[r, i] * jac[r, j]
                A[i, j] = s
                A[j, i] = s
            A[i, i] += lam
        it += 1
        stalled = False
        if _cholesky_solve(A, b, x):
            for i in range(J):
                qn[i] = q[i] + x[i]
            _project(qn, bounds)
            cn, pn, on = _evaluate(qn, prog, gp, gR, pose, M, ax, pt, jac2, e2, R, w, False)
            better = cn < cost
        else:
            better = False
        if better:  # M, ax, pt are the kept step's: its Jacobian from them
            stalled = cost - cn < 1e-6 * cost
            q[:] = qn
            _jacobian(prog, M, ax, pt, 6 if pose else 3, jac)
            e[:] = e2
            cost, pos, ori = cn, pn, on
            lam *= 0.3
        else:
            lam *= 5.0
        lam = max(lam, 1e-9)
        if lam > 1e6 or stalled:
            break
    return cost, pos, ori, it


@njit(cache=True)
def _work(prog, J, m):
    S = len(prog[3])
    K = len(prog[0]) - 1
    return (
        np.empty((K, 3, 4)),
        np.empty((S, 3)),
        np.empty((S, 3)),
        np.empty((m, J)),
        np.empty(m),
        np.empty((3, 3)),
        np.empty(3),
        np.empty((m, J)),
        np.empty(m),
        np.empty((J, J)),
        np.empty(J),
        np.empty(J),
        np.empty(J),
    )


@njit(cache=True)
def _solve_one(q0, prog, bounds, gp, gR, pose, restarts, seed_iter, max_iter, tol_p, tol_o, seed,
               i, W, q):
    """One problem from its seed q0 (J,): the seed runs seed_iter steps, then
    random starts within limits run max_iter steps each until one reaches the
    target (to 1 % of the tolerances) or ``restarts`` have been tried. The
    answer goes to q (J,): the first that reached, else the one of least
    error. Returns (cost, position error, orientation error, iterations of all
    runs, random starts used)."""
    J = len(q0)
    trial = np.empty(J)
    trial[:] = q0
    cost, pos, ori, it = _lm(trial, prog, bounds, gp, gR, pose, seed_iter, tol_p, tol_o, W)
    q[:] = trial
    iters = it
    used = 0
    if pos <= tol_p * _BELOW and ori <= tol_o * _BELOW:
        return cost, pos, ori, iters, used
    state = np.empty(1, dtype=np.uint64)
    _seed_state(seed, i, state)
    while used < restarts:
        for j in range(J):
            lo, hi = bounds[5, j], bounds[6, j]
            trial[j] = lo + (hi - lo) * _next(state)
        used += 1
        c, p, o, it = _lm(trial, prog, bounds, gp, gR, pose, max_iter, tol_p, tol_o, W)
        iters += it
        if c < cost:
            cost, pos, ori = c, p, o
            q[:] = trial
        if p <= tol_p * _BELOW and o <= tol_o * _BELOW:
            break
    return cost, pos, ori, iters, used


@njit(cache=True)
def _solve_serial(Q0, prog, bounds, GP, GR, pose, restarts, seed_iter, max_iter, tol_p, tol_o, seed,
                  Q, out, counts):
    """:func:`_solve_one` for each problem n on this thread: answers Q (N, J),
    out (N, 5) cost, errors, manipulability and condition number at the answer
    (:func:`_answer`), counts (N, 2) iterations and random starts."""
    J = Q0.shape[1]
    m = GP.shape[1] * (6 if pose else 3)
    W = _work(prog, J, m)
    verdict = np.empty(4)
    for n in range(len(Q0)):
        c, p, o, it, used = _solve_one(Q0[n], prog, bounds, GP[n], GR[n], pose, restarts,
                                       seed_iter, max_iter, tol_p, tol_o, seed, n, W, Q[n])
        _answer(Q[n], prog, GP[n], GR[n], pose, verdict)
        out[n, 0], out[n, 1], out[n, 2] = c, p, o
        out[n, 3], out[n, 4] = verdict[2], verdict[3]
        counts[n, 0], counts[n, 1] = it, used


@njit(cache=True, parallel=True)
def _solve_parallel(Q0, prog, bounds, GP, GR, pose, restarts, seed_iter, max_iter, tol_p, tol_o,
                    seed, Q, out, counts):
    """:func:`_solve_serial` with the problems spread over threads (blocks of 16);
    out[:, 3:] is left as it is (no dexterity)."""
    J = Q0.shape[1]
    m = GP.shape[1] * (6 if pose else 3)
    N = len(Q0)
    blocks = (N + 15) // 16
    for blk in prange(blocks):
        W = _work(prog, J, m)
        for n in range(16 * blk, min(16 * blk + 16, N)):
            c, p, o, it, used = _solve_one(Q0[n], prog, bounds, GP[n], GR[n], pose, restarts,
                                           seed_iter, max_iter, tol_p, tol_o, seed, n, W, Q[n])
            out[n, 0], out[n, 1], out[n, 2] = c, p, o
            counts[n, 0], counts[n, 1] = it, used


# -- kernels: null-space aims ------------------------------------------------------------
@njit(cache=True)
def _aim_value(q, values, weights):
    s = 0.0
    for j in range(len(q)):
        d = q[j] - values[j]
        s += weights[j] * d * d
    return 0.5 * s


@njit(cache=True)
def _kkt_step(jac, e, g, hinv, S, mu, rhs, d):
    """The step d (J,) that minimises ``½ dᵀ H d + gᵀ d`` with ``jac d = e``
    (H = diag(1 / hinv); hinv 0 for locked joints): d = H⁻¹(−g + jacᵀ mu) with
    (jac H⁻¹ jacᵀ) mu = e + jac H⁻¹ g. mu (m,) is kept (the task's multipliers).
    False when the task rows are rank deficient (a singular arm)."""
    m, J = jac.shape
    scale = 0.0
    for r in range(m):
        s = e[r]
        for j in range(J):
            s += jac[r, j] * hinv[j] * g[j]
        rhs[r] = s
        for c in range(r + 1):
            s = 0.0
            for j in range(J):
                s += jac[r, j] * hinv[j] * jac[c, j]
            S[r, c] = s
            S[c, r] = s
        scale = max(scale, S[r, r])
    for r in range(m):
        S[r, r] += 1e-12 * scale + 1e-300
    if not _cholesky_solve(S, rhs, mu):
        return False
    for j in range(J):
        s = -g[j]
        for r in range(m):
            s += jac[r, j] * mu[r]
        d[j] = hinv[j] * s
    return True


@njit(cache=True)
def _aim_one(q, prog, bounds, gp, gR, pose, values, weights, tol_p, tol_o, W, info):
    """Pursue the aim ``½ Σ w (q − values)²`` from q (J,), which must reach the
    target, to a local optimum within the limits, in place.

    Each step minimises the aim's quadratic model with the task linearised
    (``J d = e``), joints at a limit that the aim pushes outward held there
    (and let go when the multipliers say moving inward would help); the step
    is shortened to at most AIM_REACH and to stay within the limits, then the
    task is restored (Gauss-Newton steps along ``J d = e``, the held joints
    still). The step is kept only when the target is still met (to 1 % of the
    tolerances) and the aim went down; otherwise the reach is quartered. So
    every q passed through is within the limits and on the target.
    info (4,): steps taken, 1.0 when a local optimum was reached (the step
    and the projected gradient below AIM_FLAT, no held joint to let go),
    the reach left, the held joints. Returns the aim's value.
    """
    M, ax, pt, jac, e, R, w, jac2, e2 = W[0], W[1], W[2], W[3], W[4], W[5], W[6], W[7], W[8]
    x = W[11]
    J = len(q)
    m = len(e)
    S = np.empty((m, m))
    mu = np.empty(m)
    rhs = np.empty(m)
    d = np.empty(J)
    g = np.empty(J)
    hinv = np.empty(J)
    held = np.zeros(J, dtype=np.bool_)
    zero_g = np.zeros(J)
    zero_m = np.zeros(m)
    ones = np.empty(J)
    mu2 = np.empty(m)
    pg = np.empty(J)
    trial = np.empty(J)
    wmax = 0.0
    for j in range(J):
        wmax = max(wmax, weights[j])
    floor = _FREE_WEIGHT * wmax if wmax > 0 else 1.0
    reach = AIM_REACH
    f = _aim_value(q, values, weights)
    optimum = 0.0
    steps = 0
    _evaluate(q, prog, gp, gR, pose, M, ax, pt, jac, e, R, w)
    for _ in range(AIM_STEPS):
        for j in range(J):
            g[j] = weights[j] * (q[j] - values[j])
        # hold the joints at a limit whose step points outward; repeat until none does
        for _hold in range(J + 1):
            for j in range(J):
                hinv[j] = 0.0 if held[j] else 1.0 / (weights[j] + floor)
            ok = _kkt_step(jac, e, g, hinv, S, mu, rhs, d)
            if not ok:
                break
            more = False
            for j in range(J):
                if held[j]:
                    continue
                at_lo = q[j] <= bounds[0, j] + AT_LIMIT and d[j] < 0
                at_hi = q[j] >= bounds[1, j] - AT_LIMIT and d[j] > 0
                if at_lo or at_hi:
                    held[j] = True
                    more = True
            if not more:
                break
        if not ok:
            break
        # the aim's gradient projected on the task's null space (free joints, unweighted)
        for j in range(J):
            ones[j] = 0.0 if held[j] else 1.0
        if not _kkt_step(jac, zero_m, g, ones, S, mu2, rhs, pg):
            break
        flat = 0.0
        big = 1.0
        size = 0.0
        for j in range(J):
            flat = max(flat, abs(pg[j]))
            big = max(big, abs(g[j]))
            size = max(size, abs(d[j]))
        if flat <= AIM_FLAT * big or size <= 1e-15:
            # flat on this face: let go of the held joint the multipliers push inward most
            worst = 0.0
            k = -1
            for j in range(J):
                if not held[j]:
                    continue
                r = g[j]
                for i in range(m):
                    r -= jac[i, j] * mu2[i]
                push = -r if q[j] <= bounds[0, j] + AT_LIMIT else r
                if push > worst + AIM_FLAT * big:
                    worst = push
                    k = j
            if k < 0:
                optimum = 1.0
                break
            held[k] = False
            continue
        scale = min(1.0, reach / size)
        for j in range(J):
            if d[j] < 0 and bounds[0, j] > -np.inf:
                scale = min(scale, (bounds[0, j] - q[j]) / d[j])
            elif d[j] > 0 and bounds[1, j] < np.inf:
                scale = min(scale, (bounds[1, j] - q[j]) / d[j])
        scale = max(scale, 0.0)
        for j in range(J):
            trial[j] = min(max(q[j] + scale * d[j], bounds[0, j]), bounds[1, j])
        # back onto the target: Gauss-Newton along J d = e, held joints still
        restored = False
        for _r in range(_RESTORE):
            _, p2, o2 = _evaluate(trial, prog, gp, gR, pose, M, ax, pt, jac2, e2, R, w)
            if p2 <= tol_p * _BELOW and o2 <= tol_o * _BELOW:
                restored = True
                break
            if not _kkt_step(jac2, e2, zero_g, hinv, S, mu, rhs, x):
                break
            for j in range(J):
                trial[j] = min(max(trial[j] + x[j], bounds[0, j]), bounds[1, j])
        fn = _aim_value(trial, values, weights)
        steps += 1
        if restored and fn < f:
            q[:] = trial
            jac[:, :] = jac2
            e[:] = e2
            f = fn
            reach = min(2.0 * reach, AIM_REACH)
        else:
            reach *= 0.25
            if reach < 1e-12:
                break
    info[0] = steps
    info[1] = optimum
    info[2] = reach
    nheld = 0
    for j in range(J):
        if held[j]:
            nheld += 1
    info[3] = nheld
    return f


@njit(cache=True)
def _aim_serial(Q, prog, bounds, GP, GR, pose, values, weights, tol_p, tol_o, rows, info):
    """:func:`_aim_one` on the problems ``rows`` of Q (N, J), in place; info (N, 4)."""
    J = Q.shape[1]
    m = GP.shape[1] * (6 if pose else 3)
    W = _work(prog, J, m)
    for t in range(len(rows)):
        n = rows[t]
        _aim_one(Q[n], prog, bounds, GP[n], GR[n], pose, values, weights, tol_p, tol_o, W,
                 info[n])


@njit(cache=True)
def _singular_values(jac, out):
    """Singular values of jac (m, J) into out (min(m, J),), largest first, by
    one-sided Jacobi rotations (Hestenes) on the columns of jac or its transpose."""
    m, n = jac.shape
    A = jac.copy() if n <= m else jac.T.copy()
    rows, cols = A.shape
    for _sweep in range(60):
        off = 0.0
        for i in range(cols - 1):
            for j in range(i + 1, cols):
                a = 0.0
                b = 0.0
                c = 0.0
                for r in range(rows):
                    a += A[r, i] * A[r, i]
                    b += A[r, j] * A[r, j]
                    c += A[r, i] * A[r, j]
                if abs(c) <= 1e-13 * math.sqrt(a * b):
                    continue
                off = max(off, abs(c) / math.sqrt(a * b))
                zeta = (b - a) / (2.0 * c)
                t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                cs = 1.0 / math.sqrt(1.0 + t * t)
                sn = cs * t
                for r in range(rows):
                    x = A[r, i]
                    y = A[r, j]
                    A[r, i] = cs * x - sn * y
                    A[r, j] = sn * x + cs * y
        if off == 0.0:
            break
    for j in range(cols):
        s = 0.0
        for r in range(rows):
            s += A[r, j] * A[r, j]
        out[j] = math.sqrt(s)
    out[:cols] = np.sort(out[:cols])[::-1]


@njit(cache=True)
def _answer(q, prog, gp, gR, pose, out):
    """The verdict at q (J,) into out (4,): the worst position and orientation
    errors, the manipulability (product of the singular values) and the
    condition number (largest over smallest, inf when it is 0) of the stacked
    Jacobian (full rows, or the position rows when not ``pose``)."""
    S = len(prog[3])
    K = len(prog[0]) - 1
    rows = 6 if pose else 3
    M = np.empty((K, 3, 4))
    ax = np.empty((S, 3))
    pt = np.empty((S, 3))
    jac = np.empty((rows * K, len(q)))
    e = np.empty(rows * K)
    _, pos, ori = _evaluate(q, prog, gp, gR, pose, M, ax, pt, jac, e, np.empty((3, 3)),
                            np.empty(3))
    sv = np.empty(min(rows * K, len(q)))
    _singular_values(jac, sv)
    p = 1.0
    for v in sv:
        p *= v
    out[0] = pos
    out[1] = ori
    out[2] = p
    out[3] = sv[0] / sv[-1] if sv[-1] > 0 else np.inf


@njit(cache=True)
def _errors_of(Q, prog, GP, GR, pose, out):
    """The worst position and orientation errors (N, B, 2) of the candidates
    Q (N, B, J) of each problem n against its targets GP[n] (K, 3), GR[n]
    (K, 3, 3), as app.kinematics.ik._errors (no Jacobian)."""
    m = (len(prog[0]) - 1) * (6 if pose else 3)
    M, ax, pt, jac, e, R, w = _work(prog, Q.shape[2], m)[:7]
    for n in range(Q.shape[0]):
        for b in range(Q.shape[1]):
            _, pos, ori = _evaluate(Q[n, b], prog, GP[n], GR[n], pose, M, ax, pt, jac, e, R, w,
                                    False)
            out[n, b, 0] = pos
            out[n, b, 1] = ori


@njit(cache=True)
def _fk_one(q, prog, T):
    """One configuration: the first tool's T (4, 4) at q (J,)."""
    S = len(prog[3])
    K = len(prog[0]) - 1
    M = np.empty((K, 3, 4))
    ax = np.empty((S, 3))
    pt = np.empty((S, 3))
    _forward(q, prog, M, ax, pt)
    for r in range(3):
        for c in range(4):
            T[r, c] = M[0, r, c]
    T[3, 0] = 0.0
    T[3, 1] = 0.0
    T[3, 2] = 0.0
    T[3, 3] = 1.0


@njit(cache=True)
def _jac_one(q, prog, jac):
    """One configuration: the stacked Jacobian jac (K·6, J) at q (J,)."""
    S = len(prog[3])
    K = len(prog[0]) - 1
    M = np.empty((K, 3, 4))
    ax = np.empty((S, 3))
    pt = np.empty((S, 3))
    _forward(q, prog, M, ax, pt)
    _jacobian(prog, M, ax, pt, 6, jac)


# -- Python side ---------------------------------------------------------------------------
class Single:
    """Forward kinematics and the Jacobian of one configuration at a time, with as
    little Python between the caller and the kernel as can be (for callers at
    60 Hz or in a loop): ``forward(q) -> (4, 4)`` (the first tool),
    ``jacobian(q) -> (K·6, J)``. q must be a float64 (J,) array."""

    def __init__(self, prog: Program) -> None:
        self._arrays = prog.arrays
        self._rows = 6 * prog.tools
        self._dof = prog.dof

    def forward(self, q: Array) -> Array:
        T = np.empty((4, 4))
        _fk_one(q, self._arrays, T)
        return T

    def jacobian(self, q: Array) -> Array:
        jac = np.empty((self._rows, self._dof))
        _jac_one(q, self._arrays, jac)
        return jac


def forward_jacobian(prog: Program, Q: Array) -> tuple[Array, Array]:
    """T (N, K, 4, 4) and Jacobians (N, K, 6, J) at Q (N, J), as
    Kinematics.forward_jacobian."""
    Q = np.ascontiguousarray(Q, dtype=np.float64).reshape(-1, prog.dof)
    T = np.empty((len(Q), prog.tools, 4, 4))
    jac = np.empty((len(Q), prog.tools * 6, prog.dof))
    _fk_jac_batch(Q, prog.arrays, T, jac)
    return T, jac.reshape(len(Q), prog.tools, 6, prog.dof)


def forward(prog: Program, Q: Array) -> Array:
    """T (N, K, 4, 4) at Q (N, J), as Kinematics.forward."""
    Q = np.ascontiguousarray(Q, dtype=np.float64).reshape(-1, prog.dof)
    T = np.empty((len(Q), prog.tools, 4, 4))
    _fk_batch(Q, prog.arrays, T)
    return T


def answer(prog: Program, q: Array, gp: Array, gR: Array | None) -> tuple[float, ...]:
    """(position error, orientation error, manipulability, condition number) at
    q (J,) for targets gp (K, 3), gR (K, 3, 3) or None (position only): the
    errors as app.kinematics.ik._errors, the rest as
    app.kinematics.jacobian.dexterity_of on the stacked Jacobian."""
    out = np.empty(4)
    pose = gR is not None
    _answer(np.ascontiguousarray(q, dtype=np.float64), prog.arrays, np.ascontiguousarray(gp),
            np.ascontiguousarray(gR) if pose else np.zeros((len(gp), 3, 3)), pose, out)
    return float(out[0]), float(out[1]), float(out[2]), float(out[3])


def errors(prog: Program, Q: Array, gp: Array, gR: Array | None) -> Array:
    """The worst position and orientation errors (N, B, 2) of candidates Q
    (N, B, J) for the targets gp (N, K, 3), gR (N, K, 3, 3) or None (position
    only) of their problem, as app.kinematics.ik._errors."""
    pose = gR is not None
    out = np.empty((Q.shape[0], Q.shape[1], 2))
    _errors_of(np.ascontiguousarray(Q, dtype=np.float64), prog.arrays, np.ascontiguousarray(gp),
               np.ascontiguousarray(gR) if pose else np.zeros((len(gp), gp.shape[1], 3, 3)),
               pose, out)
    return out


def solve(
    prog: Program,
    Q0: Array,
    gp: Array,
    gR: Array | None,
    *,
    restarts: int,
    max_iter: int,
    tol: tuple[float, float],
    seed: int,
    seed_iter: int | None = None,
) -> tuple[Array, Array, NDArray[np.int64]]:
    """Damped least squares with restarts on N problems: each seed runs
    ``seed_iter`` steps (default 2·max_iter), each random start ``max_iter``.

    Q0 (N, J) seeds; gp (N, K, 3) target positions; gR (N, K, 3, 3) target
    rotations or None (position only). Returns Q (N, J), out (N, 5) [cost,
    position error, orientation error, manipulability, condition number; the
    last two NaN for batches of PARALLEL_FROM or more] and counts (N, 2)
    [iterations, random starts]."""
    N = len(Q0)
    pose = gR is not None
    GR = gR if pose else np.zeros((N, gp.shape[1], 3, 3))
    Q = np.empty_like(Q0)
    out = np.full((N, 5), np.nan)
    counts = np.empty((N, 2), dtype=np.int64)
    kernel = _solve_parallel if N >= PARALLEL_FROM else _solve_serial
    kernel(np.ascontiguousarray(Q0), prog.arrays, prog.bounds, np.ascontiguousarray(gp),
           np.ascontiguousarray(GR), pose, int(restarts),
           int(2 * max_iter if seed_iter is None else seed_iter), int(max_iter), float(tol[0]),
           float(tol[1]), np.uint64(seed), Q, out, counts)
    return Q, out, counts


def aim(
    prog: Program,
    Q: Array,
    gp: Array,
    gR: Array | None,
    values: Array,
    weights: Array,
    rows: ArrayLike,
    tol: tuple[float, float],
) -> Array:
    """Pursue an aim on the problems ``rows`` of Q (N, J) in place (each must
    reach its target): info (N, 4) [steps, local optimum 1/0, reach left,
    joints held at a limit], as :func:`_aim_one`. On the calling thread (a
    parallel kernel would double the compile time for a rarely batched call)."""
    N = len(Q)
    pose = gR is not None
    GR = gR if pose else np.zeros((N, gp.shape[1], 3, 3))
    info = np.zeros((N, 4))
    _aim_serial(Q, prog.arrays, prog.bounds, np.ascontiguousarray(gp), np.ascontiguousarray(GR),
               pose, np.ascontiguousarray(values, dtype=np.float64),
               np.ascontiguousarray(weights, dtype=np.float64), float(tol[0]), float(tol[1]),
               np.asarray(rows, dtype=np.int64), info)
    return info


_WARM: dict[str, float] = {}
_WARMING = threading.Lock()
#: Set once every kernel is compiled (or loaded from the cache) in this process.
warmed = threading.Event()


def warm() -> float:
    """Compile (or load from numba's cache) every kernel, for full poses and
    positions, one problem and a batch: the seconds it took (0 when already warm)."""
    with _WARMING:
        if _WARM:
            return 0.0
        seconds = _warm()
        _WARM["seconds"] = seconds
        warmed.set()
        return seconds


def warm_in_background() -> None:
    """:func:`warm` in a daemon thread (once a process), so that a server starts at
    once and its first solve finds the kernels ready (or waits for them)."""
    if not warmed.is_set() and not _WARMING.locked():
        threading.Thread(target=warm, name="numba-warm", daemon=True).start()


def _warm() -> float:
    from app.kinematics.chain import FORMAT, chain_from_dict
    from app.kinematics.jacobian import kinematics

    t = time.perf_counter()
    chain = chain_from_dict({"format": FORMAT, "convention": "ets", "transforms": [
        {"rz": "q1"}, {"tx": 0.5}, {"ry": "q2"}, {"tz": "q3"}, {"tx": 0.3}, {"rx": "q4"}],
        "limits": {"q3": [-0.2, 0.2]}})
    prog = program(kinematics(chain))
    assert prog is not None  # a single chain always has its program
    Q = np.zeros((PARALLEL_FROM, 4))
    T, _ = forward_jacobian(prog, Q + 0.1)
    forward(prog, Q)
    first_bad_pose(np.eye(4)[None], 1e-9)
    one = Single(prog)
    one.forward(Q[0])
    one.jacobian(Q[0])
    gp, gR = T[:, :, :3, 3].copy(), T[:, :, :3, :3].copy()
    answer(prog, Q[0], gp[0], gR[0])
    answer(prog, Q[0], gp[0], None)
    errors(prog, Q[:1, None], gp[:1], gR[:1])
    errors(prog, Q[:1, None], gp[:1], None)
    for R in (gR, None):
        for n in (1, PARALLEL_FROM):
            Qs, _, _ = solve(prog, Q[:n], gp[:n], None if R is None else R[:n], restarts=1,
                             max_iter=5, tol=(1e-6, 1e-6), seed=0)
            aim(prog, Qs, gp[:n], None if R is None else R[:n], np.zeros(4), np.ones(4),
                np.arange(n), (1e-6, 1e-6))
    return time.perf_counter() - t


def numba_threads() -> int:
    """Threads the parallel kernels use."""
    return numba.get_num_threads()
