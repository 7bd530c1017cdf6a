"""The numba building blocks of the compiled kinematics (``@njit(cache=True)``).

Everything here works on the flat arrays of a
:class:`~app.kinematics.program.Program` (:data:`ProgramArrays`: per tool k
its chain ``F0 · V1(q[c1] + o1) · F1 · ... · Vn(q[cn] + on) · Fn``, each move
a turn about or a slide along one coordinate axis, reading joint column c of
q) and on scratch arrays the caller keeps (:class:`Work`), so that a solve
pays neither numpy's per-call overhead nor an allocation per step:

- forward kinematics and the stacked geometric Jacobian (rows ``vx vy vz wx wy
  wz`` per tool, revolute column ``[c × (p_tool − p); c]``, prismatic ``[c;
  0]``; the first three rows alone for a position-only target);
- the task error of app.kinematics.goals (per tool ``[p_target − p; rotation
  vector of R_target · Rᵀ]``, m and rad, world frame) and its cost;
- joint space: keeping q within the limits as
  :meth:`app.kinematics.joints.JointBounds.project` does, and a random stream
  per problem (xorshift64*, seeded by splitmix64);
- small dense linear algebra written out (Cholesky, one-sided Jacobi singular
  values), so numba needs nothing from LAPACK;
- the verdict at an answer (errors, manipulability, condition number).

Numba compiles on first call and keeps the machine code in its cache
(``__pycache__`` beside this file, or ``NUMBA_CACHE_DIR``; when neither is
writable, a folder under the system's temporary directory): this module sets
that up before numba is imported, and every compiled module of the package
imports this one.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path
from typing import NamedTuple

import numpy as np

from app.engine.transforms import Array
from app.kinematics.joints import wrap_to_pi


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
from numba import njit  # noqa: E402

# numba.config sets its options at run time (from the environment), undeclared for mypy:
if os.environ.get("NUMBA_CACHE_DIR") and not numba.config.CACHE_DIR:  # type: ignore[attr-defined]
    numba.config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]  # type: ignore[attr-defined]


#: A Program's arrays as the kernels take them (``Program.arrays``): a plain tuple
#: ``(ts, base, after, col, axis, slide, offset)`` read at these positions. ts (K
#: + 1,) tool k's moves are ts[k] .. ts[k + 1] − 1; base (K, 4, 4) each tool's
#: F0; after (S, 4, 4) the constant after each move; col, axis (S,) the joint
#: column and coordinate axis of each move; slide (S,) a slide (else a turn);
#: offset (S,) added to q. Not a named tuple: numba takes a plain tuple from
#: Python several µs a call faster, which counts for a handle dragged at 60 Hz.
ProgramArrays = tuple[np.ndarray, ...]
TS, BASE, AFTER, COL, AXIS, SLIDE, OFFSET = range(7)


class Work(NamedTuple):
    """Scratch arrays of one thread's solves (:func:`work_space`): the tool
    frames M (K, 3, 4) and each move's world axis ax and frame origin pt
    (S, 3); the Jacobian jac (m, J) and error e (m,) at the current q, jac2
    and e2 at a trial step; R (3, 3) and w (3,) for rotation vectors; A (J,
    J), b, x (J,) for a linear solve; qn (J,) the trial q."""

    M: np.ndarray
    ax: np.ndarray
    pt: np.ndarray
    jac: np.ndarray
    e: np.ndarray
    R: np.ndarray
    w: np.ndarray
    jac2: np.ndarray
    e2: np.ndarray
    A: np.ndarray
    b: np.ndarray
    x: np.ndarray
    qn: np.ndarray


# -- forward kinematics and the Jacobian -------------------------------------------------
@njit(cache=True)
def frame_space(prog):
    """Scratch for :func:`fk_pass`: M (K, 3, 4), and ax, pt (S, 3)."""
    S = len(prog[COL])
    K = len(prog[TS]) - 1
    return np.empty((K, 3, 4)), np.empty((S, 3)), np.empty((S, 3))


@njit(cache=True)
def fk_pass(q, prog, M, ax, pt):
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
def jacobian_rows(prog, M, ax, pt, rows, jac):
    """The stacked Jacobian jac (K·rows, J) from a pass of :func:`fk_pass`
    (rows 6: full, 3: position only)."""
    ts, col, slide = prog[TS], prog[COL], prog[SLIDE]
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
def store_frames(M, T):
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
def fk_jac_batch(Q, prog, T, jac):
    """Forward kinematics T (N, K, 4, 4) and Jacobians jac (N, K·6, J) at Q (N, J)."""
    M, ax, pt = frame_space(prog)
    for n in range(len(Q)):
        fk_pass(Q[n], prog, M, ax, pt)
        jacobian_rows(prog, M, ax, pt, 6, jac[n])
        store_frames(M, T[n])


@njit(cache=True)
def fk_batch(Q, prog, T):
    """Forward kinematics alone: T (N, K, 4, 4) at Q (N, J)."""
    M, ax, pt = frame_space(prog)
    for n in range(len(Q)):
        fk_pass(Q[n], prog, M, ax, pt)
        store_frames(M, T[n])


@njit(cache=True)
def first_bad_pose_index(T, tol):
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
    return int(first_bad_pose_index(np.ascontiguousarray(T, dtype=np.float64), float(tol)))


# -- errors -------------------------------------------------------------------------------
@njit(cache=True)
def rotation_vector_into(R, out):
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
def evaluate(q, prog, gp, gR, pose, M, ax, pt, jac, e, R, w, with_jac=True):
    """Forward kinematics, the stacked Jacobian jac (m, J) (unless not
    ``with_jac``: then :func:`jacobian_rows` from M, ax, pt gives it later) and
    error e (m,) at q: returns (cost Σe², worst position error, worst
    orientation error). gp (K, 3) and gR (K, 3, 3) the targets; R (3, 3), w (3,)
    scratch."""
    fk_pass(q, prog, M, ax, pt)
    rows = 6 if pose else 3
    if with_jac:
        jacobian_rows(prog, M, ax, pt, rows, jac)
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
            rotation_vector_into(R, w)
            d = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
            e[r0 + 3], e[r0 + 4], e[r0 + 5] = w[0], w[1], w[2]
            ori = max(ori, d)
            cost += d
    return cost, math.sqrt(pos), math.sqrt(ori)


# -- joint space and linear algebra --------------------------------------------------------
#: app.kinematics.joints.wrap_to_pi, compiled: one angle into [-pi, pi).
wrap_angle = njit(cache=True)(wrap_to_pi)


@njit(cache=True)
def project_into(q, bounds):
    """Keep q within the limits in place, as
    app.kinematics.joints.JointBounds.project; bounds (7, J) as JointBounds.packed."""
    two_pi = 2.0 * math.pi
    for j in range(len(q)):
        x = q[j]
        if bounds[2, j] != 0.0:
            x = wrap_angle(x)
        lo, hi = bounds[0, j], bounds[1, j]
        if x < lo or x > hi:
            if bounds[3, j] != 0.0:
                b = bounds[4, j]
                x = b + (x - b) % two_pi
            x = min(max(x, lo), hi)
        q[j] = x


@njit(cache=True)
def next_uniform(state):
    """xorshift64*: the next uniform number in [0, 1) from state (1,) uint64."""
    x = state[0]
    x ^= x >> np.uint64(12)
    x ^= x << np.uint64(25)
    x ^= x >> np.uint64(27)
    state[0] = x
    return float((x * np.uint64(2685821657736338717)) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def seed_stream(seed, i, state):
    """splitmix64 of (seed, problem i): independent streams per problem."""
    z = np.uint64(seed) + np.uint64(i + 1) * np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    state[0] = z if z != np.uint64(0) else np.uint64(1)


@njit(cache=True)
def cholesky_solve(A, b, x):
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


@njit(cache=True)
def work_space(prog, J, m):
    """A :class:`Work` for J joints and m task rows."""
    M, ax, pt = frame_space(prog)
    return Work(
        M,
        ax,
        pt,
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

# -- the verdict at an answer ----------------------------------------------------------------
@njit(cache=True)
def singular_values(jac, out):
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
def verdict_at(q, prog, gp, gR, pose, out):
    """The verdict at q (J,) into out (4,): the worst position and orientation
    errors, the manipulability (product of the singular values) and the
    condition number (largest over smallest, inf when it is 0) of the stacked
    Jacobian (full rows, or the position rows when not ``pose``)."""
    K = len(prog[TS]) - 1
    rows = 6 if pose else 3
    M, ax, pt = frame_space(prog)
    jac = np.empty((rows * K, len(q)))
    e = np.empty(rows * K)
    _, pos, ori = evaluate(q, prog, gp, gR, pose, M, ax, pt, jac, e, np.empty((3, 3)),
                            np.empty(3))
    sv = np.empty(min(rows * K, len(q)))
    singular_values(jac, sv)
    p = 1.0
    for v in sv:
        p *= v
    out[0] = pos
    out[1] = ori
    out[2] = p
    out[3] = sv[0] / sv[-1] if sv[-1] > 0 else np.inf


@njit(cache=True)
def errors_of(Q, prog, GP, GR, pose, out):
    """The worst position and orientation errors (N, B, 2) of the candidates
    Q (N, B, J) of each problem n against its targets GP[n] (K, 3), GR[n]
    (K, 3, 3), as app.kinematics.goals.task_errors (no Jacobian)."""
    m = (len(prog[TS]) - 1) * (6 if pose else 3)
    W = work_space(prog, Q.shape[2], m)
    for n in range(Q.shape[0]):
        for b in range(Q.shape[1]):
            _, pos, ori = evaluate(Q[n, b], prog, GP[n], GR[n], pose, W.M, W.ax, W.pt, W.jac, W.e,
                                   W.R, W.w, False)
            out[n, b, 0] = pos
            out[n, b, 1] = ori


@njit(cache=True)
def fk_one(q, prog, T):
    """One configuration: the first tool's T (4, 4) at q (J,)."""
    M, ax, pt = frame_space(prog)
    fk_pass(q, prog, M, ax, pt)
    for r in range(3):
        for c in range(4):
            T[r, c] = M[0, r, c]
    T[3, 0] = 0.0
    T[3, 1] = 0.0
    T[3, 2] = 0.0
    T[3, 3] = 1.0


@njit(cache=True)
def jac_one(q, prog, jac):
    """One configuration: the stacked Jacobian jac (K·6, J) at q (J,)."""
    M, ax, pt = frame_space(prog)
    fk_pass(q, prog, M, ax, pt)
    jacobian_rows(prog, M, ax, pt, 6, jac)

