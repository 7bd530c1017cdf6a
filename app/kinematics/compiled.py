"""The compiled solver: damped least squares with restarts and null-space aims, in numba.

The same LM as app.kinematics.reference (the numpy reference it is tested
against), one problem at a time in a kernel (``@njit(cache=True)``) so that a
solve does not pay numpy's per-call overhead, and batches in parallel
(``prange``). The kernels read a :class:`~app.kinematics.program.Program`
(the kinematics object keeps its own: ``Kinematics.program``) and build on
app.kinematics.kernels (forward kinematics, Jacobians, errors, the joint
limits, Cholesky). The task error and Jacobian rows are app.kinematics.goals':
per tool ``[p_target − p; rotation vector of R_target · Rᵀ]`` (m, rad, world
frame), or the first three alone for a position-only target.

:func:`warm` compiles (or loads from numba's cache) every kernel ahead of use;
the server calls it at start. The Program's own calls (forward kinematics,
Jacobians, errors, the verdict at an answer: app.kinematics.program) are
named here too, as the compiled engine's.
"""

from __future__ import annotations

import threading
import time

import numba
import numpy as np
from numba import njit, prange
from numpy.typing import ArrayLike, NDArray

from app.engine.transforms import Array
from app.kinematics.chain import FORMAT, chain_from_dict
from app.kinematics.goals import AIM_BELOW
from app.kinematics.jacobian import Kinematics, kinematics
from app.kinematics.kernels import (
    cholesky_solve,
    evaluate,
    first_bad_pose,
    jacobian_rows,
    next_uniform,
    project_into,
    seed_stream,
    verdict_at,
    work_space,
)
from app.kinematics.program import Program, Single, answer, errors, forward, forward_jacobian

__all__ = [
    "AIM_FLAT", "AIM_REACH", "AIM_STEPS", "AT_LIMIT", "PARALLEL_FROM", "Program", "Single",
    "aim", "answer", "errors", "first_bad_pose", "forward", "forward_jacobian", "numba_threads",
    "program", "solve", "warm", "warm_in_background", "warmed",
]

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


def program(kin: Kinematics) -> Program | None:
    """The :class:`Program` of a Kinematics (``kin.program``: built once, kept
    with it), or None when a tool has no chain (an assembly posed whole by
    app.engine.pose)."""
    return kin.program


# -- kernels: damped least squares -------------------------------------------------------
@njit(cache=True)
def _lm(q, prog, bounds, gp, gR, pose, max_iter, tol_p, tol_o, W):
    """Damped least squares from q (J,) in place, as app.kinematics.reference.lm_runs on one
    run: returns (cost, position error, orientation error, iterations).

    W is the work space of :func:`work_space`. λ starts at 1e-2 times the squared
    error (within [1e-9, 1e-2]), ×0.3 on a kept step, ×5 on a refused one; the
    run stops once within 1 % of the tolerances, or stuck (λ > 1e6, or a kept
    step that gains less than one part in a million), or after max_iter steps.
    """
    M, ax, pt, jac, e, R, w, jac2, e2, A, b, x, qn = W
    J = len(q)
    m = len(e)
    project_into(q, bounds)
    cost, pos, ori = evaluate(q, prog, gp, gR, pose, M, ax, pt, jac, e, R, w)
    lam = min(max(1e-2 * cost, 1e-9), 1e-2)
    it = 0
    cn, pn, on = 0.0, 0.0, 0.0
    while it < max_iter and not (pos <= tol_p * AIM_BELOW and ori <= tol_o * AIM_BELOW):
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
        if cholesky_solve(A, b, x):
            for i in range(J):
                qn[i] = q[i] + x[i]
            project_into(qn, bounds)
            cn, pn, on = evaluate(qn, prog, gp, gR, pose, M, ax, pt, jac2, e2, R, w, False)
            better = cn < cost
        else:
            better = False
        if better:  # M, ax, pt are the kept step's: its Jacobian from them
            stalled = cost - cn < 1e-6 * cost
            q[:] = qn
            jacobian_rows(prog, M, ax, pt, 6 if pose else 3, jac)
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
    if pos <= tol_p * AIM_BELOW and ori <= tol_o * AIM_BELOW:
        return cost, pos, ori, iters, used
    state = np.empty(1, dtype=np.uint64)
    seed_stream(seed, i, state)
    while used < restarts:
        for j in range(J):
            lo, hi = bounds[5, j], bounds[6, j]
            trial[j] = lo + (hi - lo) * next_uniform(state)
        used += 1
        c, p, o, it = _lm(trial, prog, bounds, gp, gR, pose, max_iter, tol_p, tol_o, W)
        iters += it
        if c < cost:
            cost, pos, ori = c, p, o
            q[:] = trial
        if p <= tol_p * AIM_BELOW and o <= tol_o * AIM_BELOW:
            break
    return cost, pos, ori, iters, used


@njit(cache=True)
def _solve_serial(Q0, prog, bounds, GP, GR, pose, restarts, seed_iter, max_iter, tol_p, tol_o, seed,
                  Q, out, counts):
    """:func:`_solve_one` for each problem n on this thread: answers Q (N, J),
    out (N, 5) cost, errors, manipulability and condition number at the answer
    (:func:`verdict_at`), counts (N, 2) iterations and random starts."""
    J = Q0.shape[1]
    m = GP.shape[1] * (6 if pose else 3)
    W = work_space(prog, J, m)
    verdict = np.empty(4)
    for n in range(len(Q0)):
        c, p, o, it, used = _solve_one(Q0[n], prog, bounds, GP[n], GR[n], pose, restarts,
                                       seed_iter, max_iter, tol_p, tol_o, seed, n, W, Q[n])
        verdict_at(Q[n], prog, GP[n], GR[n], pose, verdict)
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
        W = work_space(prog, J, m)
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
    if not cholesky_solve(S, rhs, mu):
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
    M, ax, pt, jac, e, R, w, jac2, e2, x = W.M, W.ax, W.pt, W.jac, W.e, W.R, W.w, W.jac2, W.e2, W.x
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
    evaluate(q, prog, gp, gR, pose, M, ax, pt, jac, e, R, w)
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
            _, p2, o2 = evaluate(trial, prog, gp, gR, pose, M, ax, pt, jac2, e2, R, w)
            if p2 <= tol_p * AIM_BELOW and o2 <= tol_o * AIM_BELOW:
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
    W = work_space(prog, J, m)
    for t in range(len(rows)):
        n = rows[t]
        _aim_one(Q[n], prog, bounds, GP[n], GR[n], pose, values, weights, tol_p, tol_o, W,
                 info[n])



# -- Python side ---------------------------------------------------------------------------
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
