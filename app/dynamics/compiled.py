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

from app.dynamics.tree import Array, Tree, check_gravity_vector, check_states

#: Batches below this size run on the calling thread (no thread start-up).
PARALLEL_FROM = 64


@njit(cache=True, inline="always")
def _cross(a0: float, a1: float, a2: float, b0: float, b1: float, b2: float
           ) -> tuple[float, float, float]:
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


# The tree travels as two flat arrays (few arguments: a numba call costs per argument):
# ints  = [L, K, order (L), parent (L), joint_of (L), limb (K), kind (K), source (K)]
# reals = [attach (16 L), swing (16 K), fold (16 K), point (3 K), axis (3 K), datum (K),
#          gain (K), offset (K), mass (L), com (3 L), inertia (9 L)]


@njit(cache=True, inline="always")
def _sizes(ints):  # pragma: no cover - compiled
    return ints[0], ints[1]


@njit(cache=True)
def _pose_axes(q, ints, reals, T, S):  # pragma: no cover - compiled
    """World transforms T (L, 4, 4) and motion axes S (K, 6) of one sample q (J,)."""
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
        if p < 0:
            for r in range(3):
                for c in range(4):
                    x = reals[a0 + 4 * r + c]
                    if k >= 0:
                        x += al * reals[s0 + 4 * r + c] + be * reals[f0 + 4 * r + c]
                    T[i, r, c] = x
        else:
            for r in range(3):
                for c in range(4):
                    acc = T[p, r, 3] if c == 3 else 0.0
                    for t in range(3):
                        x = reals[a0 + 4 * t + c]
                        if k >= 0:
                            x += al * reals[s0 + 4 * t + c] + be * reals[f0 + 4 * t + c]
                        acc += T[p, r, t] * x
                    T[i, r, c] = acc
        T[i, 3, 0] = 0.0
        T[i, 3, 1] = 0.0
        T[i, 3, 2] = 0.0
        T[i, 3, 3] = 1.0
        if k >= 0 and p >= 0:
            v0, v1, v2 = reals[o_ax + 3 * k], reals[o_ax + 3 * k + 1], reals[o_ax + 3 * k + 2]
            ax0 = T[p, 0, 0] * v0 + T[p, 0, 1] * v1 + T[p, 0, 2] * v2
            ax1 = T[p, 1, 0] * v0 + T[p, 1, 1] * v1 + T[p, 1, 2] * v2
            ax2 = T[p, 2, 0] * v0 + T[p, 2, 1] * v1 + T[p, 2, 2] * v2
            if ints[o_kind + k] == 0:
                w0, w1, w2 = reals[o_pt + 3 * k], reals[o_pt + 3 * k + 1], reals[o_pt + 3 * k + 2]
                pt0 = T[p, 0, 0] * w0 + T[p, 0, 1] * w1 + T[p, 0, 2] * w2 + T[p, 0, 3]
                pt1 = T[p, 1, 0] * w0 + T[p, 1, 1] * w1 + T[p, 1, 2] * w2 + T[p, 1, 3]
                pt2 = T[p, 2, 0] * w0 + T[p, 2, 1] * w1 + T[p, 2, 2] * w2 + T[p, 2, 3]
                m0, m1, m2 = _cross(pt0, pt1, pt2, ax0, ax1, ax2)
                S[k, 0], S[k, 1], S[k, 2] = ax0, ax1, ax2
                S[k, 3], S[k, 4], S[k, 5] = m0, m1, m2
            else:
                S[k, 0], S[k, 1], S[k, 2] = 0.0, 0.0, 0.0
                S[k, 3], S[k, 4], S[k, 5] = ax0, ax1, ax2


@njit(cache=True)
def _world_body(T, i, reals, L, K, c, Ic):  # pragma: no cover - compiled
    """Limb i's centre c (3,) and inertia Ic (3, 3) in world coordinates."""
    o_com = 16 * L + 41 * K + L + 3 * i
    o_in = 16 * L + 41 * K + 4 * L + 9 * i
    for r in range(3):
        c[r] = T[i, r, 0] * reals[o_com] + T[i, r, 1] * reals[o_com + 1] \
            + T[i, r, 2] * reals[o_com + 2] + T[i, r, 3]
    for r in range(3):
        for s in range(3):
            acc = 0.0
            for a in range(3):
                ra = T[i, r, a]
                if ra == 0.0:
                    continue
                for b in range(3):
                    acc += ra * reals[o_in + 3 * a + b] * T[i, s, b]
            Ic[r, s] = acc


@njit(cache=True)
def _rnea_one(q, qd, qdd, g, ints, reals, T, S, V, A, F, c, Ic, out):  # pragma: no cover
    L, K = _sizes(ints)
    o_par, o_jof, o_src = 2 + L, 2 + 2 * L, 2 + 3 * L + 2 * K
    o_gain, o_mass = 16 * L + 39 * K, 16 * L + 41 * K
    _pose_axes(q, ints, reals, T, S)
    for idx in range(L):
        i = ints[2 + idx]
        k = ints[o_jof + i]
        p = ints[o_par + i]
        if p < 0:
            for r in range(3):
                V[i, r] = 0.0
                V[i, 3 + r] = 0.0
                A[i, r] = 0.0
                A[i, 3 + r] = -g[r]
        else:
            for r in range(6):
                V[i, r] = V[p, r]
                A[i, r] = A[p, r]
            if k >= 0:
                gk = reals[o_gain + k]
                v = qd[ints[o_src + k]] * gk
                a = qdd[ints[o_src + k]] * gk
                w0, w1, w2 = _cross(V[p, 0], V[p, 1], V[p, 2], S[k, 0], S[k, 1], S[k, 2])
                x0, x1, x2 = _cross(V[p, 0], V[p, 1], V[p, 2], S[k, 3], S[k, 4], S[k, 5])
                y0, y1, y2 = _cross(V[p, 3], V[p, 4], V[p, 5], S[k, 0], S[k, 1], S[k, 2])
                for r in range(6):
                    V[i, r] += S[k, r] * v
                    A[i, r] += S[k, r] * a
                A[i, 0] += w0 * v
                A[i, 1] += w1 * v
                A[i, 2] += w2 * v
                A[i, 3] += (x0 + y0) * v
                A[i, 4] += (x1 + y1) * v
                A[i, 5] += (x2 + y2) * v
        for r in range(6):
            F[i, r] = 0.0
        m = reals[o_mass + i]
        if m == 0.0:
            continue
        _world_body(T, i, reals, L, K, c, Ic)
        wx, wy, wz, vx, vy, vz = V[i, 0], V[i, 1], V[i, 2], V[i, 3], V[i, 4], V[i, 5]
        ax_, ay_, az_, lx, ly, lz = A[i, 0], A[i, 1], A[i, 2], A[i, 3], A[i, 4], A[i, 5]
        t0, t1, t2 = _cross(wx, wy, wz, c[0], c[1], c[2])
        p0, p1, p2 = m * (vx + t0), m * (vy + t1), m * (vz + t2)
        u0, u1, u2 = _cross(ax_, ay_, az_, c[0], c[1], c[2])
        f0, f1, f2 = m * (lx + u0), m * (ly + u1), m * (lz + u2)
        h0, h1, h2 = _cross(c[0], c[1], c[2], p0, p1, p2)
        h0 += Ic[0, 0] * wx + Ic[0, 1] * wy + Ic[0, 2] * wz
        h1 += Ic[1, 0] * wx + Ic[1, 1] * wy + Ic[1, 2] * wz
        h2 += Ic[2, 0] * wx + Ic[2, 1] * wy + Ic[2, 2] * wz
        e0, e1, e2 = _cross(wx, wy, wz, p0, p1, p2)
        n0, n1, n2 = _cross(c[0], c[1], c[2], f0, f1, f2)
        r0, r1, r2 = _cross(wx, wy, wz, h0, h1, h2)
        s0, s1, s2 = _cross(vx, vy, vz, p0, p1, p2)
        F[i, 0] = Ic[0, 0] * ax_ + Ic[0, 1] * ay_ + Ic[0, 2] * az_ + n0 + r0 + s0
        F[i, 1] = Ic[1, 0] * ax_ + Ic[1, 1] * ay_ + Ic[1, 2] * az_ + n1 + r1 + s1
        F[i, 2] = Ic[2, 0] * ax_ + Ic[2, 1] * ay_ + Ic[2, 2] * az_ + n2 + r2 + s2
        F[i, 3], F[i, 4], F[i, 5] = f0 + e0, f1 + e1, f2 + e2
    for r in range(out.shape[0]):
        out[r] = 0.0
    for idx in range(L - 1, -1, -1):
        i = ints[2 + idx]
        k = ints[o_jof + i]
        p = ints[o_par + i]
        if k >= 0:
            tau = 0.0
            for r in range(6):
                tau += S[k, r] * F[i, r]
            out[ints[o_src + k]] += reals[o_gain + k] * tau
        if p >= 0:
            for r in range(6):
                F[p, r] += F[i, r]


@njit(cache=True)
def _rnea_rows(Q, Qd, Qdd, g, ints, reals, out, start, stop):  # pragma: no cover
    """Samples start..stop-1, with one workspace for them all (no allocation per sample)."""
    L, K = _sizes(ints)
    T = np.empty((L, 4, 4))
    S = np.empty((max(K, 1), 6))
    V = np.empty((L, 6))
    A = np.empty((L, 6))
    F = np.empty((L, 6))
    c = np.empty(3)
    Ic = np.empty((3, 3))
    for s in range(start, stop):
        _rnea_one(Q[s], Qd[s], Qdd[s], g, ints, reals, T, S, V, A, F, c, Ic, out[s])


@njit(cache=True, parallel=True)
def _rnea_batch(Q, Qd, Qdd, g, ints, reals, out, chunks):  # pragma: no cover - compiled
    n = Q.shape[0]
    step = (n + chunks - 1) // chunks
    for b in prange(chunks):
        _rnea_rows(Q, Qd, Qdd, g, ints, reals, out, b * step, min(n, (b + 1) * step))


@njit(cache=True)
def _rnea_serial(Q, Qd, Qdd, g, ints, reals, out):  # pragma: no cover - compiled
    _rnea_rows(Q, Qd, Qdd, g, ints, reals, out, 0, Q.shape[0])


@njit(cache=True)
def _rnea_single(q, qd, qdd, ints, reals, out):  # pragma: no cover - compiled
    """One sample (J,) arrays, gravity the last 3 reals; False (nothing computed) when
    a number is not finite."""
    for x in (q, qd, qdd):
        for v in x:
            if not np.isfinite(v):
                return False
    L, K = _sizes(ints)
    n = reals.shape[0]
    _rnea_one(q, qd, qdd, reals[n - 3:], ints, reals[: n - 3], np.empty((L, 4, 4)),
              np.empty((max(K, 1), 6)), np.empty((L, 6)), np.empty((L, 6)), np.empty((L, 6)),
              np.empty(3), np.empty((3, 3)), out)
    return True


@njit(cache=True)
def _crba_rows(Q, ints, reals, out, start, stop):  # pragma: no cover - compiled
    L, K = _sizes(ints)
    o_par, o_jof, o_limb, o_src = 2 + L, 2 + 2 * L, 2 + 3 * L, 2 + 3 * L + 2 * K
    o_gain, o_mass = 16 * L + 39 * K, 16 * L + 41 * K
    T = np.empty((L, 4, 4))
    S = np.empty((max(K, 1), 6))
    IC = np.empty((L, 6, 6))
    c = np.empty(3)
    Ic = np.empty((3, 3))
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
                    IC[i, r, s] = Ic[r, s] + m * acc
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
                    acc += IC[i, r, s] * S[k, s]
                f[r] = acc
            j = i
            while j >= 0:
                a = ints[o_jof + j]
                if a >= 0:
                    acc = 0.0
                    for r in range(6):
                        acc += S[a, r] * f[r]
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
    takes (J,) q, q̇, q̈ and returns τ (J,). Shapes are checked, finiteness inside the
    kernel; anything else goes through :func:`rnea`'s conversions."""

    def __init__(self, tree: Tree, gravity: ArrayLike = (0.0, 0.0, -9.81)) -> None:
        self.tree = tree
        self.gravity = check_gravity_vector(gravity)
        ints, reals = tree.packed
        self._ints, self._reals = ints, np.concatenate([reals, self.gravity])
        self._zero = np.zeros(tree.free)
        self._shape = (tree.free,)

    def __call__(self, q: Array, qd: Array | None = None, qdd: Array | None = None) -> Array:
        qd = self._zero if qd is None else qd
        qdd = self._zero if qdd is None else qdd
        try:
            fits = q.shape == qd.shape == qdd.shape == self._shape
        except AttributeError:  # not arrays
            fits = False
        if not fits:
            return rnea(self.tree, q, qd, qdd, self.gravity)[0]
        out = np.empty(self._shape)
        try:
            done = _rnea_single(q, qd, qdd, self._ints, self._reals, out)
        except TypeError:  # an array numba cannot take (complex, object): the checked way
            return rnea(self.tree, q, qd, qdd, self.gravity)[0]
        if not done:
            check_states(self.tree, q, qd, qdd)  # names the non-finite input
        return out
