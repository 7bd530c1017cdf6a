"""Inverse dynamics compiled by numba: the algorithms of app.dynamics.reference
(the same frames, formulas and mimic rule) written out per sample, batched over
samples in parallel (``prange``). One sample's work touches only small local
arrays, so a call costs microseconds, and a batch of n costs n of them split
over the cores. Numba compiles on first use and caches the machine code
(``NUMBA_CACHE_DIR`` or ``__pycache__``).
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange
from numpy.typing import ArrayLike

from app.dynamics.tree import Array, Tree, check_gravity_vector, check_states, merged

#: Batches below this size run on the calling thread (no thread start-up).
PARALLEL_FROM = 64


@njit(cache=True, inline="always")
def _cross(a0: float, a1: float, a2: float, b0: float, b1: float, b2: float
           ) -> tuple[float, float, float]:
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


# The tree travels as two flat arrays (few arguments: a numba call costs per argument);
# the per-sample workspace is flat too (T, S, V, A, F: scratch_size), indexed by hand
# (a reshaped view costs a runtime call in numba, more than the indexing):
# ints  = [L, K, order (L), parent (L), joint_of (L), limb (K), kind (K), source (K)]
# reals = [attach (16 L), swing (16 K), fold (16 K), point (3 K), axis (3 K), datum (K),
#          gain (K), offset (K), mass (L), com (3 L), inertia (9 L)]


@njit(cache=True, inline="always")
def _sizes(ints):  # pragma: no cover - compiled
    return ints[0], ints[1]


@njit(cache=True, inline="always")
def _pose_axes(q, ints, reals, T, S):  # pragma: no cover - compiled
    """World transforms T (12 L,: each limb's top three rows of its 4 x 4, row-major)
    and motion axes S (6 K,) of one sample q (J,)."""
    L, K = _sizes(ints)
    o_par, o_jof, o_src = 2 + L, 2 + 2 * L, 2 + 3 * L + 2 * K
    o_kind = 2 + 3 * L + K
    o_sw, o_fo = 16 * L, 16 * L + 16 * K
    o_pt, o_ax = 16 * L + 32 * K, 16 * L + 35 * K
    o_dat, o_gain, o_off = 16 * L + 38 * K, 16 * L + 39 * K, 16 * L + 40 * K
    for idx in range(L):
        i = ints[2 + idx]
        k = ints[o_jof + i]
        p = ints[o_par + i]
        al = 0.0
        be = 0.0
        if k >= 0:
            d = q[ints[o_src + k]] * reals[o_gain + k] + reals[o_off + k] - reals[o_dat + k]
            if ints[o_kind + k] == 0:
                al = np.sin(d)
                be = 2.0 * np.sin(0.5 * d) ** 2
            else:
                al = d
        a0 = 16 * i
        s0 = o_sw + 16 * k
        f0 = o_fo + 16 * k
        t0 = 12 * i
        if p < 0:
            for r in range(3):
                for c in range(4):
                    x = reals[a0 + 4 * r + c]
                    if k >= 0:
                        x += al * reals[s0 + 4 * r + c] + be * reals[f0 + 4 * r + c]
                    T[t0 + 4 * r + c] = x
            continue
        tp = 12 * p
        for c in range(4):  # the local transform's column c, then T_p times it
            x0 = reals[a0 + c]
            x1 = reals[a0 + 4 + c]
            x2 = reals[a0 + 8 + c]
            if k >= 0:
                x0 += al * reals[s0 + c] + be * reals[f0 + c]
                x1 += al * reals[s0 + 4 + c] + be * reals[f0 + 4 + c]
                x2 += al * reals[s0 + 8 + c] + be * reals[f0 + 8 + c]
            for r in range(3):
                acc = T[tp + 4 * r] * x0 + T[tp + 4 * r + 1] * x1 + T[tp + 4 * r + 2] * x2
                T[t0 + 4 * r + c] = acc + T[tp + 4 * r + 3] if c == 3 else acc
        if k < 0:
            continue
        v0, v1, v2 = reals[o_ax + 3 * k], reals[o_ax + 3 * k + 1], reals[o_ax + 3 * k + 2]
        ax0 = T[tp] * v0 + T[tp + 1] * v1 + T[tp + 2] * v2
        ax1 = T[tp + 4] * v0 + T[tp + 5] * v1 + T[tp + 6] * v2
        ax2 = T[tp + 8] * v0 + T[tp + 9] * v1 + T[tp + 10] * v2
        s6 = 6 * k
        if ints[o_kind + k] == 0:
            w0, w1, w2 = reals[o_pt + 3 * k], reals[o_pt + 3 * k + 1], reals[o_pt + 3 * k + 2]
            pt0 = T[tp] * w0 + T[tp + 1] * w1 + T[tp + 2] * w2 + T[tp + 3]
            pt1 = T[tp + 4] * w0 + T[tp + 5] * w1 + T[tp + 6] * w2 + T[tp + 7]
            pt2 = T[tp + 8] * w0 + T[tp + 9] * w1 + T[tp + 10] * w2 + T[tp + 11]
            m0, m1, m2 = _cross(pt0, pt1, pt2, ax0, ax1, ax2)
            S[s6], S[s6 + 1], S[s6 + 2] = ax0, ax1, ax2
            S[s6 + 3], S[s6 + 4], S[s6 + 5] = m0, m1, m2
        else:
            S[s6], S[s6 + 1], S[s6 + 2] = 0.0, 0.0, 0.0
            S[s6 + 3], S[s6 + 4], S[s6 + 5] = ax0, ax1, ax2


@njit(cache=True, inline="always")
def _world_body(T, i, reals, L, K, c, Ic):  # pragma: no cover - compiled
    """Limb i's centre c (3,) and inertia Ic (9,: 3 x 3 row-major) = R I Rᵀ in world
    coordinates."""
    o_com = 16 * L + 41 * K + L + 3 * i
    o_in = 16 * L + 41 * K + 4 * L + 9 * i
    t0 = 12 * i
    for r in range(3):
        c[r] = T[t0 + 4 * r] * reals[o_com] + T[t0 + 4 * r + 1] * reals[o_com + 1] \
            + T[t0 + 4 * r + 2] * reals[o_com + 2] + T[t0 + 4 * r + 3]
    for r in range(3):  # (R I) then (R I) Rᵀ: 54 products, no branch
        tr = t0 + 4 * r
        m0 = T[tr] * reals[o_in] + T[tr + 1] * reals[o_in + 3] + T[tr + 2] * reals[o_in + 6]
        m1 = T[tr] * reals[o_in + 1] + T[tr + 1] * reals[o_in + 4] + T[tr + 2] * reals[o_in + 7]
        m2 = T[tr] * reals[o_in + 2] + T[tr + 1] * reals[o_in + 5] + T[tr + 2] * reals[o_in + 8]
        for s in range(3):
            ts = t0 + 4 * s
            Ic[3 * r + s] = m0 * T[ts] + m1 * T[ts + 1] + m2 * T[ts + 2]


@njit(cache=True, inline="always")
def scratch_size(L: int, K: int) -> int:  # pragma: no cover - compiled
    """Floats of one sample's workspace: T (12 L), S (6 max(K, 1)), V, A, F (6 L
    each: spatial vectors per limb), c (3) and Ic (9)."""
    return 30 * L + 6 * max(K, 1) + 12


@njit(cache=True, inline="always")
def _rnea_one(q, qd, qdd, g, ints, reals, W, out):  # pragma: no cover - compiled
    """τ (J,) of one sample into out; W the workspace (scratch_size floats)."""
    L, K = _sizes(ints)
    o_par, o_jof, o_src = 2 + L, 2 + 2 * L, 2 + 3 * L + 2 * K
    o_gain, o_mass = 16 * L + 39 * K, 16 * L + 41 * K
    o = 12 * L + 6 * max(K, 1)
    T, S = W[: 12 * L], W[12 * L: o]
    V, A, F = W[o: o + 6 * L], W[o + 6 * L: o + 12 * L], W[o + 12 * L: o + 18 * L]
    c, Ic = W[o + 18 * L: o + 18 * L + 3], W[o + 18 * L + 3: o + 18 * L + 12]
    _pose_axes(q, ints, reals, T, S)
    for idx in range(L):
        i = ints[2 + idx]
        k = ints[o_jof + i]
        p = ints[o_par + i]
        b = 6 * i
        if p < 0:
            for r in range(3):
                V[b + r] = 0.0
                V[b + 3 + r] = 0.0
                A[b + r] = 0.0
                A[b + 3 + r] = -g[r]
        else:
            bp = 6 * p
            for r in range(6):
                V[b + r] = V[bp + r]
                A[b + r] = A[bp + r]
            if k >= 0:
                gk = reals[o_gain + k]
                v = qd[ints[o_src + k]] * gk
                a = qdd[ints[o_src + k]] * gk
                sk = 6 * k
                w0, w1, w2 = _cross(V[bp], V[bp + 1], V[bp + 2], S[sk], S[sk + 1], S[sk + 2])
                x0, x1, x2 = _cross(V[bp], V[bp + 1], V[bp + 2],
                                    S[sk + 3], S[sk + 4], S[sk + 5])
                y0, y1, y2 = _cross(V[bp + 3], V[bp + 4], V[bp + 5],
                                    S[sk], S[sk + 1], S[sk + 2])
                for r in range(6):
                    V[b + r] += S[sk + r] * v
                    A[b + r] += S[sk + r] * a
                A[b] += w0 * v
                A[b + 1] += w1 * v
                A[b + 2] += w2 * v
                A[b + 3] += (x0 + y0) * v
                A[b + 4] += (x1 + y1) * v
                A[b + 5] += (x2 + y2) * v
        for r in range(6):
            F[b + r] = 0.0
        m = reals[o_mass + i]
        if m == 0.0:
            continue
        _world_body(T, i, reals, L, K, c, Ic)
        wx, wy, wz, vx, vy, vz = V[b], V[b + 1], V[b + 2], V[b + 3], V[b + 4], V[b + 5]
        ax_, ay_, az_, lx, ly, lz = A[b], A[b + 1], A[b + 2], A[b + 3], A[b + 4], A[b + 5]
        t0, t1, t2 = _cross(wx, wy, wz, c[0], c[1], c[2])
        p0, p1, p2 = m * (vx + t0), m * (vy + t1), m * (vz + t2)
        u0, u1, u2 = _cross(ax_, ay_, az_, c[0], c[1], c[2])
        f0, f1, f2 = m * (lx + u0), m * (ly + u1), m * (lz + u2)
        h0, h1, h2 = _cross(c[0], c[1], c[2], p0, p1, p2)
        h0 += Ic[0] * wx + Ic[1] * wy + Ic[2] * wz
        h1 += Ic[3] * wx + Ic[4] * wy + Ic[5] * wz
        h2 += Ic[6] * wx + Ic[7] * wy + Ic[8] * wz
        e0, e1, e2 = _cross(wx, wy, wz, p0, p1, p2)
        n0, n1, n2 = _cross(c[0], c[1], c[2], f0, f1, f2)
        r0, r1, r2 = _cross(wx, wy, wz, h0, h1, h2)
        s0, s1, s2 = _cross(vx, vy, vz, p0, p1, p2)
        F[b] = Ic[0] * ax_ + Ic[1] * ay_ + Ic[2] * az_ + n0 + r0 + s0
        F[b + 1] = Ic[3] * ax_ + Ic[4] * ay_ + Ic[5] * az_ + n1 + r1 + s1
        F[b + 2] = Ic[6] * ax_ + Ic[7] * ay_ + Ic[8] * az_ + n2 + r2 + s2
        F[b + 3], F[b + 4], F[b + 5] = f0 + e0, f1 + e1, f2 + e2
    for r in range(out.shape[0]):
        out[r] = 0.0
    for idx in range(L - 1, -1, -1):
        i = ints[2 + idx]
        k = ints[o_jof + i]
        p = ints[o_par + i]
        if k >= 0:
            tau = 0.0
            for r in range(6):
                tau += S[6 * k + r] * F[6 * i + r]
            out[ints[o_src + k]] += reals[o_gain + k] * tau
        if p >= 0:
            for r in range(6):
                F[6 * p + r] += F[6 * i + r]


@njit(cache=True)
def _rnea_rows(Q, Qd, Qdd, g, ints, reals, out, start, stop):  # pragma: no cover
    """Samples start..stop-1, with one workspace for them all (no allocation per sample)."""
    L, K = _sizes(ints)
    W = np.empty(scratch_size(L, K))
    for s in range(start, stop):
        _rnea_one(Q[s], Qd[s], Qdd[s], g, ints, reals, W, out[s])


@njit(cache=True, parallel=True)
def _rnea_batch(Q, Qd, Qdd, g, ints, reals, out, chunks):  # pragma: no cover - compiled
    n = Q.shape[0]
    step = (n + chunks - 1) // chunks
    for b in prange(chunks):
        _rnea_rows(Q, Qd, Qdd, g, ints, reals, out, b * step, min(n, (b + 1) * step))


@njit(cache=True)
def _rnea_serial(Q, Qd, Qdd, g, ints, reals, out):  # pragma: no cover - compiled
    _rnea_rows(Q, Qd, Qdd, g, ints, reals, out, 0, Q.shape[0])


#: _rnea_call's one signature, compiled (or loaded from the cache) by the first
#: InverseDynamics, after which numba refuses any other argument (a list, another dtype
#: or layout, a 2-d array) with a TypeError instead of compiling for it: Python then
#: checks nothing itself. (Not at import: a cold server start would pay for it.)
_CONTIGUOUS = numba.types.float64[::1]
_CALL_SIGNATURE = numba.types.int64(_CONTIGUOUS, _CONTIGUOUS, _CONTIGUOUS,
                                    numba.types.int64[::1], _CONTIGUOUS, _CONTIGUOUS)


@njit(cache=True)
def _rnea_call(q, qd, qdd, ints, work, out):  # pragma: no cover - compiled
    """One sample: (J,) q, q̇, q̈ -> out (J,). ``work`` is the tree's reals, gravity,
    then the workspace (scratch_size floats, overwritten), so that nothing is
    allocated and the call takes few arguments (numba's dispatch costs per argument).
    Returns 0 when done, 1 when a length is not J, 2 when a number is not finite
    (out then undefined)."""
    J = out.shape[0]
    if q.shape[0] != J or qd.shape[0] != J or qdd.shape[0] != J:
        return 1
    for j in range(J):
        if not (np.isfinite(q[j]) and np.isfinite(qd[j]) and np.isfinite(qdd[j])):
            return 2
    L, K = _sizes(ints)
    o = work.shape[0] - scratch_size(L, K)
    _rnea_one(q, qd, qdd, work[o - 3: o], ints, work[: o - 3], work[o:], out)
    return 0


@njit(cache=True)
def _crba_rows(Q, ints, reals, out, start, stop):  # pragma: no cover - compiled
    L, K = _sizes(ints)
    o_par, o_jof, o_limb, o_src = 2 + L, 2 + 2 * L, 2 + 3 * L, 2 + 3 * L + 2 * K
    o_gain, o_mass = 16 * L + 39 * K, 16 * L + 41 * K
    T = np.empty(12 * L)
    S = np.empty(6 * max(K, 1))
    IC = np.empty((L, 6, 6))
    c = np.empty(3)
    Ic = np.empty(9)
    C = np.empty((3, 3))
    MK = np.empty((max(K, 1), max(K, 1)))
    f = np.empty(6)
    for smp in range(start, stop):
        _pose_axes(Q[smp], ints, reals, T, S)
        IC[:] = 0.0
        for i in range(L):
            m = reals[o_mass + i]
            if m == 0.0:
                continue
            _world_body(T, i, reals, L, K, c, Ic)
            C[0, 0], C[0, 1], C[0, 2] = 0.0, -c[2], c[1]
            C[1, 0], C[1, 1], C[1, 2] = c[2], 0.0, -c[0]
            C[2, 0], C[2, 1], C[2, 2] = -c[1], c[0], 0.0
            for r in range(3):
                for s in range(3):
                    acc = 0.0
                    for t in range(3):
                        acc += C[r, t] * C[s, t]
                    IC[i, r, s] = Ic[3 * r + s] + m * acc
                    IC[i, r, 3 + s] = m * C[r, s]
                    IC[i, 3 + r, s] = m * C[s, r]
                IC[i, 3 + r, 3 + r] = m
        for idx in range(L - 1, -1, -1):
            i = ints[2 + idx]
            p = ints[o_par + i]
            if p >= 0:
                for r in range(6):
                    for s in range(6):
                        IC[p, r, s] += IC[i, r, s]
        MK[:] = 0.0
        for k in range(K):
            i = ints[o_limb + k]
            for r in range(6):
                acc = 0.0
                for s in range(6):
                    acc += IC[i, r, s] * S[6 * k + s]
                f[r] = acc
            j = i
            while j >= 0:
                a = ints[o_jof + j]
                if a >= 0:
                    acc = 0.0
                    for r in range(6):
                        acc += S[6 * a + r] * f[r]
                    MK[a, k] = acc
                    MK[k, a] = acc
                j = ints[o_par + j]
        M = out[smp]
        M[:] = 0.0
        for a in range(K):
            for b in range(K):
                M[ints[o_src + a], ints[o_src + b]] += \
                    reals[o_gain + a] * reals[o_gain + b] * MK[a, b]


@njit(cache=True, parallel=True)
def _crba_batch(Q, ints, reals, out, chunks):  # pragma: no cover - compiled
    n = Q.shape[0]
    step = (n + chunks - 1) // chunks
    for b in prange(chunks):
        _crba_rows(Q, ints, reals, out, b * step, min(n, (b + 1) * step))


def _chunks(n: int) -> int:
    return max(1, min(n, 4 * numba.get_num_threads()))


def rnea(tree: Tree, q: ArrayLike, qd: ArrayLike | None = None, qdd: ArrayLike | None = None,
         gravity: ArrayLike = (0.0, 0.0, -9.81)) -> Array:
    """τ (n, J) as app.dynamics.reference.rnea, compiled; batches in parallel."""
    Q, Qd, Qdd = check_states(tree, q, qd, qdd)
    g = check_gravity_vector(gravity)
    out = np.empty((len(Q), tree.free))
    ints, reals = tree.packed
    if len(Q) >= PARALLEL_FROM:
        _rnea_batch(Q, Qd, Qdd, g, ints, reals, out, _chunks(len(Q)))
    else:
        _rnea_serial(Q, Qd, Qdd, g, ints, reals, out)
    return out


def gravity_torques(tree: Tree, q: ArrayLike, gravity: ArrayLike = (0.0, 0.0, -9.81)) -> Array:
    """g(q) (n, J), compiled."""
    return rnea(tree, q, None, None, gravity)


def mass_matrix(tree: Tree, q: ArrayLike) -> Array:
    """M(q) (n, J, J) as app.dynamics.reference.mass_matrix, compiled, in parallel."""
    Q, _, _ = check_states(tree, q)
    out = np.empty((len(Q), tree.free, tree.free))
    ints, reals = tree.packed
    _crba_batch(Q, ints, reals, out, _chunks(len(Q)))
    return out


class InverseDynamics:
    """One sample at a time with the least overhead from Python (as pinocchio's
    ``rnea(model, data, q, v, a)``): the tree and gravity checked once, then each call
    takes (J,) q, q̇, q̈ and returns τ (J,). The kernel takes contiguous float64
    arrays only and checks their lengths and finiteness; anything else goes through
    :func:`rnea`'s conversions and checks (the same sentences).

    Speed (docs/dynamics.md, Speed): the kernel runs on app.dynamics.tree.merged(tree)
    (fixed limbs merged into the body that moves them) and takes six arrays: q, q̇,
    q̈, the tree's integers, its reals with gravity and a workspace held here, and τ
    (nothing else is allocated). The workspace makes a solver unsafe to share
    between native threads that call it at once (the kernel holds the GIL, so Python
    threads are safe)."""

    def __init__(self, tree: Tree, gravity: ArrayLike = (0.0, 0.0, -9.81)) -> None:
        self.tree = tree
        self.gravity = check_gravity_vector(gravity)
        lean = merged(tree)
        ints, reals = lean.packed
        self._ints = ints
        self._work = np.concatenate([reals, self.gravity,
                                     np.zeros(scratch_size(len(lean.parent), len(lean.limb)))])
        self._zero = np.zeros(tree.free)
        self._free = tree.free
        if not _rnea_call.signatures:
            _rnea_call.compile(_CALL_SIGNATURE)
            _rnea_call.disable_compile()

    def __call__(self, q: Array, qd: Array | None = None, qdd: Array | None = None) -> Array:
        out = np.empty(self._free)
        try:  # (J,) contiguous float64 arrays only (the kernel's signature), lengths checked
            code = _rnea_call(q, self._zero if qd is None else qd,
                              self._zero if qdd is None else qdd, self._ints, self._work, out)
        except TypeError:  # anything else: the checked way converts it
            code = 1
        if code:  # the checked way names what is wrong (a length, a non-finite number)
            return rnea(self.tree, q, qd, qdd, self.gravity)[0]
        return out
