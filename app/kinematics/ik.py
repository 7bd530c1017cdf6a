"""Inverse kinematics of chains and assemblies (book 9.3.3 and 9.4): the public API.

:func:`solve_ik` (one target), :func:`solve_ik_batch` (N targets solved
together) and :func:`all_solutions` (every distinct solution from random
starts), and the closed form's own :func:`closed_form` and
:func:`closed_form_solutions`. Each picks a solver
(app.kinematics.solvers.choose_solver) from its ``method=``, ``engine=`` and
``closed_form=`` arguments:

- ``method="lm"``: damped least squares (Levenberg–Marquardt); ``"approx"``:
  the book's successive approximation (9.4); both with random restarts
  within the limits when a start stops improving (app.kinematics.reference);
- ``engine=``: the compiled one (app.kinematics.compiled, numba; parallel
  batches), used for "lm" wherever every tool is on a chain, or the numpy
  one (app.kinematics.reference), the vectorised reference it is tested
  against;
- ``closed_form=True``: where the arm has a closed form
  (app.kinematics.analytic: six axes with a spherical wrist, planar arms and
  SCARA, gantries) it answers first and seeds LM otherwise.

The error e stacks, for each tool, the position error ``p_target − p``
(metres) and, for a full pose, the rotation vector of ``R_target · Rᵀ``
(radians, world frame) (app.kinematics.goals). An answer is reported as a
success only after it is checked by forward kinematics: every tool within
``TOL.ik_position`` metres and ``TOL.ik_orientation`` radians. Otherwise
``success`` is false and the closest configuration found is returned with how
far off it is.

For a redundant arm a secondary :class:`Aim` (keep joints near values: the
current pose, or one axis near zero) is pursued once the target is reached,
by projected steps that stay within the limits and on the target, to a local
optimum; the answer's ``aim`` (:func:`aim_report`) says how it went. Several
tools (the feet of a hexapod) are solved at once by stacking their errors and
Jacobians.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.engine.tolerances import TOL
from app.engine.transforms import Array
from app.kinematics import compiled
from app.kinematics.analytic import ClosedForm
from app.kinematics.chain import Chain
from app.kinematics.goals import Goal, parse_goal, reached
from app.kinematics.jacobian import (
    SINGULAR_CONDITION,
    Kinematics,
    ToolSpec,
    dexterity_of,
)
from app.kinematics.joints import periodic_difference
from app.kinematics.problem import (
    Aim,
    aim_arrays,
    distinct,
    keep_joint,
    kinematics_of,
    random_q,
    start_of,
    stay_near,
)
from app.kinematics.reference import check_at, state_at, unpack_state
from app.kinematics.solvers import (
    ENGINES,
    METHODS,
    Run,
    choose_aim_pursuit,
    choose_solver,
)

__all__ = [
    "AIM_MET", "ENGINES", "METHODS", "Aim", "BatchResult", "IKResult", "aim_report",
    "all_solutions", "closed_form", "closed_form_solutions", "distinct", "keep_joint",
    "random_q", "solve_ik", "solve_ik_batch", "stay_near",
]

#: An aim counts as met when every aimed joint is this near its wanted value (rad or m).
AIM_MET = 1e-6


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


def _result(
    kin: Kinematics,
    goal: Goal,
    q: Array,
    iterations: int,
    restarts: int,
    solutions: tuple[Array, ...] = (),
    aim: dict | None = None,
    verdict: tuple[float, float, float, float] | None = None,
    engine: str = "auto",
) -> IKResult:
    """The answer at q (J,), judged by forward kinematics there: ``verdict`` is
    the solver's (position error, orientation error, manipulability, condition
    number) at q when it measured them; else compiled (where the kinematics
    compile, and the ``engine`` is not ``"numpy"``) or by the numpy reference."""
    prog = kin.program if engine != "numpy" else None
    if verdict is not None and not np.isnan(verdict[2]):
        pos, ori, manip, condition = verdict
    elif prog is not None:  # forward kinematics, the errors and the Jacobian at q, compiled
        pos, ori, manip, condition = compiled.answer(
            prog, q, goal.p[0], None if goal.R is None else goal.R[0]
        )
    else:
        _, _, jac, pos_, ori_, _ = unpack_state(state_at(kin, goal, q[None]), kin.dof)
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


def _verdict(run: Run, i: int) -> tuple[float, float, float, float] | None:
    """Problem i's verdict from the run, when the solver measured its dexterity."""
    if run.dexterity is None:
        return None
    return (float(run.position_error[i]), float(run.orientation_error[i]),
            float(run.dexterity[i, 0]), float(run.dexterity[i, 1]))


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
    restarts : random starts allowed after the seed (None: 200 on the numpy
    engine, 400 on the compiled one). ``closed_form``: where the arm has one
    (app.kinematics.analytic) and the method is ``"lm"`` without an aim, the
    solution by formula nearest the seed is the answer (0 iterations), and
    without one the closest candidate seeds LM. Fast enough to follow a
    dragged handle: from a nearby seed LM converges in a few iterations.
    """
    kin = kinematics_of(model, tool)
    goal = parse_goal(target, len(kin.tools), batched=False)
    start = start_of(kin, seed)
    solver = choose_solver(kin, method, engine, closed_form and aim is None)
    run = solver.solve(kin, goal, start[None], restarts=restarts, rng=rng, dex=True)
    if aim is not None:
        got = reached(run.position_error, run.orientation_error)
        q, reports = _polish(kin, goal, run.q, aim, got, engine)
        return _result(kin, goal, q[0], run.iterations[0], run.restarts[0], aim=reports[0],
                       engine=engine)
    return _result(kin, goal, run.q[0], run.iterations[0], run.restarts[0],
                   verdict=_verdict(run, 0), engine=engine)


def _polish(
    kin: Kinematics, goal: Goal, q: Array, aim: Aim, got: NDArray[np.bool_], engine: str
) -> tuple[Array, tuple[dict, ...]]:
    """Pursue ``aim`` on the problems whose target was reached: q (n, J) after,
    and one :func:`aim_report` each, by the pursuit
    app.kinematics.solvers.choose_aim_pursuit picks for ``engine``."""
    values, weights = aim_arrays(kin, aim)
    rows = np.flatnonzero(got)
    q = q.copy()
    n = len(q)
    info, kept = np.zeros((n, 4)), np.ones(n, dtype=bool)
    if rows.size:
        info, kept = choose_aim_pursuit(kin, engine).pursue(kin, goal, q, Aim(values, weights),
                                                            rows)
    held = (q <= kin.limits[:, 0] + compiled.AT_LIMIT) | (q >= kin.limits[:, 1] - compiled.AT_LIMIT)
    reports = tuple(
        aim_report(kin, values, weights, q[i], bool(got[i]), info[i], bool(kept[i]), held[i])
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
    kin = kinematics_of(model, tool)
    goal = parse_goal(targets, len(kin.tools), batched=True)
    n = len(goal.p)
    if seeds is None:
        start = np.tile(start_of(kin, None), (n, 1))
    else:
        s = kin.check_q(seeds)
        start = kin.bounds.project(np.broadcast_to(s, (n, kin.dof)).copy())
    solver = choose_solver(kin, method, engine, closed_form and aim is None)
    q, pos, ori, it, used, _ = solver.solve(kin, goal, start, restarts=restarts, rng=rng)
    reports = None
    if aim is not None:
        q, reports = _polish(kin, goal, q, aim, reached(pos, ori), engine)
        _, pos, ori = check_at(kin, goal, q)
    ok = reached(pos, ori)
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
    kin = kinematics_of(model, tool)
    goal = parse_goal(target, len(kin.tools), batched=False)
    first = start_of(kin, seed)
    rng = np.random.default_rng(rng)
    q0 = np.vstack([first[None], random_q(kin, max(0, starts), rng)])
    solver = choose_solver(kin, "lm", engine, closed_form=False)
    q, pos, ori, it, _, _ = solver.solve(kin, goal.repeat(len(q0)), q0, restarts=0, rng=rng)
    found = distinct(kin, q[reached(pos, ori)])
    if not len(found):
        best = solver.solve(kin, goal, first[None], restarts=None, rng=rng).q
        return _result(kin, goal, best[0], int(it.sum()), len(q0), engine=engine)
    gap = periodic_difference(found - first, kin.periodic)
    found = found[np.argsort(np.linalg.norm(gap, axis=1), kind="stable")]
    return _result(kin, goal, found[0], int(it.sum()), len(q0) - 1, tuple(found),
                   engine=engine)


# -- the closed form -------------------------------------------------------------------------
def closed_form(
    model: Chain | Assembly | Kinematics, tool: ToolSpec | Sequence[ToolSpec] = None
) -> ClosedForm | None:
    """The closed form of the arm's tool (``Kinematics.closed_form``), or None
    where there is none (several tools, seven axes, axes that meet no condition
    of app.kinematics.analytic). Detected once per :class:`Kinematics` from its
    geometry and confirmed on random poses within the limits."""
    return kinematics_of(model, tool).closed_form


def closed_form_solutions(
    model: Chain | Assembly | Kinematics,
    target: ArrayLike,
    tool: ToolSpec = None,
    *,
    seed: ArrayLike | None = None,
) -> Array:
    """Every solution of one target by formula (m, J), m up to 8: each within
    the limits and on the target by forward kinematics, told apart modulo 2 pi
    where a joint can make a full turn, nearest ``seed`` first (default: the
    assembly's joint values, or zeros; put within the limits as solve_ik does,
    and kept by joints off the tool's path). Empty where the target has none;
    ModelError when the arm has no closed form."""
    kin = kinematics_of(model, tool)
    cf = kin.closed_form
    goal = parse_goal(target, len(kin.tools), batched=False)
    if cf is None or not cf.handles(goal.R is None):
        what = "position" if goal.R is None else "pose"
        raise ModelError(
            f"this arm has no closed-form inverse kinematics for a {what} target (it takes "
            "a six-axis spherical wrist, parallel axes or slides; see docs/kinematics.md)"
        )
    s = start_of(kin, seed)  # as solve_ik takes a seed
    Q, ok, gap, _ = cf.solve(goal, s[None])
    found = Q[0][ok[0]]
    return distinct(kin, found[np.argsort(gap[0][ok[0]], kind="stable")])
