"""Serial chains of book section 9.3: parsing, forward kinematics, conversions.

A chain file (docs/format.md, "A chain") is written in one of three conventions:

- ``"dh"``: each link is ``Rz(theta) · Tz(d) · Tx(a) · Rx(alpha)`` (9.3.2),
  theta = q + offset for a revolute joint, d = q + offset for a prismatic one;
- ``"mdh"`` (Craig): ``Rx(alpha) · Tx(a) · Rz(theta) · Tz(d)``;
- ``"ets"``: elementary transforms (9.3.1), ``{"tz": 0.6}`` a constant,
  ``{"rz": "q1"}`` a joint variable, variables in the order they first appear.

An optional ``base`` and ``tool`` (4x4) go before and after. Whatever the
convention, a :class:`Chain` is compiled to ``T(q) = F0 · V1(q1) · F1 · ... ·
Vn(qn) · Fn``: constant transforms ``F`` around elementary moves ``V`` (a
rotation about, or a slide along, one coordinate axis). Forward kinematics
multiplies those in place over a batch of N configurations, a column pair
at a time, so it runs at millions of configurations a second.

A chain also opens as an assembly (:func:`chain_to_assembly`: a stick figure
whose joint vector is the chain's q and whose last limb carries the tool
frame) and an assembly's path to a tool limb is written out as an ets chain
(:func:`assembly_to_chain`). Lengths in metres, angles in radians.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.errors import ModelError, check_fields
from app.engine.files import read_json
from app.engine.model import Assembly, Limb, Shape
from app.engine.pose import attach_rotation, compiled
from app.engine.rotations import rotation_vector
from app.engine.transforms import (
    Array,
    check_transform,
    elementary,
    invert,
    rotation_about_axis,
    transform_from,
    translation,
)

FORMAT = "robot-builder.chain"
VERSION = 1
CONVENTIONS = ("dh", "mdh", "ets")
_KINDS = ("tx", "ty", "tz", "rx", "ry", "rz")
_AXIS = {"x": 0, "y": 1, "z": 2}
#: Configurations per pass of the batched forward kinematics (cache-sized blocks).
FK_BLOCK = 4096
#: Length (metres) of the hinge-axis ticks drawn on a chain's stick figure.
AXIS_TICK = 0.05


@dataclass(frozen=True, eq=False)
class Chain:
    """A serial chain compiled to ``F0 · V1(q1 + o1) · F1 · ... · Vn(qn + on) · Fn``.

    constants : (J + 1, 4, 4) the F's (base and tool included)
    axis : (J,) int, 0 x, 1 y, 2 z: the axis of each joint's elementary move
    prismatic : (J,) bool, a slide (else a rotation) along/about that axis
    offset : (J,) added to q before the move
    limits : (J, 2) [lower, upper], +-inf where there are none
    joint_names : the joint variables in q order
    home : (J,) the pose the chain opens at (its file's ``home``), or None when the file
    names none (then each joint opens at 0, or at its limit nearest 0)
    """

    name: str
    joint_names: tuple[str, ...]
    constants: Array
    axis: NDArray[np.int64]
    prismatic: NDArray[np.bool_]
    offset: Array
    limits: Array
    home: Array | None = None

    @property
    def dof(self) -> int:
        return len(self.joint_names)

    @property
    def open_pose(self) -> Array:
        """(J,) the joint values the chain opens at: ``home``, else each 0 clipped to
        its limits."""
        if self.home is not None:
            return self.home.copy()
        return np.clip(0.0, self.limits[:, 0], self.limits[:, 1])

    def with_limits(self, limits: ArrayLike) -> Chain:
        """The same chain with other joint limits (J, 2)."""
        try:
            lim = np.array(limits, dtype=np.float64).reshape(self.dof, 2)
        except (TypeError, ValueError):
            raise ModelError(f"limits must be {self.dof} pairs [lower, upper]") from None
        if np.isnan(lim).any() or np.any(lim[:, 0] > lim[:, 1]):
            raise ModelError("limits must be numbers with each lower at or below its upper")
        home = None if self.home is None else np.clip(self.home, lim[:, 0], lim[:, 1])
        return Chain(
            self.name, self.joint_names, self.constants, self.axis, self.prismatic, self.offset,
            lim, home,
        )

    @cached_property
    def plan(self) -> tuple[tuple[int, int, int, bool, Array | None], ...]:
        """Per joint: (axis k, the two columns a turn about k mixes, a slide?,
        the following constant transposed or None when it is the identity)."""
        return tuple(
            (
                int(k),
                int((k + 1) % 3),
                int((k + 2) % 3),
                bool(p),
                None if np.array_equal(F, np.eye(4)) else np.ascontiguousarray(F.T),
            )
            for k, p, F in zip(self.axis, self.prismatic, self.constants[1:], strict=True)
        )

    @cached_property
    def moves(self) -> Array:
        """(J, 4, 16): joint j's step ``V_j(v) · F_j`` is ``c · moves[j]`` flattened,
        with ``c = [1, sin v, v, 1 - cos v]``.

        A turn by v about axis k is ``I + sin v · K + (1 - cos v) · K²`` with
        K = [e_k]x (Rodrigues); a slide by v along it is ``I + v · E`` with E
        the unit k in the last column. So the rows are ``F_j``, ``K F_j`` (a
        turn), ``E F_j`` (a slide) and ``K² F_j`` (a turn), the unused ones zero."""
        out = np.zeros((self.dof, 4, 4, 4))
        for j, (k, slide) in enumerate(zip(self.axis, self.prismatic, strict=True)):
            F = self.constants[j + 1]
            out[j, 0] = F
            if slide:
                out[j, 2, k] = F[3]  # E · F: row 3 of F added to row k
                continue
            K = np.zeros((4, 4))
            i1, i2 = (k + 1) % 3, (k + 2) % 3
            K[i2, i1], K[i1, i2] = 1.0, -1.0
            out[j, 1], out[j, 3] = K @ F, K @ K @ F
        return out.reshape(self.dof, 4, 16)

    def forward(self, q: ArrayLike) -> Array:
        """Tool transform: q (J,) -> (4, 4), or q (N, J) -> (N, 4, 4)."""
        return forward(self, q)[0]


# -- parsing -----------------------------------------------------------------
def _number(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ModelError(f"{where} must be a number, not {value!r}")
    if not math.isfinite(value):
        raise ModelError(f"{where} is not a finite number")
    return float(value)


def _limits(value: object, where: str) -> tuple[float, float]:
    if value is None:
        return (-math.inf, math.inf)
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise ModelError(f"{where} must be [lower, upper]")
    lo, hi = (_number(v, where) for v in value)
    if lo > hi:
        raise ModelError(f"{where} [{lo:g}, {hi:g}] has the lower above the upper")
    return (lo, hi)


# A step is (kind, constant), (kind, joint index, offset) or ("matrix", (4, 4) constant).
Step = tuple


def _link_steps(link: object, i: int, convention: str) -> tuple[list[Step], dict]:
    where = f"link {i + 1}"
    if not isinstance(link, Mapping):
        raise ModelError(f"{where} must be an object with d, a, alpha and offset")
    check_fields(link, {"name", "joint", "d", "a", "alpha", "theta", "offset", "limits"}, where)
    joint = link.get("joint", "revolute")
    if joint not in ("revolute", "prismatic"):
        raise ModelError(f"{where}: unknown joint type {joint!r} (use revolute or prismatic)")
    values = {k: _number(link.get(k, 0.0), f"{where}: {k}") for k in ("d", "a", "alpha", "offset")}
    if joint == "revolute" and "theta" in link:
        raise ModelError(f"{where}: a revolute link has no constant theta (use offset)")
    if joint == "prismatic" and "d" in link:
        raise ModelError(f"{where}: a prismatic link has no constant d (use offset)")
    theta = _number(link.get("theta", 0.0), f"{where}: theta")
    name = link.get("name", f"q{i + 1}")
    if not isinstance(name, str) or not name.strip():
        raise ModelError(f"{where}: name must be a non-empty string")
    rz: Step
    tz: Step
    if joint == "revolute":
        rz, tz = ("rz", i, values["offset"]), ("tz", values["d"])
    else:
        rz, tz = ("rz", theta), ("tz", i, values["offset"])
    tx, rx = ("tx", values["a"]), ("rx", values["alpha"])
    steps = [rz, tz, tx, rx] if convention == "dh" else [rx, tx, rz, tz]
    joint_info = {"name": name, "limits": _limits(link.get("limits"), f"{where}: limits")}
    return steps, joint_info


def _ets_steps(transforms: object, limits: object) -> tuple[list[Step], list[dict]]:
    if not isinstance(transforms, list) or not transforms:
        raise ModelError('transforms must be a non-empty list such as [{"tz": 0.6}, {"rz": "q1"}]')
    if limits is None:
        limits = {}
    if not isinstance(limits, Mapping):
        raise ModelError("limits must be an object of joint variable -> [lower, upper]")
    steps: list[Step] = []
    names: list[str] = []
    for i, item in enumerate(transforms):
        where = f"transform {i}"
        if not isinstance(item, Mapping) or len(item) != 1:
            raise ModelError(f"{where} must be one of tx, ty, tz, rx, ry, rz with its amount")
        ((kind, amount),) = item.items()
        if kind not in _KINDS:
            raise ModelError(
                f"{where}: unknown elementary transform '{kind}' (use {', '.join(_KINDS)})"
            )
        if isinstance(amount, str):
            if not amount.strip():
                raise ModelError(f"{where}: a joint variable needs a non-empty name")
            if amount in names:
                raise ModelError(f"{where}: joint variable '{amount}' appears twice")
            names.append(amount)
            steps.append((kind, len(names) - 1, 0.0))
        else:
            steps.append((kind, _number(amount, f"{where}: {kind}")))
    unknown = sorted(set(limits) - set(names))
    if unknown:
        raise ModelError(f"limits: '{unknown[0]}' is not a joint variable of the transforms")
    joints = [{"name": n, "limits": _limits(limits.get(n), f"limits: {n}")} for n in names]
    return steps, joints


def chain_from_dict(data: object) -> Chain:
    """Check and compile a chain's JSON object (docs/format.md, "A chain")."""
    if not isinstance(data, Mapping):
        raise ModelError("a chain file must hold a JSON object")
    if data.get("format") != FORMAT:
        raise ModelError(f"format must be '{FORMAT}', not {data.get('format')!r}")
    if data.get("version", VERSION) != VERSION:
        raise ModelError(f"version {data.get('version')!r} is not supported (use {VERSION})")
    convention = data.get("convention")
    if convention not in CONVENTIONS:
        raise ModelError(f"convention must be one of {', '.join(CONVENTIONS)}, not {convention!r}")
    body = {"links"} if convention != "ets" else {"transforms", "limits"}
    check_fields(data, {"format", "version", "name", "convention", "base", "tool", "home"} | body,
                 "chain")
    name = data.get("name", "chain")
    if not isinstance(name, str):
        raise ModelError("name must be a string")
    if convention == "ets":
        steps, joints = _ets_steps(data.get("transforms"), data.get("limits"))
    else:
        links = data.get("links")
        if not isinstance(links, list) or not links:
            raise ModelError("links must be a non-empty list of D-H links")
        steps, joints = [], []
        for i, link in enumerate(links):
            s, j = _link_steps(link, i, convention)
            steps += s
            joints.append(j)
    names = [j["name"] for j in joints]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise ModelError(f"joint name '{dup}' appears twice")
    if not names:
        raise ModelError("a chain needs at least one joint variable")
    base = np.eye(4) if data.get("base") is None else check_transform(data["base"], "base")
    tool = np.eye(4) if data.get("tool") is None else check_transform(data["tool"], "tool")
    chain = _compile(str(name), steps, joints, base, tool)
    if data.get("home") is None:
        return chain
    return dataclasses.replace(chain, home=_home(data["home"], chain))


def _home(value: object, chain: Chain) -> Array:
    """A file's ``home`` ({joint variable: value}) as (J,) joint values; a joint it leaves
    out opens at 0 (or its limit nearest 0). ModelError for an unknown joint, a value
    that is not a finite number, or one outside the joint's limits."""
    if not isinstance(value, Mapping):
        raise ModelError('home must be an object of joint variable -> value, such as {"q2": 0.8}')
    home = chain.open_pose  # (the file's chain has no home yet: 0 clipped to the limits)
    for name, v in value.items():
        if name not in chain.joint_names:
            known = ", ".join(chain.joint_names)
            raise ModelError(f"home: '{name}' is not a joint variable of the chain ({known})")
        j = chain.joint_names.index(name)
        x = _number(v, f"home: {name}")
        lo, hi = chain.limits[j]
        if not lo <= x <= hi:
            raise ModelError(f"home: {name} = {x:g} is outside its limits [{lo:g}, {hi:g}]")
        home[j] = x
    return home


def _compile(name: str, steps: list[Step], joints: list[dict], base: Array, tool: Array) -> Chain:
    constants, axis, prismatic, offset = [], [], [], []
    F = base
    for step in steps:
        if step[0] == "matrix":
            F = F @ step[1]
            continue
        if len(step) == 2:
            F = F @ elementary(step[0], step[1])
            continue
        constants.append(F)
        axis.append(_AXIS[step[0][1]])
        prismatic.append(step[0][0] == "t")
        offset.append(step[2])
        F = np.eye(4)
    constants.append(F @ tool)
    return Chain(
        name=name,
        joint_names=tuple(j["name"] for j in joints),
        constants=np.array(constants),
        axis=np.array(axis, dtype=np.int64),
        prismatic=np.array(prismatic, dtype=bool),
        offset=np.array(offset, dtype=np.float64),
        limits=np.array([j["limits"] for j in joints], dtype=np.float64).reshape(-1, 2),
    )


def load_chain(path: Path | str) -> Chain:
    """Load and check a chain file; errors name the file."""
    try:
        return chain_from_dict(read_json(path))
    except ModelError as e:
        raise e if e.source else e.with_source(str(path)) from None


# -- forward kinematics --------------------------------------------------------
def check_joint_values(q: ArrayLike, names: tuple[str, ...]) -> Array:
    """q as (J,) or (N, J) float64 for the joints ``names``, or a ModelError."""
    q = np.asarray(q, dtype=np.float64)
    if q.shape[-1:] != (len(names),) or q.ndim > 2:
        raise ModelError(
            f"expected {len(names)} joint values ({', '.join(names)}), got shape {q.shape}"
        )
    if not np.all(np.isfinite(q)):
        raise ModelError("joint values must be finite numbers")
    return q


def _forward_block(chain: Chain, q: Array, axes: Array | None, points: Array | None) -> Array:
    """One block: q (n, J) -> columns C (4, 3, n) of the top three rows of T.

    C[c] is column c of [R | p] for every configuration, so a rotation about
    axis k mixes two columns and a slide along it adds to column 3. When
    ``axes`` and ``points`` (J, 3, n) are given, each joint's world axis and
    origin are written there (the frame just before its move).
    """
    n = len(q)
    C = np.empty((4, 3, n))
    C[:] = chain.constants[0, :3, :].T[:, :, None]
    v = (q + chain.offset).T  # (J, n)
    cos, sin = np.cos(v), np.sin(v)
    for j, (k, i1, i2, slide, FT) in enumerate(chain.plan):
        if axes is not None and points is not None:
            axes[j] = C[k]
            points[j] = C[3]
        if slide:
            C[3] += v[j] * C[k]
        else:
            a, b = C[i1].copy(), C[i2]
            C[i1] *= cos[j]
            C[i1] += sin[j] * b
            b *= cos[j]
            b -= sin[j] * a
        if FT is not None:
            # Column c of M · F is sum_k F[k, c] · M[:, k] (M's own bottom row is 0 0 0 1).
            C = (FT @ C.reshape(4, 3 * n)).reshape(4, 3, n)
    return C


#: Up to this many configurations, forward kinematics multiplies 4x4 matrices
#: (few numpy calls: quickest for one configuration or a handful); beyond, it
#: works column by column over the whole block (quickest per configuration).
SMALL_BATCH = 32


def _forward_small(chain: Chain, q: Array, with_axes: bool) -> tuple[Array, ...]:
    """q (n, J) -> T (n, 4, 4) (and axes, points (n, J, 3)) by 4x4 products:
    every joint's step ``V_j F_j`` built at once (one product with
    :attr:`Chain.moves`), then the running products ``P_j = F0 · V1 F1 ... V_j F_j``,
    whose frames before each move give the axes and origins."""
    J, n = chain.dof, len(q)
    v = (q + chain.offset).T  # (J, n)
    c = np.empty((J, n, 4))
    c[..., 0] = 1.0
    np.sin(v, out=c[..., 1])
    c[..., 2] = v
    np.cos(v, out=c[..., 3])
    np.subtract(1.0, c[..., 3], out=c[..., 3])
    steps = (c @ chain.moves).reshape(J, n, 4, 4)
    P = np.empty((J + 1, n, 4, 4))
    P[0] = chain.constants[0]
    for j in range(J):
        np.matmul(P[j], steps[j], out=P[j + 1])
    if not with_axes:
        return (P[J],)
    axes = P[np.arange(J), :, :3, chain.axis]  # (J, n, 3): column k of each frame
    return P[J], axes.transpose(1, 0, 2), P[:J, :, :3, 3].transpose(1, 0, 2)


def forward(
    chain: Chain, q: ArrayLike, *, with_axes: bool = False, check: bool = True
) -> tuple[Array, ...]:
    """Batched forward kinematics of ``chain``.

    q : (J,) or (N, J) joint values (radians / metres); ``check=False`` skips
    checking them (for callers that already have).
    returns ``(T,)`` with T (4, 4) or (N, 4, 4), the tool in the base frame;
    with ``with_axes`` also each joint's world axis and origin, (N, J, 3) each
    (or (J, 3) for one configuration): the geometric Jacobian's ingredients.
    """
    q = check_joint_values(q, chain.joint_names) if check else np.asarray(q, dtype=np.float64)
    single = q.ndim == 1
    q = np.atleast_2d(q)
    if len(q) <= SMALL_BATCH:
        out = _forward_small(chain, q, with_axes)
        return tuple(x[0] for x in out) if single else out
    N, J = len(q), chain.dof
    T = np.zeros((N, 4, 4))
    T[:, 3, 3] = 1.0
    axes = np.empty((N, J, 3)) if with_axes else None
    points = np.empty((N, J, 3)) if with_axes else None
    for start in range(0, N, FK_BLOCK):
        rows = slice(start, min(start + FK_BLOCK, N))
        n = rows.stop - rows.start
        ax = np.empty((J, 3, n)) if with_axes else None
        pt = np.empty((J, 3, n)) if with_axes else None
        C = _forward_block(chain, q[rows], ax, pt)
        T[rows, :3, :] = C.transpose(2, 1, 0)
        if axes is not None and points is not None:
            assert ax is not None and pt is not None  # allocated with axes and points
            axes[rows] = ax.transpose(2, 0, 1)
            points[rows] = pt.transpose(2, 0, 1)
    return (T,) if axes is None or points is None else (T, axes, points)


# -- chain -> ets file ---------------------------------------------------------
def _ets_of(F: Array) -> list[dict]:
    """Elementary steps for a constant rigid transform: translation, then rotation.

    The rotation (axis n, angle t) is one step about a coordinate axis when n
    is one, else ``Rz(phi) Ry(psi) Rz(t) Ry(-psi) Rz(-phi)`` with ``Rz(phi)
    Ry(psi)`` taking z onto n: accurate to rounding for every axis and angle.
    """
    steps = [{k: float(x)} for k, x in zip(("tx", "ty", "tz"), F[:3, 3], strict=True) if x != 0]
    w = rotation_vector(F[:3, :3])
    t = float(np.linalg.norm(w))
    if t == 0:
        return steps
    n = w / t
    zero = np.flatnonzero(np.abs(n) < 1e-15)
    if len(zero) == 2:
        k = int(np.argmax(np.abs(n)))
        return [*steps, {"r" + "xyz"[k]: t if n[k] > 0 else -t}]
    phi, psi = math.atan2(n[1], n[0]), math.atan2(math.hypot(n[0], n[1]), n[2])
    turn = [("rz", phi), ("ry", psi), ("rz", t), ("ry", -psi), ("rz", -phi)]
    return steps + [{k: float(a)} for k, a in turn if a != 0]


def chain_to_dict(chain: Chain) -> dict:
    """The chain as an ``ets`` chain file (base and tool kept as 4x4 matrices)."""
    steps: list[dict] = []
    for j, name in enumerate(chain.joint_names):
        kind = ("t" if chain.prismatic[j] else "r") + "xyz"[chain.axis[j]]
        steps.append({kind: name})
        if chain.offset[j] != 0:
            steps.append({kind: float(chain.offset[j])})
        if j + 1 < chain.dof:
            steps += _ets_of(chain.constants[j + 1])
    out: dict = {"format": FORMAT, "version": VERSION, "name": chain.name, "convention": "ets"}
    for key, F in (("base", chain.constants[0]), ("tool", chain.constants[-1])):
        if not np.array_equal(F, np.eye(4)):
            out[key] = F.tolist()
    out["transforms"] = steps
    limits = {
        n: list(map(float, lim))
        for n, lim in zip(chain.joint_names, chain.limits, strict=True)
        if np.all(np.isfinite(lim))
    }
    if limits:
        out["limits"] = limits
    if chain.home is not None:
        out["home"] = {n: float(x) for n, x in zip(chain.joint_names, chain.home, strict=True)}
    return out


# -- chain <-> assembly --------------------------------------------------------
def _unique(name: str, taken: set[str]) -> str:
    while name in taken:
        name += "_"
    return name


def _fixed_attach(A: Array) -> list[tuple[Array, Array, Array]]:
    """Hinge points that make a fixed joint's attach exactly ``A``.

    A fixed limb's attach is the smallest rotation taking u = Q0→Q1 onto
    v = P0→P1; for u perpendicular to A's rotation axis that is A's own
    rotation. Returns one ``(A_k, u_k, P0_k)`` per fixed limb: two limbs of half
    the turn each when the turn is near a half turn (where the axis of u × v
    would be lost in rounding).
    """
    w = rotation_vector(A[:3, :3])
    t = float(np.linalg.norm(w))
    if t > 2.5:
        half = transform_from(rotation_about_axis(w / t, t / 2), np.zeros(3))
        first = transform_from(half[:3, :3], A[:3, 3])
        return _fixed_attach(first) + _fixed_attach(half)
    if t == 0:
        u = np.array([1.0, 0.0, 0.0])
    else:
        n = w / t
        u = np.cross(n, np.eye(3)[int(np.argmin(np.abs(n)))])
        u /= np.linalg.norm(u)
    return [(A, u, A[:3, 3])]


def chain_to_assembly(chain: Chain) -> Assembly:
    """A stick-figure assembly that moves exactly as ``chain`` does.

    Limb k carries joint k and is named after its joint variable, so the
    assembly's joint vector is the chain's q (same order, same limits). A
    revolute limb's shape frame is the chain's frame after its move (the last
    one's is the tool frame, so the last limb's last point is the tool point and
    its orientation the tool's): the joint's datum absorbs the twist of the
    attach rotation. A prismatic limb keeps its parent's orientation; when the
    chain ends on one, fixed limbs named ``tool`` carry the tool frame.
    """
    J = chain.dof
    taken = set(chain.joint_names)
    base = _unique("base", taken)
    points: dict[str, list] = {base: [np.zeros(3)]}
    lines: dict[str, list] = {base: []}
    limbs: list[Limb] = [Limb(name=base, shape=base)]
    X = np.eye(4)  # the current limb's shape frame, relative to the chain frame it follows

    def hinge(parent: str, P0: Array, v: Array) -> tuple[int, int]:
        pts = points[parent]
        pts += [P0, P0 + AXIS_TICK * v]
        lines[parent] += [[0, len(pts) - 2], [len(pts) - 2, len(pts) - 1]]
        return (len(pts) - 2, len(pts) - 1)

    parent = base
    start = chain.open_pose
    for k, name in enumerate(chain.joint_names):
        G = invert(X) @ chain.constants[k]
        e = np.eye(3)[chain.axis[k]]
        v = G[:3, :3] @ e
        if chain.prismatic[k]:
            X = transform_from(G[:3, :3].T, np.zeros(3))
            Q0, u = np.zeros(3), v
            datum = -chain.offset[k]
        else:
            X = chain.constants[J] if k == J - 1 else np.eye(4)
            Q0, u = invert(X)[:3, 3], X[:3, :3].T @ e
            M = G[:3, :3].T @ attach_rotation(u, v) @ X[:3, :3].T  # a turn about e
            i1, i2 = (chain.axis[k] + 1) % 3, (chain.axis[k] + 2) % 3
            datum = math.atan2(M[i2, i1], M[i1, i1]) - chain.offset[k]
        lo, hi = chain.limits[k]
        finite = bool(np.isfinite(lo) and np.isfinite(hi))
        limbs.append(
            Limb(
                name=name,
                shape=name,
                parent=parent,
                parent_points=hinge(parent, G[:3, 3], v),
                points=(0, 1),
                joint="prismatic" if chain.prismatic[k] else "revolute",
                value=float(start[k]),
                datum=float(datum),
                limits=(float(lo), float(hi)) if finite else None,
            )
        )
        points[name] = [Q0, Q0 + AXIS_TICK * u]
        lines[name] = [[0, 1]]
        parent = name
    if chain.prismatic[-1]:
        for i, (A, u, P0) in enumerate(_fixed_attach(invert(X) @ chain.constants[J])):
            name = _unique("tool" if i == 0 else f"tool{i + 1}", taken | set(points))
            pp = hinge(parent, P0, A[:3, :3] @ u)
            limbs.append(
                Limb(
                    name=name,
                    shape=name,
                    parent=parent,
                    parent_points=pp,
                    points=(0, 1),
                    joint="fixed",
                )
            )
            points[name], lines[name] = [np.zeros(3), AXIS_TICK * u], [[0, 1]]
            parent = name
    points[parent].append(np.zeros(3))  # the tool point: the last limb's last point
    lines[parent].append([0, len(points[parent]) - 1])
    shapes = {n: Shape.create(n, np.array(p), lines[n]) for n, p in points.items()}
    keyframes = ({} if chain.home is None
                 else {"home": dict(zip(chain.joint_names, map(float, chain.home), strict=True))})
    return Assembly.create(chain.name, shapes, limbs, {"chain": True}, keyframes)


def assembly_to_chain(assembly: Assembly, limb: str, point: ArrayLike = (0.0, 0.0, 0.0)) -> Chain:
    """The path from the root to ``limb`` as a chain whose tool is ``point`` on it.

    point : (3,) in the limb's shape coordinates. The chain's joints are the
    movable limbs on the path, named after them, with their limits, and its ``home``
    their present values; each hinge
    line (P0, v) becomes ``Trans(P0) · Rz(phi) · Ry(psi)``, a turn or slide
    along the local z by ``q - datum``, and the way back.
    """
    c = compiled(assembly)
    path = [assembly.index[limb]]
    while c.parent[path[-1]] >= 0:
        path.append(int(c.parent[path[-1]]))
    path.reverse()
    joint_of = {int(i): j for j, i in enumerate(c.joint_limb)}
    steps: list[Step] = []
    joints: list[dict] = []
    limits = assembly.joint_limits()
    F = c.attach[path[0]]
    for i in path[1:]:
        j = joint_of.get(i)
        if j is None and assembly.limbs[i].moves:
            raise ModelError(
                f"limb '{assembly.limbs[i].name}' follows another limb (mimic); a chain "
                "has only free joints"
            )
        if j is None:  # a fixed joint
            F = F @ c.attach[i]
            continue
        v = c.hinge_dir[j]
        phi, psi = math.atan2(v[1], v[0]), math.atan2(math.hypot(v[0], v[1]), v[2])
        B = transform_from(
            rotation_about_axis([0, 0, 1], phi) @ rotation_about_axis([0, 1, 0], psi),
            c.hinge_point[j],
        )
        steps.append(("matrix", F @ B))
        kind = "tz" if c.kind[j] == 1 else "rz"
        steps.append((kind, len(joints), -float(c.datum[j])))
        joints.append({"name": assembly.limbs[i].name, "limits": tuple(limits[j])})
        F = invert(B) @ c.attach[i]
    if not joints:
        raise ModelError(f"limb '{limb}' has no movable joint between it and its root")
    tool = F @ translation(np.asarray(point, dtype=np.float64))
    base = steps[0][1]
    values = assembly.joint_values()
    home = np.array([values[joint_of[i]] for i in path[1:] if i in joint_of])
    chain = _compile(assembly.name, steps[1:], joints, base, tool)
    return dataclasses.replace(chain, home=home)  # the chain opens where the assembly stood
