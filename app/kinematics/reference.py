"""The numpy reference solver: vectorised over N problems solved together.

Two methods (book 9.3.3 and 9.4):

- ``"lm"``: damped least squares (Levenberg–Marquardt). Each step solves
  ``(JᵀJ + λI) δq = Jᵀe``; a step that lowers the error is kept and λ shrinks,
  one that does not is refused and λ grows. Every step is put back within
  the joint limits (app.kinematics.joints.JointBounds.project). A problem
  that stops improving (λ huge, or the error no longer falling) restarts from
  new random joint values within limits (:func:`multi_start`).
- ``"approx"``: the book's successive approximation (9.4): every axis is nudged
  the way the sign of its Jacobian column against the error says (an axis
  that has just turned its sign stays put); an improving set of nudges is
  kept, and when nothing improves the nudges are halved.

The error e and the stacked Jacobian rows are app.kinematics.goals'. A
redundant arm's aim is pursued by :func:`null_space_walk`. The compiled
engine (app.kinematics.compiled) runs the same LM and is tested against this
one; app.kinematics.solvers wraps both as strategies.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from app.engine.transforms import Array
from app.kinematics.goals import AIM_BELOW, Goal, reached, task_errors, task_rows
from app.kinematics.jacobian import Kinematics
from app.kinematics.problem import Aim

#: Random restarts allowed per problem before giving up (``restarts=None``).
RESTARTS = 200
#: At most FAN starts of one problem run side by side, about FAN_BUDGET in all
#: once few problems are left; a seed runs alone for PATIENCE iterations first,
#: and gets PATIENCE more beside the random starts before one of their answers
#: is taken instead of its own.
FAN, FAN_BUDGET, PATIENCE = 16, 64, 8
#: A seed this far from its target (metres, radians) skips running alone first.
NEAR = (0.1, 0.5)
#: LM's damping starts at this times the squared error (at most this, at least
#: 1e-9): a start near its target takes nearly Gauss-Newton steps.
LM_DAMPING = 1e-2
#: LM iterations per start, and successive-approximation iterations per start.
LM_ITERATIONS = 30
APPROX_ITERATIONS = 4000
#: Successive approximation: a nudge that keeps its sign grows by this factor (up to 0.1).
GROW = 1.2


def _stop_groups(
    active: NDArray[np.bool_],
    pos: Array,
    ori: Array,
    iters: NDArray[np.int64],
    fan: int,
    lead: bool,
) -> None:
    """Runs come in groups of ``fan`` starts of one problem; a group stops once
    one of its runs has reached the target, except that a leading run (the
    caller's seed, first in its group) is given ``PATIENCE`` iterations to
    finish first, so that a near seed's own answer is kept: meanwhile only
    the seed goes on (the random start that reached is the answer if it does not)."""
    if fan == 1:
        return
    got = reached(pos, ori, AIM_BELOW).reshape(-1, fan)
    act, it = active.reshape(-1, fan), iters.reshape(-1, fan)
    stop = got.any(axis=1)
    if lead:
        act[stop, 1:] = False
        stop &= got[:, 0] | ~act[:, 0] | (it[:, 0] >= PATIENCE)
    act[stop] = False


def state_at(kin: Kinematics, goal: Goal, q: Array) -> Array:
    """Forward kinematics and the Jacobian at q (n, J), packed one row a run:
    ``[q | e | J's rows | position error, orientation error, cost]`` (n, W),
    so that kept steps are copied in one assignment."""
    T, jac = kin.forward_jacobian(q, check=False)
    e, pos, ori = task_errors(T, goal)
    cost = np.einsum("ni,ni->n", e, e)
    n = len(q)
    return np.concatenate(
        [q, e, task_rows(jac, goal).reshape(n, -1), pos[:, None], ori[:, None], cost[:, None]],
        axis=1,
    )


def unpack_state(S: Array, dof: int) -> tuple[Array, ...]:
    """Views of a packed state (n, W): q, e, the Jacobian (n, m, J), position
    and orientation errors and the cost."""
    n = len(S)
    m = (S.shape[1] - dof - 3) // (dof + 1)
    jac = S[:, dof + m : -3].reshape(n, m, dof)
    return S[:, :dof], S[:, dof : dof + m], jac, S[:, -3], S[:, -2], S[:, -1]


def lm_runs(
    kin: Kinematics,
    goal: Goal,
    q: Array,
    max_iter: int,
    fan: int = 1,
    lead: bool = False,
    start: Array | None = None,
) -> tuple[Array, NDArray[np.int64]]:
    """Damped least squares on n runs from q (n, J): the :func:`state_at` where
    each run ended (n, W) and its iterations (n,).

    The damping λ starts at ``LM_DAMPING`` times the squared error (capped
    at ``LM_DAMPING``), is multiplied by 0.3 when a step is kept and by 5 when
    it is refused. A run leaves the active set once reached (to 1 % of the
    tolerance) or stuck (damping above 1e6, or a kept step that lowers the cost by less than
    one part in a million); groups of ``fan`` runs stop as :func:`_stop_groups` says.
    While every run is active they are worked on whole (no copies of rows).
    ``start`` is the :func:`state_at` at q when the caller already has it
    (worked on in place).
    """
    S = state_at(kin, goal, kin.bounds.project(q)) if start is None else start
    n, J = q.shape
    q, e, jac, pos, ori, cost = unpack_state(S, J)
    lam = np.clip(LM_DAMPING * cost, 1e-9, LM_DAMPING)
    iters = np.zeros(n, dtype=np.int64)
    active = ~reached(pos, ori, AIM_BELOW)
    eye = np.eye(J)
    for _ in range(max_iter):
        idx = np.flatnonzero(active)
        if not idx.size:
            break
        whole = idx.size == n
        rows = slice(None) if whole else idx
        Jr = jac[rows]
        Jt = np.swapaxes(Jr, -1, -2)
        A = Jt @ Jr
        A += lam[rows, None, None] * eye
        step = np.linalg.solve(A, Jt @ e[rows, :, None])[..., 0]
        new = state_at(kin, goal if whole else goal.take(idx), kin.bounds.project(q[rows] + step))
        before = cost[rows]
        better = new[:, -1] < before
        stalled = better & (before - new[:, -1] < 1e-6 * before)
        S[idx[better]] = new[better]
        lam[rows] *= np.where(better, 0.3, 5.0)
        np.maximum(lam, 1e-9, out=lam)
        iters[rows] += 1
        got = reached(pos[rows], ori[rows], AIM_BELOW)
        active[rows] = ~(got | (lam[rows] > 1e6) | stalled)
        _stop_groups(active, pos, ori, iters, fan, lead)
    return S, iters


def approx_runs(
    kin: Kinematics,
    goal: Goal,
    q: Array,
    max_iter: int,
    fan: int = 1,
    lead: bool = False,
    start: Array | None = None,
) -> tuple[Array, NDArray[np.int64]]:
    """The book's successive approximation on n problems: (state, iterations),
    as :func:`lm_runs`.

    Each axis has its own nudge, 0.1 (rad or m) at first. The sign of
    ``Jᵢ · e`` says which way axis i should go; an axis whose sign has just
    turned over stays where it is and its nudge halves (it overshot), one that
    keeps its sign grows its nudge by ``GROW`` (up to 0.1). The nudges are then
    applied together and the error measured: when it has not fallen, the move is
    refused and every nudge halves. A problem stops once reached, or when every
    nudge is below 1e-14. ``start`` as for :func:`lm_runs`.
    """
    S = state_at(kin, goal, kin.bounds.project(q)) if start is None else start
    q, e, jac, pos, ori, cost = unpack_state(S, kin.dof)
    nudge = np.full(q.shape, 0.1)
    last = np.zeros(q.shape)
    iters = np.zeros(len(q), dtype=np.int64)
    active = ~reached(pos, ori, AIM_BELOW)
    for _ in range(max_iter):
        idx = np.flatnonzero(active)
        if not idx.size:
            break
        slope = np.einsum("nij,ni->nj", jac[idx], e[idx])  # d(cost)/dq = -2 slope
        big = np.abs(slope) > 1e-12 * np.abs(slope).max(axis=1, keepdims=True)
        sign = np.where(big, np.sign(slope), 0.0)
        turned = sign * last[idx] < 0
        size = np.where(
            turned,
            nudge[idx] / 2,
            np.where(sign * last[idx] > 0, np.minimum(nudge[idx] * GROW, 0.1), nudge[idx]),
        )
        sign = np.where(turned, 0.0, sign)
        qn = kin.bounds.project(q[idx] + size * sign)
        Tn, jn = kin.forward_jacobian(qn, check=False)
        en, pn, on = task_errors(Tn, goal.take(idx))
        cn = np.einsum("ni,ni->n", en, en)
        better = cn < cost[idx]
        kept = idx[better]
        q[kept], e[kept], jac[kept] = qn[better], en[better], task_rows(jn, goal.take(idx))[better]
        pos[kept], ori[kept], cost[kept] = pn[better], on[better], cn[better]
        nudge[idx] = np.where(better[:, None], size, nudge[idx] / 2)
        last[idx] = np.where(better[:, None], sign, 0.0)
        iters[idx] += 1
        done = reached(pos[idx], ori[idx], AIM_BELOW) | (nudge[idx].max(axis=1) < 1e-14)
        active[idx] = ~done
        _stop_groups(active, pos, ori, iters, fan, lead)
    return S, iters


def null_space_walk(
    kin: Kinematics, goal: Goal, q: Array, aim: Aim, iterations: int = 200
) -> Array:
    """Pursue ``aim`` in the task's null space, keeping the task (n problems).

    Each step is the least-squares task correction ``J⁺e`` plus the null-space
    move ``Z z`` that minimises the aim at the corrected point (Z spans the
    null space of J), its length capped at 0.2; stops when the step is below 1e-12.
    """
    W = aim.weights
    active = np.ones(len(q), dtype=bool)
    for _ in range(iterations):
        idx = np.flatnonzero(active)
        if not idx.size:
            break
        T, jac = kin.forward_jacobian(q[idx], check=False)
        e = task_errors(T, goal.take(idx))[0]
        jac = task_rows(jac, goal.take(idx))
        U, s, Vh = np.linalg.svd(jac, full_matrices=True)
        rank = s > 1e-9 * s[:, :1]
        inv = np.where(rank, 1.0 / np.where(rank, s, 1.0), 0.0)
        r = s.shape[1]
        task = np.einsum("nkj,nk->nj", Vh[:, :r], inv * np.einsum("nmk,nm->nk", U[..., :r], e))
        null = np.ones((len(idx), kin.dof), dtype=bool)
        null[:, :r] = ~rank
        Z = np.swapaxes(Vh, -1, -2) * null[:, None, :]  # (n, J, J), null-space columns
        ZW = np.swapaxes(Z, -1, -2) * W
        gap = q[idx] + task - aim.values
        z = -np.einsum("nij,nj->ni", np.linalg.pinv(ZW @ Z), np.einsum("nij,nj->ni", ZW, gap))
        move = np.einsum("nij,nj->ni", Z, z)
        size = np.linalg.norm(move, axis=1, keepdims=True)
        move *= np.minimum(1.0, 0.2 / np.maximum(size, 1e-300))
        step = task + move
        q[idx] = kin.bounds.project(q[idx] + step)
        active[idx] = np.linalg.norm(step, axis=1) > 1e-12
    return q


# -- driver ------------------------------------------------------------------------

#: The methods: each a function over runs and its iterations per start.
METHODS = {"lm": (lm_runs, LM_ITERATIONS), "approx": (approx_runs, APPROX_ITERATIONS)}


def multi_start(
    kin: Kinematics,
    goal: Goal,
    q0: Array,
    *,
    method: str,
    restarts: int,
    rng: np.random.Generator | int | None,
) -> tuple[Array, NDArray[np.int64], NDArray[np.int64]]:
    """Run ``method`` on every problem from q0 (n, J), restarting the
    unfinished ones from random joint values until each has had ``restarts``
    fresh starts: (the :func:`state_at` at the best q (n, W), iterations,
    restarts used). ``rng`` (a generator, or its seed) is only made into a
    generator once random starts are drawn.

    Each seed first runs alone for ``PATIENCE`` iterations (a near seed, as
    when a handle is dragged, is done by then), unless every seed is farther
    than ``NEAR`` from its target. Then starts run side by side:
    while few problems are left, each gets up to ``FAN`` starts at once in one
    batched solve (first its seed, carried on, beside random ones: the seed's
    answer is kept when it reaches the target), so a hard target costs about
    one start's time, not several.
    """
    runs, max_iter = METHODS[method]
    n = len(q0)
    best_cost = np.full(n, np.inf)
    iterations = np.zeros(n, dtype=np.int64)
    used = np.zeros(n, dtype=np.int64)
    pending = np.arange(n)
    seeds = state_at(kin, goal, kin.bounds.project(q0))
    best = seeds.copy()
    best_q = best[:, : kin.dof]
    pos, ori = seeds[:, -3], seeds[:, -2]
    first = 1 if np.all((pos > NEAR[0]) | (ori > NEAR[1])) else 0
    for phase in itertools.count(first):
        # 0: each seed alone for PATIENCE iterations (a near seed is done by then);
        # 1: the seeds go on beside random starts; 2 on: random starts only.
        lead = phase < 2
        fan = 1 if phase == 0 else int(np.clip(FAN_BUDGET // len(pending), 1, FAN))
        fan = int(min(fan, lead + restarts - used[pending].max()))
        # a seed gets twice the iterations of a random start, over phases 0 and 1
        budget = (PATIENCE, 2 * max_iter - PATIENCE * (first == 0), max_iter)[min(phase, 2)]
        start = seeds if phase == 0 else None  # every seed, as it is
        if fan == 1 and lead:  # the seeds alone
            starts = (best_q if phase > first else q0)[pending]
        else:
            rng = np.random.default_rng(rng)
            starts = kin.bounds.random(len(pending) * fan, rng)
        if lead and fan > 1:
            starts.reshape(len(pending), fan, -1)[:, 0] = (
                best_q[pending] if phase > first else q0[pending]
            )
        used[pending] += fan - lead
        rows = np.repeat(pending, fan)
        S, it = runs(kin, goal.take(rows), starts, budget, fan, lead, start)
        pos, ori, cost = S[:, -3], S[:, -2], S[:, -1]
        got = reached(pos, ori, AIM_BELOW).reshape(-1, fan)
        pick = np.argmin(cost.reshape(-1, fan), axis=1)
        if lead:
            pick = np.where(got[:, 0], 0, pick)
        pick += np.arange(len(pending)) * fan
        better = (cost[pick] < best_cost[pending]) | (lead & got[:, 0])
        best[pending[better]], best_cost[pending[better]] = S[pick][better], cost[pick][better]
        iterations[pending] += it.reshape(-1, fan).max(axis=1)
        pending = pending[~got.any(axis=1) & ((used[pending] < restarts) | (phase == 0))]
        if not pending.size:
            break
    return best, iterations, used


def check_at(kin: Kinematics, goal: Goal, q: Array) -> tuple[NDArray[np.bool_], Array, Array]:
    """The verdict of forward kinematics at q (n, J): success, position and orientation errors."""
    _, pos, ori = task_errors(kin.forward(q, check=False), goal)
    return reached(pos, ori), pos, ori
