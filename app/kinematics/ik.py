"""Inverse kinematics of chains and assemblies (book 9.3.3 and 9.4).

Two methods, both batched over N problems solved together:

- ``"lm"``: damped least squares (Levenberg–Marquardt). Each step solves
  ``(JᵀJ + λI) δq = Jᵀe``; a step that lowers the error is kept and λ shrinks,
  one that does not is refused and λ grows. Every step is put back within
  the joint limits (clipped; joints that can make a full turn are turned by
  2 pi instead). A problem that stops improving (λ huge, or the error no
  longer falling) restarts from new random joint values within limits.
- ``"approx"``: the book's successive approximation (9.4): every axis is nudged
  the way the sign of its Jacobian column against the error says (an axis
  that has just turned its sign stays put); an improving set of nudges is
  kept, and when nothing improves the nudges are halved.

The error e stacks, for each tool, the position error ``p_target − p``
(metres) and, for a full pose, the rotation vector of ``R_target · Rᵀ``
(radians, world frame). An answer is reported as a success only after it is
checked by forward kinematics: every tool within ``TOL.ik_position`` metres
and ``TOL.ik_orientation`` radians. Otherwise ``success`` is false and the
closest configuration found is returned with how far off it is.

For a redundant arm a secondary :class:`Aim` (keep joints near values: the
current pose, or one axis near zero) is pursued once the target is reached,
by projected steps that stay within the limits and on the target, to a local
optimum; the answer's ``aim`` (:func:`aim_report`) says how it went. Several
tools (the feet of a hexapod) are solved at once by stacking their errors and
Jacobians.

Two engines (``engine=``): the compiled one (app.kinematics.compiled, numba;
parallel batches), used for "lm" wherever every tool is on a chain, and the
numpy one below, the vectorised reference it is tested against.

Where the arm has a closed form (app.kinematics.analytic: six axes with a
spherical wrist, planar arms and SCARA, gantries), :func:`solve_ik` and
:func:`solve_ik_batch` answer with it first and seed LM with it otherwise.
"""

from __future__ import annotations

import itertools
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.engine.rotations import rotation_vector
from app.engine.tolerances import TOL
from app.engine.transforms import Array, check_transform
from app.kinematics import compiled
from app.kinematics.chain import Chain
from app.kinematics.jacobian import (
    SINGULAR_CONDITION,
    Kinematics,
    ToolSpec,
    dexterity_of,
    kinematics,
)

METHODS = ("lm", "approx")
#: "compiled": LM in numba (app.kinematics.compiled); "numpy": the vectorised
#: reference below; "auto": compiled where the kinematics compile (every tool
#: on a chain) and the method is "lm", else numpy.
ENGINES = ("auto", "compiled", "numpy")
#: An aim counts as met when every aimed joint is this near its wanted value (rad or m).
AIM_MET = 1e-6
#: Random restarts allowed per problem before giving up (``restarts=None``):
#: RESTARTS on the numpy engine, COMPILED_RESTARTS on the compiled one, whose
#: starts are half as long (START_ITERATIONS): about the same steps in all.
RESTARTS, COMPILED_RESTARTS = 200, 400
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
#: The compiled engine's runs: a seed with random starts behind it runs
#: SEED_ITERATIONS steps and each random start START_ITERATIONS (a start that
#: has not converged by then seldom does, and a fresh one costs less; see
#: bench.kinematics); a seed alone (restarts=0, a dragged handle) 2·LM_ITERATIONS.
SEED_ITERATIONS, START_ITERATIONS = 20, 15
#: Iterations stop once the error is this fraction of the success tolerance.
_AIM_BELOW = 1e-2
#: Where a joint has no limits, random starts are drawn from +-pi rad or +-1 m.
_FREE_SPAN = {False: np.pi, True: 1.0}
#: Successive approximation: a nudge that keeps its sign grows by this factor (up to 0.1).
GROW = 1.2
#: Two solutions are the same when no joint differs by more than this.
SAME_SOLUTION = 1e-4


@dataclass(frozen=True)
class Aim:
    """A secondary aim for redundant arms: minimise ``½ Σ w (q − values)²``
    in the null space of the task. values, weights : (J,)."""

    values: Array
    weights: Array


def stay_near(q: ArrayLike) -> Aim:
    """Keep every joint as near as possible to ``q`` (e.g. the current pose)."""
    q = np.asarray(q, dtype=np.float64)
    return Aim(q, np.ones_like(q))


def keep_joint(model: Chain | Assembly, joint: str, value: float = 0.0) -> Aim:
    """Keep one joint (by name) near ``value`` while the others do the task."""
    names = model.joint_names
    if joint not in names:
        raise ModelError(f"aim: there is no joint '{joint}' (joints: {', '.join(names)})")
    w = np.array([n == joint for n in names], dtype=np.float64)
    return Aim(w * value, w)


@dataclass(frozen=True)
class IKResult:
    """One inverse-kinematics answer, checked by forward kinematics.

    q : (J,) the solution, or the closest configuration found when
    ``success`` is false; position_error (m) and orientation_error (rad, None
    for a position-only target) are the worst over the tools; manipulability
    and singular describe the Jacobian at q; iterations counts the steps of
    the longest run, restarts the random starts tried (beside or after the
    seed); solutions : every distinct solution found (when asked for all),
    nearest the seed first; aim : how a null-space aim went (:func:`aim_report`),
    None when none was asked for.
    """

    success: bool
    q: Array
    joint_names: tuple[str, ...]
    position_error: float
    orientation_error: float | None
    iterations: int
    restarts: int
    manipulability: float
    singular: bool
    solutions: tuple[Array, ...] = field(default=())
    aim: dict | None = None

    def to_dict(self) -> dict:
        out = {
            "success": self.success,
            "q": self.q.tolist(),
            "joint_names": list(self.joint_names),
            "position_error": self.position_error,
            "orientation_error": self.orientation_error,
            "iterations": self.iterations,
            "restarts": self.restarts,
            "manipulability": self.manipulability,
            "singular": self.singular,
            "solutions": [s.tolist() for s in self.solutions],
        }
        if self.aim is not None:
            out["aim"] = self.aim
        return out


@dataclass(frozen=True)
class BatchResult:
    """N problems: success (N,), q (N, J), position_error (N,),
    orientation_error (N,) or None, iterations (N,), restarts (N,); aims :
    one :func:`aim_report` per problem when an aim was given, else None."""

    success: NDArray[np.bool_]
    q: Array
    position_error: Array
    orientation_error: Array | None
    iterations: NDArray[np.int64]
    restarts: NDArray[np.int64]
    aims: tuple[dict, ...] | None = None


# -- targets and errors -----------------------------------------------------------
@dataclass(frozen=True)
class _Goal:
    p: Array  # (N, K, 3)
    R: Array | None  # (N, K, 3, 3), None for position only

    def take(self, rows: NDArray[np.int64]) -> _Goal:
        return _Goal(self.p[rows], None if self.R is None else self.R[rows])

    def repeat(self, n: int) -> _Goal:
        return _Goal(
            np.repeat(self.p, n, axis=0), None if self.R is None else np.repeat(self.R, n, axis=0)
        )


def _goal(target: ArrayLike, tools: int, batched: bool) -> _Goal:
    """Targets: (K, 4, 4) poses or (K, 3) positions (K = 1 may be left out),
    with a leading N when ``batched``."""
    try:
        t = np.asarray(target, dtype=np.float64)
    except (TypeError, ValueError):
        raise ModelError("target must be a 4x4 pose or an [x, y, z] position") from None
    pose = t.shape[-2:] == (4, 4)
    core = 2 if pose else 1
    if not pose and t.shape[-1:] != (3,):
        raise ModelError(f"target must be a 4x4 pose or an [x, y, z] position, not shape {t.shape}")
    lead = t.shape[:-core]
    n_lead = 1 if batched else 0
    if len(lead) == n_lead and tools == 1:
        t = t.reshape(*lead, 1, *t.shape[-core:])
    elif not (len(lead) == n_lead + 1 and lead[-1] == tools):
        raise ModelError(f"expected a target for each of the {tools} tools, got shape {t.shape}")
    if not batched:
        t = t[None]
    if not np.all(np.isfinite(t)):
        raise ModelError("target has a non-finite number")
    if not pose:
        return _Goal(t, None)
    flat = t.reshape(-1, 4, 4)
    bad = compiled.first_bad_pose(flat, TOL.orthonormal)
    if bad >= 0:  # the engine's own check says what is wrong with it
        check_transform(flat[bad], "target pose")
    return _Goal(t[..., :3, 3].copy(), t[..., :3, :3].copy())


def _errors(T: Array, goal: _Goal) -> tuple[Array, Array, Array]:
    """Stacked error e (n, K*6 or K*3) and the worst position and orientation errors (n,)."""
    ep = goal.p - T[..., :3, 3]
    if goal.R is None:
        pos = np.sqrt(np.einsum("nki,nki->nk", ep, ep).max(axis=-1))
        return ep.reshape(len(T), -1), pos, np.zeros(len(T))
    eo = rotation_vector(goal.R @ np.swapaxes(T[..., :3, :3], -1, -2))
    e = np.concatenate([ep, eo], axis=-1)  # (n, K, 6)
    pairs = e.reshape(len(T), -1, 2, 3)
    worst = np.sqrt(np.einsum("nkai,nkai->nka", pairs, pairs).max(axis=1))  # (n, 2)
    return e.reshape(len(T), -1), worst[:, 0], worst[:, 1]


def _rows(jac: Array, goal: _Goal) -> Array:
    """Stacked Jacobian (n, K*6 or K*3, J) matching :func:`_errors`."""
    if goal.R is None:
        jac = jac[:, :, :3]
    return jac.reshape(len(jac), -1, jac.shape[-1])


def _reached(pos: Array, ori: Array, scale: float = 1.0) -> NDArray[np.bool_]:
    return (pos <= TOL.ik_position * scale) & (ori <= TOL.ik_orientation * scale)


# -- joint space -------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class _Bounds:
    """What :func:`_project` needs of a :class:`Kinematics`, worked out once.

    lower, upper : (J,); wrap : (J,) revolute joints without limits, None if
    none; turn : (J,) joints with limits a full turn apart or more, None if
    none, and base : (J,) where each such joint's turn starts."""

    lower: Array
    upper: Array
    wrap: NDArray[np.bool_] | None
    turn: NDArray[np.bool_] | None
    base: Array


_BOUNDS: weakref.WeakKeyDictionary[Kinematics, _Bounds] = weakref.WeakKeyDictionary()


def _bounds(kin: Kinematics) -> _Bounds:
    # Keyed on the (immutable) Kinematics object itself; dropped with it.
    found = _BOUNDS.get(kin)
    if found is None:
        lo, hi = kin.limits[:, 0].copy(), kin.limits[:, 1].copy()
        turning = kin.periodic & ~kin.free
        base = np.where(np.isfinite(lo), lo, np.where(np.isfinite(hi), hi - 2 * np.pi, 0.0))
        found = _BOUNDS[kin] = _Bounds(
            lo, hi, kin.free if kin.free.any() else None, turning if turning.any() else None, base
        )
    return found


def _project(kin: Kinematics, q: Array) -> Array:
    """Keep q within the limits: a joint without limits (revolute) wraps into
    [-pi, pi); one whose limits span a full turn or more is turned by 2 pi back
    inside when it leaves them; any other is clipped."""
    b = _bounds(kin)
    if b.wrap is not None:
        q = np.where(b.wrap, (q + np.pi) % (2 * np.pi) - np.pi, q)
    outside = (q < b.lower) | (q > b.upper)
    if not outside.any():
        return q
    if b.turn is not None:
        q = np.where(b.turn & outside, b.base + (q - b.base) % (2 * np.pi), q)
    return np.minimum(np.maximum(q, b.lower), b.upper)


def random_q(kin: Kinematics, n: int, rng: np.random.Generator) -> Array:
    """n configurations drawn uniformly within the limits: (n, J).

    A joint without limits is drawn from +-pi (revolute) or +-1 m (prismatic);
    one with a single limit from a span of that size beside it.
    """
    reach = np.where(kin.prismatic, _FREE_SPAN[True], _FREE_SPAN[False])
    lo, hi = kin.limits[:, 0], kin.limits[:, 1]
    low = np.where(np.isfinite(lo), lo, np.where(np.isfinite(hi), hi - 2 * reach, -reach))
    high = np.where(np.isfinite(hi), hi, low + 2 * reach)
    return rng.uniform(low, high, size=(n, kin.dof))


def distinct(kin: Kinematics, solutions: Array, tol: float = SAME_SOLUTION) -> Array:
    """Drop repeated solutions (n, J): joints that can make a full turn are
    compared modulo 2 pi. Keeps the first of each group, in order."""
    if not len(solutions):
        return solutions
    d = solutions[:, None, :] - solutions[None, :, :]
    periodic = kin.periodic
    d = np.where(periodic, (d + np.pi) % (2 * np.pi) - np.pi, d)
    same = np.abs(d).max(axis=-1) <= tol
    keep = np.ones(len(solutions), dtype=bool)
    for i in range(len(solutions)):  # over solutions (a handful), not points
        if keep[i]:
            keep[i + 1 :] &= ~same[i, i + 1 :]
    return solutions[keep]


# -- the two methods ----------------------------------------------------------------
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
    got = _reached(pos, ori, _AIM_BELOW).reshape(-1, fan)
    act, it = active.reshape(-1, fan), iters.reshape(-1, fan)
    stop = got.any(axis=1)
    if lead:
        act[stop, 1:] = False
        stop &= got[:, 0] | ~act[:, 0] | (it[:, 0] >= PATIENCE)
    act[stop] = False


def _state(kin: Kinematics, goal: _Goal, q: Array) -> Array:
    """Forward kinematics and the Jacobian at q (n, J), packed one row a run:
    ``[q | e | J's rows | position error, orientation error, cost]`` (n, W),
    so that kept steps are copied in one assignment."""
    T, jac = kin.forward_jacobian(q, check=False)
    e, pos, ori = _errors(T, goal)
    cost = np.einsum("ni,ni->n", e, e)
    n = len(q)
    return np.concatenate(
        [q, e, _rows(jac, goal).reshape(n, -1), pos[:, None], ori[:, None], cost[:, None]], axis=1
    )


def _unpack(S: Array, dof: int) -> tuple[Array, ...]:
    """Views of a packed state (n, W): q, e, the Jacobian (n, m, J), position
    and orientation errors and the cost."""
    n = len(S)
    m = (S.shape[1] - dof - 3) // (dof + 1)
    jac = S[:, dof + m : -3].reshape(n, m, dof)
    return S[:, :dof], S[:, dof : dof + m], jac, S[:, -3], S[:, -2], S[:, -1]


def _lm(
    kin: Kinematics,
    goal: _Goal,
    q: Array,
    max_iter: int,
    fan: int = 1,
    lead: bool = False,
    start: Array | None = None,
) -> tuple[Array, NDArray[np.int64]]:
    """Damped least squares on n runs from q (n, J): the :func:`_state` where
    each run ended (n, W) and its iterations (n,).

    The damping λ starts at ``LM_DAMPING`` times the squared error (capped
    at ``LM_DAMPING``), is multiplied by 0.3 when a step is kept and by 5 when
    it is refused. A run leaves the active set once reached (to 1 % of the
    tolerance) or stuck (damping above 1e6, or a kept step that lowers the cost by less than
    one part in a million); groups of ``fan`` runs stop as :func:`_stop_groups` says.
    While every run is active they are worked on whole (no copies of rows).
    ``start`` is the :func:`_state` at q when the caller already has it
    (worked on in place).
    """
    S = _state(kin, goal, _project(kin, q)) if start is None else start
    n, J = q.shape
    q, e, jac, pos, ori, cost = _unpack(S, J)
    lam = np.clip(LM_DAMPING * cost, 1e-9, LM_DAMPING)
    iters = np.zeros(n, dtype=np.int64)
    active = ~_reached(pos, ori, _AIM_BELOW)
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
        new = _state(kin, goal if whole else goal.take(idx), _project(kin, q[rows] + step))
        before = cost[rows]
        better = new[:, -1] < before
        stalled = better & (before - new[:, -1] < 1e-6 * before)
        S[idx[better]] = new[better]
        lam[rows] *= np.where(better, 0.3, 5.0)
        np.maximum(lam, 1e-9, out=lam)
        iters[rows] += 1
        got = _reached(pos[rows], ori[rows], _AIM_BELOW)
        active[rows] = ~(got | (lam[rows] > 1e6) | stalled)
        _stop_groups(active, pos, ori, iters, fan, lead)
    return S, iters


def _approx(
    kin: Kinematics,
    goal: _Goal,
    q: Array,
    max_iter: int,
    fan: int = 1,
    lead: bool = False,
    start: Array | None = None,
) -> tuple[Array, NDArray[np.int64]]:
    """The book's successive approximation on n problems: (state, iterations),
    as :func:`_lm`.

    Each axis has its own nudge, 0.1 (rad or m) at first. The sign of
    ``Jᵢ · e`` says which way axis i should go; an axis whose sign has just
    turned over stays where it is and its nudge halves (it overshot), one that
    keeps its sign grows its nudge by ``GROW`` (up to 0.1). The nudges are then
    applied together and the error measured: when it has not fallen, the move is
    refused and every nudge halves. A problem stops once reached, or when every
    nudge is below 1e-14. ``start`` as for :func:`_lm`.
    """
    S = _state(kin, goal, _project(kin, q)) if start is None else start
    q, e, jac, pos, ori, cost = _unpack(S, kin.dof)
    nudge = np.full(q.shape, 0.1)
    last = np.zeros(q.shape)
    iters = np.zeros(len(q), dtype=np.int64)
    active = ~_reached(pos, ori, _AIM_BELOW)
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
        qn = _project(kin, q[idx] + size * sign)
        Tn, jn = kin.forward_jacobian(qn, check=False)
        en, pn, on = _errors(Tn, goal.take(idx))
        cn = np.einsum("ni,ni->n", en, en)
        better = cn < cost[idx]
        kept = idx[better]
        q[kept], e[kept], jac[kept] = qn[better], en[better], _rows(jn, goal.take(idx))[better]
        pos[kept], ori[kept], cost[kept] = pn[better], on[better], cn[better]
        nudge[idx] = np.where(better[:, None], size, nudge[idx] / 2)
        last[idx] = np.where(better[:, None], sign, 0.0)
        iters[idx] += 1
        done = _reached(pos[idx], ori[idx], _AIM_BELOW) | (nudge[idx].max(axis=1) < 1e-14)
        active[idx] = ~done
        _stop_groups(active, pos, ori, iters, fan, lead)
    return S, iters


def _null_space(kin: Kinematics, goal: _Goal, q: Array, aim: Aim, iterations: int = 200) -> Array:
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
        e = _errors(T, goal.take(idx))[0]
        jac = _rows(jac, goal.take(idx))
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
        q[idx] = _project(kin, q[idx] + step)
        active[idx] = np.linalg.norm(step, axis=1) > 1e-12
    return q


# -- driver ------------------------------------------------------------------------
_ENGINES = {"lm": (_lm, LM_ITERATIONS), "approx": (_approx, APPROX_ITERATIONS)}


def _solve(
    kin: Kinematics,
    goal: _Goal,
    q0: Array,
    *,
    method: str,
    restarts: int,
    rng: np.random.Generator | int | None,
) -> tuple[Array, NDArray[np.int64], NDArray[np.int64]]:
    """Run ``method`` on every problem from q0 (n, J), restarting the
    unfinished ones from random joint values until each has had ``restarts``
    fresh starts: (the :func:`_state` at the best q (n, W), iterations,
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
    if method not in _ENGINES:
        raise ModelError(f"method must be one of {', '.join(METHODS)}, not {method!r}")
    if isinstance(restarts, bool) or not isinstance(restarts, int) or restarts < 0:
        raise ModelError(f"restarts must be a whole number, 0 or more, not {restarts!r}")
    engine, max_iter = _ENGINES[method]
    n = len(q0)
    best_cost = np.full(n, np.inf)
    iterations = np.zeros(n, dtype=np.int64)
    used = np.zeros(n, dtype=np.int64)
    pending = np.arange(n)
    seeds = _state(kin, goal, _project(kin, q0))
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
            starts = random_q(kin, len(pending) * fan, rng)
        if lead and fan > 1:
            starts.reshape(len(pending), fan, -1)[:, 0] = (
                best_q[pending] if phase > first else q0[pending]
            )
        used[pending] += fan - lead
        rows = np.repeat(pending, fan)
        S, it = engine(kin, goal.take(rows), starts, budget, fan, lead, start)
        pos, ori, cost = S[:, -3], S[:, -2], S[:, -1]
        got = _reached(pos, ori, _AIM_BELOW).reshape(-1, fan)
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


def _check(kin: Kinematics, goal: _Goal, q: Array) -> tuple[NDArray[np.bool_], Array, Array]:
    """The verdict of forward kinematics at q (n, J): success, position and orientation errors."""
    _, pos, ori = _errors(kin.forward(q, check=False), goal)
    return _reached(pos, ori), pos, ori


def _kinematics(
    model: Chain | Assembly | Kinematics, tool: ToolSpec | Sequence[ToolSpec]
) -> Kinematics:
    return model if isinstance(model, Kinematics) else kinematics(model, tool)


def _seed(kin: Kinematics, seed: ArrayLike | None) -> Array:
    if seed is not None:
        return _project(kin, kin.check_q(seed).reshape(-1))
    if isinstance(kin.model, Assembly):
        return _project(kin, kin.model.joint_values())
    return _project(kin, np.zeros(kin.dof))


def _compiled_program(kin: Kinematics, method: str, engine: str) -> compiled.Program | None:
    """The compiled program to solve with, or None for the numpy engine."""
    if engine not in ENGINES:
        raise ModelError(f"engine must be one of {', '.join(ENGINES)}, not {engine!r}")
    if engine == "numpy" or method != "lm":
        if engine == "compiled" and method != "lm":
            raise ModelError(f"the compiled engine runs lm, not {method!r}")
        return None
    prog = compiled.program(kin)
    if prog is None and engine == "compiled":
        raise ModelError("the compiled engine needs every tool on a chain of movable joints")
    return prog


def _seed64(rng: np.random.Generator | int | None) -> int:
    """A 64-bit seed for the compiled engine's random starts from ``rng``."""
    if isinstance(rng, np.random.Generator):
        return int(rng.integers(0, 2**63))
    if rng is None:
        entropy = np.random.SeedSequence().entropy
        assert isinstance(entropy, int)  # drawn fresh from the OS: one int
        return entropy & (2**63 - 1)
    return int(rng) & (2**63 - 1)


def _run(
    kin: Kinematics,
    goal: _Goal,
    q0: Array,
    *,
    method: str,
    restarts: int | None,
    rng: np.random.Generator | int | None,
    engine: str,
) -> tuple[Array, Array, Array, NDArray[np.int64], NDArray[np.int64], Array | None]:
    """Solve every problem from q0 (n, J) on the chosen engine: q (n, J), the
    position and orientation errors there (n,), iterations and random starts (n,),
    and (compiled, small batches) the manipulability and condition number at q
    (n, 2), else None or NaN.

    The compiled engine runs each problem's seed (SEED_ITERATIONS, or twice the
    LM iterations when it is the only start), then random starts of
    START_ITERATIONS one after another until one reaches the target; the
    numpy engine runs starts side by side (:func:`_solve`). Both keep the
    seed's answer when it reaches, else the first start that does, else the
    closest configuration found."""
    if method not in _ENGINES:
        raise ModelError(f"method must be one of {', '.join(METHODS)}, not {method!r}")
    prog = _compiled_program(kin, method, engine)
    if restarts is None:
        restarts = RESTARTS if prog is None else COMPILED_RESTARTS
    if isinstance(restarts, bool) or not isinstance(restarts, int) or restarts < 0:
        raise ModelError(f"restarts must be a whole number, 0 or more, not {restarts!r}")
    if prog is None:
        state, it, used = _solve(kin, goal, q0, method=method, restarts=restarts, rng=rng)
        return state[:, : kin.dof].copy(), state[:, -3], state[:, -2], it, used, None
    q, out, counts = compiled.solve(  # the kernel puts the seeds within the limits
        prog, q0, goal.p, goal.R, restarts=restarts, max_iter=START_ITERATIONS,
        seed_iter=SEED_ITERATIONS if restarts else 2 * LM_ITERATIONS,
        tol=(TOL.ik_position, TOL.ik_orientation), seed=_seed64(rng),
    )
    return q, out[:, 1], out[:, 2], counts[:, 0], counts[:, 1], out[:, 3:]


def _result(
    kin: Kinematics,
    goal: _Goal,
    q: Array,
    iterations: int,
    restarts: int,
    solutions: tuple[Array, ...] = (),
    state: Array | None = None,
    aim: dict | None = None,
    verdict: tuple[float, float, float, float] | None = None,
    engine: str = "auto",
) -> IKResult:
    """The answer at q (J,), judged by forward kinematics there: ``state`` is
    the :func:`_state` at q (1, W) when the caller has it, ``verdict`` the
    compiled engine's (position error, orientation error, manipulability,
    condition number) at q; judged by numpy on the numpy ``engine``."""
    compiled_ok = state is None and verdict is None and engine != "numpy"
    prog = compiled.program(kin) if compiled_ok else None
    if verdict is not None and not np.isnan(verdict[2]):
        pos, ori, manip, condition = verdict
    elif prog is not None:  # forward kinematics, the errors and the Jacobian at q, compiled
        pos, ori, manip, condition = compiled.answer(
            prog, q, goal.p[0], None if goal.R is None else goal.R[0]
        )
    else:
        state = _state(kin, goal, q[None]) if state is None else state
        _, _, jac, pos_, ori_, _ = _unpack(state, kin.dof)
        dex = dexterity_of(jac, threshold=SINGULAR_CONDITION)
        pos, ori = float(pos_[0]), float(ori_[0])
        manip, condition = float(dex.manipulability[0]), float(dex.condition[0])
    return IKResult(
        success=bool(pos <= TOL.ik_position and ori <= TOL.ik_orientation),
        q=q,
        joint_names=kin.joint_names,
        position_error=pos,
        orientation_error=None if goal.R is None else ori,
        iterations=int(iterations),
        restarts=int(restarts),
        manipulability=manip,
        singular=bool(condition > SINGULAR_CONDITION),
        solutions=solutions,
        aim=aim,
    )


def solve_ik(
    model: Chain | Assembly | Kinematics,
    target: ArrayLike,
    tool: ToolSpec | Sequence[ToolSpec] = None,
    *,
    seed: ArrayLike | None = None,
    method: str = "lm",
    aim: Aim | None = None,
    restarts: int | None = None,
    rng: np.random.Generator | int | None = 0,
    closed_form: bool = True,
    engine: str = "auto",
) -> IKResult:
    """Joint values that put the tool(s) on ``target``, checked by forward kinematics.

    target : (4, 4) pose or (3,) position (position only), or (K, 4, 4) /
    (K, 3) for K tools. seed : (J,) where to start (default: the assembly's
    own values, or zeros for a chain). aim : a null-space aim for redundant
    arms (the answer's ``aim`` says how it went). engine : see ``ENGINES``.
    restarts : random starts allowed after the seed (None: ``RESTARTS`` on the
    numpy engine, ``COMPILED_RESTARTS`` on the compiled one). ``closed_form``:
    where the arm has one (app.kinematics.analytic) and the method is
    ``"lm"`` without an aim, the solution by formula nearest the seed is the
    answer (0 iterations), and without one the closest candidate seeds LM.
    Fast enough to follow a dragged handle: from a nearby seed LM converges
    in a few iterations.
    """
    kin = _kinematics(model, tool)
    goal = _goal(target, len(kin.tools), batched=False)
    start = _seed(kin, seed)
    first = _closed_form(
        kin, goal, start[None], closed_form and method == "lm" and aim is None, dex=True
    )
    if first is not None:
        if first[1][0]:
            return _result(kin, goal, first[0][0], 0, 0, verdict=tuple(first[2][0].tolist()))
        start = first[0][0]
    q, pos, ori, it, used, dex = _run(
        kin, goal, start[None], method=method, restarts=restarts, rng=rng, engine=engine
    )
    if aim is not None:
        q, reports = _polish(kin, goal, q, aim, _reached(pos, ori), engine)
        return _result(kin, goal, q[0], it[0], used[0], aim=reports[0], engine=engine)
    if dex is not None:  # the compiled kernel judged q already
        return _result(kin, goal, q[0], it[0], used[0],
                       verdict=(float(pos[0]), float(ori[0]), float(dex[0, 0]), float(dex[0, 1])))
    return _result(kin, goal, q[0], it[0], used[0], engine=engine)


def _closed_form(
    kin: Kinematics, goal: _Goal, seeds: Array, wanted: bool, dex: bool = False
) -> tuple[Array, NDArray[np.bool_], Array] | None:
    """The hook to app.kinematics.analytic (imported here: it builds on this
    module): per problem the closed-form solution nearest its seed (or the
    seed LM should start from), which are solved (checked by forward
    kinematics, within limits) and the verdict there (N, 4): worst position and
    orientation errors, and with ``dex`` the manipulability and condition
    number; None where the arm has no closed form for these targets (or it is
    not ``wanted``)."""
    if not wanted:
        return None
    from app.kinematics.analytic import first_answer

    return first_answer(kin, goal, seeds, dex)


def _aim_arrays(kin: Kinematics, aim: Aim) -> tuple[Array, Array]:
    values = np.broadcast_to(np.asarray(aim.values, dtype=np.float64), (kin.dof,))
    weights = np.broadcast_to(np.asarray(aim.weights, dtype=np.float64), (kin.dof,))
    if not (np.all(np.isfinite(values)) and np.all(np.isfinite(weights)) and np.all(weights >= 0)):
        raise ModelError("aim: values must be finite and weights finite and not negative")
    if not np.any(weights > 0):
        raise ModelError("aim: at least one weight must be above zero")
    return np.ascontiguousarray(values), np.ascontiguousarray(weights)


def _polish(
    kin: Kinematics, goal: _Goal, q: Array, aim: Aim, reached: NDArray[np.bool_], engine: str
) -> tuple[Array, tuple[dict, ...]]:
    """Pursue ``aim`` on the problems whose target was reached: q (n, J) after,
    and one :func:`aim_report` each.

    Compiled (every tool on a chain): app.kinematics.compiled's projected
    steps, to a local optimum within the limits, never leaving the target.
    Otherwise (the numpy engine) the null-space walk of :func:`_null_space`
    and an LM finish, whose answer is kept only when it still reaches the
    target; the report says when the aim was given up so."""
    values, weights = _aim_arrays(kin, aim)
    rows = np.flatnonzero(reached)
    q = q.copy()
    n = len(q)
    info = np.zeros((n, 4))
    kept = np.ones(n, dtype=bool)
    prog = None if engine == "numpy" else compiled.program(kin)
    if rows.size and prog is not None:
        info = compiled.aim(
            prog, q, goal.p, goal.R, values, weights, rows, (TOL.ik_position, TOL.ik_orientation)
        )
    elif rows.size:
        moved = _null_space(kin, goal.take(rows), q[rows].copy(), Aim(values, weights))
        finished = _lm(kin, goal.take(rows), moved, LM_ITERATIONS)[0]
        good = _reached(finished[:, -3], finished[:, -2])
        q[rows[good]] = finished[good, : kin.dof]
        kept[rows[~good]] = False
        info[:, 1] = np.nan  # not checked for a local optimum
    held = (q <= kin.limits[:, 0] + compiled.AT_LIMIT) | (q >= kin.limits[:, 1] - compiled.AT_LIMIT)
    reports = tuple(
        aim_report(kin, values, weights, q[i], bool(reached[i]), info[i], bool(kept[i]), held[i])
        for i in range(n)  # one sentence per answer, for its reader
    )
    return q, reports


def aim_report(
    kin: Kinematics,
    values: Array,
    weights: Array,
    q: Array,
    reached: bool,
    info: Array,
    kept: bool = True,
    at_limit: NDArray[np.bool_] | None = None,
) -> dict:
    """How an aim went, for the answer: ``{"joint", "wanted", "got", "met", "note",
    "local_optimum"}``.

    joint : the aimed joint's name (a list of names when the aim weighs
    several, as :func:`stay_near` does); wanted, got : its wanted and final
    values (lists alike); met : every aimed joint within ``AIM_MET`` of its
    wanted value; local_optimum : the projected steps ended with nothing left
    to gain (None when not checked); note : one sentence saying how it went."""
    aimed = np.flatnonzero(weights > 0)
    names = [kin.joint_names[j] for j in aimed]
    gap = np.abs(q[aimed] - values[aimed])
    worst = float(gap.max())
    met = bool(reached and worst <= AIM_MET)
    one = len(aimed) == 1
    label = names[0] if one else f"the {len(aimed)} aimed joints"
    off = f"{worst:.3g} from" if one else f"at most {worst:.3g} from"
    optimum = None if np.isnan(info[1]) else bool(info[1] == 1.0)
    limits = [] if at_limit is None else [kin.joint_names[j] for j in np.flatnonzero(at_limit)]
    held = ""
    if limits:
        held = f" ({', '.join(limits)} at {'a limit' if len(limits) == 1 else 'limits'})"
    if not reached:
        note = "the target was not reached, so the aim was not pursued (the closest pose is given)"
        optimum = None
    elif not kept:
        note = (f"the aim was given up: pursuing it lost the target, so this answer is "
                f"the one without it ({label} {off} wanted)")
    elif met:
        note = f"{label} {'is' if one else 'are'} at the wanted value while the target is held"
    elif optimum:
        note = (f"{label} can come no nearer than {off} wanted on this target within the "
                f"limits: a local optimum{held}")
    elif optimum is None:
        note = f"{label} ended {off} wanted (the numpy walk does not check for an optimum)"
    else:
        why = ("the steps ran out" if info[0] >= compiled.AIM_STEPS
               else "no step along the target lowered it further")
        note = f"{label} ended {off} wanted when {why}: not shown to be a local optimum{held}"
    return {
        "steps": int(info[0]),
        "joint": names[0] if one else names,
        "wanted": float(values[aimed[0]]) if one else values[aimed].tolist(),
        "got": float(q[aimed[0]]) if one else q[aimed].tolist(),
        "met": met,
        "local_optimum": optimum,
        "note": note,
    }


def solve_ik_batch(
    model: Chain | Assembly | Kinematics,
    targets: ArrayLike,
    tool: ToolSpec | Sequence[ToolSpec] = None,
    *,
    seeds: ArrayLike | None = None,
    method: str = "lm",
    aim: Aim | None = None,
    restarts: int | None = None,
    rng: np.random.Generator | int | None = 0,
    closed_form: bool = True,
    engine: str = "auto",
) -> BatchResult:
    """Many targets solved together: compiled, in parallel over the N problems
    (or vectorised over them on the numpy engine).

    targets : (N, 4, 4) / (N, 3), or (N, K, 4, 4) / (N, K, 3) for K tools;
    seeds : (N, J) or (J,) (default as :func:`solve_ik`); ``closed_form`` as
    for :func:`solve_ik` (the problems it solves are not given to LM).
    """
    kin = _kinematics(model, tool)
    goal = _goal(targets, len(kin.tools), batched=True)
    n = len(goal.p)
    if seeds is None:
        start = np.tile(_seed(kin, None), (n, 1))
    else:
        s = kin.check_q(seeds)
        start = _project(kin, np.broadcast_to(s, (n, kin.dof)).copy())
    first = _closed_form(kin, goal, start, closed_form and method == "lm" and aim is None)
    if first is not None:
        start, solved, err = first
        q, pos, ori = start.copy(), err[:, 0].copy(), err[:, 1].copy()
        it, used = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        rest = np.flatnonzero(~solved)
        if rest.size:
            q[rest], pos[rest], ori[rest], it[rest], used[rest], _ = _run(
                kin, goal.take(rest), start[rest], method=method, restarts=restarts, rng=rng,
                engine=engine,
            )
    else:
        q, pos, ori, it, used, _ = _run(
            kin, goal, start, method=method, restarts=restarts, rng=rng, engine=engine
        )
    reports = None
    if aim is not None:
        q, reports = _polish(kin, goal, q, aim, _reached(pos, ori), engine)
        _, pos, ori = _check(kin, goal, q)
    ok = _reached(pos, ori)
    return BatchResult(ok, q, pos.copy(), None if goal.R is None else ori.copy(), it, used,
                       reports)


def all_solutions(
    model: Chain | Assembly | Kinematics,
    target: ArrayLike,
    tool: ToolSpec | Sequence[ToolSpec] = None,
    *,
    seed: ArrayLike | None = None,
    starts: int = 256,
    rng: np.random.Generator | int | None = 0,
    engine: str = "auto",
) -> IKResult:
    """Every distinct solution reached from ``starts`` random starts (and the seed).

    The solutions (elbow up and down, lefty and righty, wrist flips...) are
    each checked by forward kinematics and told apart modulo 2 pi for joints
    that can make a full turn; ``q`` is the one nearest the seed.
    """
    kin = _kinematics(model, tool)
    goal = _goal(target, len(kin.tools), batched=False)
    first = _seed(kin, seed)
    rng = np.random.default_rng(rng)
    q0 = np.vstack([first[None], random_q(kin, max(0, starts), rng)])
    q, pos, ori, it, _, _ = _run(
        kin, goal.repeat(len(q0)), q0, method="lm", restarts=0, rng=rng, engine=engine
    )
    ok = _reached(pos, ori)
    found = distinct(kin, q[ok])
    if not len(found):
        best = _run(kin, goal, first[None], method="lm", restarts=None, rng=rng,
                    engine=engine)[0]
        return _result(kin, goal, best[0], int(it.sum()), len(q0), engine=engine)
    gap = found - first
    gap = np.where(kin.periodic, (gap + np.pi) % (2 * np.pi) - np.pi, gap)
    found = found[np.argsort(np.linalg.norm(gap, axis=1), kind="stable")]
    return _result(kin, goal, found[0], int(it.sum()), len(q0) - 1, tuple(found),
                   engine=engine)
