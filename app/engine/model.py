"""The parts-and-hinges model of book section 9.5, as docs/format.md defines it.

Small frozen dataclasses: a :class:`Shape` (points joined by lines), a
:class:`Limb` (a shape hung on a hinge of its parent) and an
:class:`Assembly` (a tree of limbs, several roots allowed). Every
constructor checks its input and raises :class:`~app.engine.errors.ModelError`
with one sentence naming what is wrong; an edit returns a new object, so a
refused edit leaves the old one as it was. Conventions: docs/conventions.md.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.bounds import COORDINATE, JOINT, check_text, shown
from app.engine.drive import Drive
from app.engine.errors import ModelError
from app.engine.inertia import (
    DEFAULT_GRAVITY,
    EFFORT,
    VELOCITY,
    Inertial,
    Payload,
    check_gravity,
    check_limit,
)
from app.engine.tolerances import TOL
from app.engine.transforms import check_transform

JOINT_TYPES = ("revolute", "prismatic", "fixed")
#: How a colour is written: ``#rrggbb`` (app.engine.colors reads it).
COLOR_PATTERN = re.compile(r"^#[0-9a-fA-F]{6}$")


def _frozen(array: NDArray) -> NDArray:
    array.setflags(write=False)
    return array


MESH_PRIMITIVES = ("box", "cylinder", "sphere")
#: A part's ``collision`` items may also be capsules (docs/format.md, "collision").
COLLISION_PRIMITIVES = (*MESH_PRIMITIVES, "capsule")
_SIZES = {"box": 3, "cylinder": 2, "sphere": 1, "capsule": 2}


@dataclass(frozen=True, eq=False)
class MeshItem:
    """One piece of a part's body (docs/format.md, "twist, mimic, mesh").

    ``kind`` is ``"file"`` (``file``: the path as written, relative to the
    folder ``base`` of the file that names it; ``scale`` (3,) per axis) or a
    primitive: ``"box"`` (``size`` = x, y, z edge lengths, centred),
    ``"cylinder"`` (``size`` = radius, length; axis z, centred),
    ``"sphere"`` (``size`` = radius,) or, for a collision item only,
    ``"capsule"`` (``size`` = radius, length of its axis segment along z,
    centred; the hemispheres add ``radius`` at each end). ``transform`` (4, 4) places the
    (scaled) mesh in the shape's coordinates. Metres throughout.
    """

    kind: str
    transform: NDArray[np.float64]
    file: str | None = None
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    size: tuple[float, ...] = ()
    base: str | None = None

    @classmethod
    def create(
        cls,
        where: str,
        kind: str,
        *,
        transform: object = None,
        file: str | None = None,
        scale: object = (1.0, 1.0, 1.0),
        size: object = (),
        base: str | None = None,
        kinds: tuple[str, ...] = MESH_PRIMITIVES,
    ) -> MeshItem:
        """Check and build one mesh item; ``where`` names it in error messages;
        ``kinds`` are the primitives allowed (COLLISION_PRIMITIVES for a collision item)."""
        T = np.eye(4) if transform is None else check_transform(transform, f"{where}: transform")
        if kind == "file":
            if not isinstance(file, str) or not file.strip():
                raise ModelError(f"{where}: file must be a non-empty path")
            sx, sy, sz = _numbers(scale, 3, f"{where}: scale")  # exactly 3, or refused
            sc = (sx, sy, sz)
            if any(x == 0 for x in sc):
                raise ModelError(f"{where}: scale must not be zero on any axis")
            return cls("file", _frozen(np.array(T, dtype=np.float64)), file,
                       (sc[0], sc[1], sc[2]), (), base)
        if kind not in kinds:
            raise ModelError(
                f"{where}: unknown mesh kind '{shown(str(kind))}' (use a file, "
                f"{', '.join(kinds[:-1])} or {kinds[-1]})"
            )
        n = _SIZES[kind]
        dims = _numbers(size, n, f"{where}: {kind}")
        if any(x <= 0 for x in dims):
            raise ModelError(f"{where}: {kind} sizes must be positive")
        return cls(kind, _frozen(np.array(T, dtype=np.float64)), None, (1.0, 1.0, 1.0), dims)

    def to_dict(self) -> dict:
        """The file form: ``{"file", "scale", "transform"}`` or ``{"box": [...], "transform"}``."""
        out: dict
        if self.kind == "file":
            out = {"file": self.file, "scale": list(self.scale)}
        elif self.kind == "sphere":
            out = {"sphere": self.size[0]}
        else:
            out = {self.kind: list(self.size)}
        out["transform"] = self.transform.tolist()
        return out


def _numbers(value: object, n: int, field: str) -> tuple[float, ...]:
    """``n`` finite numbers from a number (n == 1) or a list of n numbers."""
    items = [value] if n == 1 and not isinstance(value, list | tuple) else value
    if not isinstance(items, list | tuple) or len(items) != n:
        raise ModelError(f"{field} must be {'a number' if n == 1 else f'{n} numbers'}")
    return tuple(COORDINATE.check(x, field) for x in items)


@dataclass(frozen=True, eq=False)
class Shape:
    """A part: ``points`` (M, 3) float metres, ``lines`` (K, 2) int 0-based, a colour,
    ``mesh``, its solid body (:class:`MeshItem` s, empty for none), ``collision``,
    what collision checks use (None: the default of docs/format.md, the mesh's
    hulls or capsules along the lines; empty: never collides), and ``inertial``
    its mass (app.engine.inertia.Inertial), None for a massless part."""

    points: NDArray[np.float64]
    lines: NDArray[np.int64]
    color: str | None = None
    mesh: tuple[MeshItem, ...] = ()
    collision: tuple[MeshItem, ...] | None = None
    inertial: Inertial | None = None

    @classmethod
    def create(
        cls,
        name: str,
        points: object,
        lines: ArrayLike = (),
        color: str | None = None,
        mesh: Iterable[MeshItem] = (),
        collision: Iterable[MeshItem] | None = None,
        *,
        inertial: Inertial | None = None,
    ) -> Shape:
        """Check and build a shape; ``name`` is only used in error messages."""
        where = f"shape '{shown(str(name))}'"
        try:
            P = np.array(points, dtype=np.float64)
        except (TypeError, ValueError):
            raise ModelError(f"{where}: points must be a list of [x, y, z] numbers") from None
        if P.size == 0:
            P = P.reshape(0, 3)
        if P.ndim != 2 or P.shape[1] != 3:
            raise ModelError(f"{where}: points must be a list of [x, y, z] numbers")
        bad = np.argwhere(~np.isfinite(P))
        if len(bad):
            raise ModelError(f"{where}: point {bad[0][0]} has a non-finite coordinate")
        far = np.argwhere(np.abs(P) > COORDINATE.hi)
        if len(far):
            k, axis = far[0]
            COORDINATE.check(float(P[k, axis]), f"{where}: point {k} coordinate {'xyz'[axis]}")
        try:
            L = np.array(lines, dtype=np.float64)
            L = L.reshape(-1, 2) if L.size else np.zeros((0, 2))
        except (TypeError, ValueError, OverflowError):
            raise ModelError(f"{where}: lines must be a list of [i, j] point indices") from None
        if np.any(L != np.round(L)) or not np.all(np.isfinite(L)):
            raise ModelError(f"{where}: lines must be a list of [i, j] whole point indices")
        L = L.astype(np.int64)
        out = np.argwhere((L < 0) | (L >= len(P)))
        if len(out):
            k, s = out[0]
            raise ModelError(
                f"{where}: line {k} joins point {L[k, s]}, which is out of range "
                f"(the shape has {len(P)} points)"
            )
        same = np.flatnonzero(L[:, 0] == L[:, 1])
        if len(same):
            raise ModelError(f"{where}: line {same[0]} joins point {L[same[0], 0]} to itself")
        if color is not None and not (isinstance(color, str) and COLOR_PATTERN.match(color)):
            raise ModelError(f"{where}: color must be written #rrggbb, not {color!r}")
        mesh = tuple(mesh)
        if not all(isinstance(m, MeshItem) for m in mesh):
            raise ModelError(f"{where}: mesh must be a list of mesh items")
        if collision is not None:
            collision = tuple(collision)
            if not all(isinstance(m, MeshItem) for m in collision):
                raise ModelError(f"{where}: collision must be a list of collision items")
        if inertial is not None and not isinstance(inertial, Inertial):
            raise ModelError(f"{where}: inertial must be an Inertial")
        return cls(_frozen(P), _frozen(L), color, mesh, collision, inertial)

    def to_dict(self) -> dict:
        out: dict = {"points": self.points.tolist(), "lines": self.lines.tolist()}
        if self.color is not None:
            out["color"] = self.color
        if self.mesh:
            items = [m.to_dict() for m in self.mesh]
            out["mesh"] = items[0] if len(items) == 1 else items
        if self.inertial is not None:
            out["inertial"] = self.inertial.to_dict()
        if self.collision is not None:
            out["collision"] = [m.to_dict() for m in self.collision]
        return out


@dataclass(frozen=True)
class Mimic:
    """A value that follows another limb's: ``multiplier · value(limb) + offset``
    (radians or metres, as the joints' kind)."""

    limb: str
    multiplier: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class Limb:
    """One limb. A root has ``parent=None`` and sits at ``transform`` (or identity).

    ``parent_points`` (P0, P1) index the parent's shape, ``points`` (Q0, Q1) this
    limb's shape; ``value`` and ``datum`` are radians (revolute) or metres
    (prismatic); the joint moves by ``value - datum``. ``twist`` (radians)
    turns the attached limb about the hinge line before the joint moves it.
    A ``mimic`` limb's value follows another limb's (it is kept equal to
    ``multiplier · value(source) + offset``; its limits are not enforced).
    ``joint_name`` is the joint's name in another format (URDF), accepted
    beside the limb name wherever a joint is named. ``effort`` (N m or N) and
    ``velocity`` (rad/s or m/s) are the joint's limits, ``payload`` a point mass
    it carries (docs/format.md, "A part's physics").
    """

    name: str
    shape: str
    parent: str | None = None
    parent_points: tuple[int, int] | None = None
    points: tuple[int, int] | None = None
    joint: str = "revolute"
    value: float = 0.0
    datum: float = 0.0
    limits: tuple[float, float] | None = None
    transform: tuple[tuple[float, ...], ...] | None = None
    drive: Drive | None = None
    twist: float = 0.0
    mimic: Mimic | None = None
    joint_name: str | None = None
    effort: float | None = None
    velocity: float | None = None
    payload: Payload | None = None

    @property
    def effort_limit(self) -> float | None:
        """``effort``, else the drive's at the joint: stall torque · η / r (N m or N,
        r the drive's effective pulley), else None."""
        if self.effort is not None or self.drive is None:
            return self.effort
        return self.drive.motor.stall_torque * self.drive.efficiency / self.drive.pulley

    @property
    def velocity_limit(self) -> float | None:
        """``velocity``, else the drive's at the joint: no-load speed · r, else None."""
        if self.velocity is not None or self.drive is None:
            return self.velocity
        return self.drive.motor.no_load_speed * self.drive.pulley

    @property
    def moves(self) -> bool:
        """A joint that moves: a non-root limb whose joint is not fixed (mimics too)."""
        return self.parent is not None and self.joint != "fixed"

    @property
    def movable(self) -> bool:
        """A joint the user can move: one that moves and does not follow another (mimic)."""
        return self.moves and self.mimic is None


class Structure:
    """An identity token shared by assemblies that differ only in joint values.

    Caches of what depends on the structure alone (the posing data of
    app/engine/pose.py) key on it weakly, so a slider drag reuses them.
    """

    __slots__ = ("__weakref__",)


#: Cached properties that depend on the structure only, carried over by with_values.
_STRUCTURAL = ("index", "parent_index", "joint_names", "joint_index", "depth", "order",
               "mimics", "joint_aliases", "allowed_pairs")


@dataclass(frozen=True, eq=False)
class Assembly:
    """A robot: named shapes and a tree of limbs, validated on construction.

    Build with :meth:`create`; limbs keep file order, ``order`` lists their
    indices parents first. ``keyframes`` are named poses, each a mapping of
    limb name -> joint value (joints it leaves out keep their ``value``).
    ``allowed_collisions`` are pairs of limb names that may touch and are never
    reported (a limb and its parent always may: :attr:`allowed_pairs`).
    """

    name: str
    shapes: Mapping[str, Shape]
    limbs: tuple[Limb, ...]
    meta: Mapping[str, object] = field(default_factory=dict)
    keyframes: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    structure: Structure = field(default_factory=Structure, repr=False)
    #: (gx, gy, gz) m/s², world axes (docs/format.md, "A part's physics").
    gravity: tuple[float, float, float] = DEFAULT_GRAVITY
    allowed_collisions: tuple[tuple[str, str], ...] = ()

    @classmethod
    def create(
        cls,
        name: str,
        shapes: Mapping[str, Shape],
        limbs: Iterable[Limb],
        meta: Mapping[str, object] | None = None,
        keyframes: Mapping[str, Mapping[str, float]] | None = None,
        *,
        gravity: object = DEFAULT_GRAVITY,
        allowed_collisions: Iterable[Iterable[str]] = (),
    ) -> Assembly:
        frames = {str(k): dict(v) if isinstance(v, Mapping) else v
                  for k, v in (keyframes or {}).items()}
        g = check_gravity(gravity)
        allowed = _name_pairs(allowed_collisions)
        assembly = cls(str(name), dict(shapes), tuple(limbs), dict(meta or {}), frames,
                       gravity=g, allowed_collisions=allowed)
        assembly._validate()
        if any(lb.mimic is not None for lb in assembly.limbs):
            assembly = cls(assembly.name, assembly.shapes, assembly._follow(assembly.limbs),
                           assembly.meta, assembly.keyframes, gravity=g,
                           allowed_collisions=allowed)
        return assembly

    def _follow(self, limbs: tuple[Limb, ...]) -> tuple[Limb, ...]:
        """``limbs`` with every mimic's value set from its source's (sources are not mimics)."""
        by_name = {lb.name: lb for lb in limbs}
        return tuple(
            lb if lb.mimic is None else replace(
                lb, value=lb.mimic.multiplier * by_name[lb.mimic.limb].value + lb.mimic.offset
            )
            for lb in limbs
        )

    @cached_property
    def mimics(self) -> tuple[int, ...]:
        """Positions of the limbs whose value follows another's (``mimic``), file order."""
        return tuple(i for i, lb in enumerate(self.limbs) if lb.mimic is not None and lb.moves)

    @cached_property
    def joint_aliases(self) -> dict[str, str]:
        """Joint name (another format's, e.g. URDF) -> limb name, where it differs."""
        return {lb.joint_name: lb.name for lb in self.limbs
                if lb.joint_name is not None and lb.joint_name != lb.name}

    def limb_name(self, name: str) -> str:
        """The limb a joint is set by: the movable limb named ``name``, else the limb
        whose ``joint_name`` is ``name``, else the limb named ``name`` (a URDF may
        name a joint like another, fixed, link)."""
        if name in self.index and self.limbs[self.index[name]].movable:
            return name
        found = self.joint_aliases.get(name, name if name in self.index else None)
        if found is None:
            extra = " (nor a joint of that name)" if self.joint_aliases else ""
            raise ModelError(f"there is no limb '{name}'{extra}")
        return found

    # -- derived structure ---------------------------------------------------
    @cached_property
    def index(self) -> dict[str, int]:
        """Limb name -> position in file order."""
        return {limb.name: i for i, limb in enumerate(self.limbs)}

    @cached_property
    def parent_index(self) -> NDArray[np.int64]:
        """(L,) int: the parent's position for each limb, -1 for a root."""
        return np.array(
            [-1 if lb.parent is None else self.index[lb.parent] for lb in self.limbs],
            dtype=np.int64,
        )

    @cached_property
    def joint_names(self) -> tuple[str, ...]:
        """The movable limbs (revolute or prismatic, not mimics), in file order: the
        joint vector (a mimic follows its source and is not free)."""
        return tuple(lb.name for lb in self.limbs if lb.movable)

    @cached_property
    def joint_index(self) -> NDArray[np.int64]:
        """(J,) int: the limb position of each joint of :attr:`joint_names`."""
        return np.array([self.index[n] for n in self.joint_names], dtype=np.int64)

    def joint_values(self) -> NDArray[np.float64]:
        """(J,) float: the current value of every joint, in :attr:`joint_names` order."""
        return np.array([self.limbs[i].value for i in self.joint_index], dtype=np.float64)

    def joint_limits(self) -> NDArray[np.float64]:
        """(J, 2) float: each joint's limits, +-inf where it has none."""
        out = np.tile([-np.inf, np.inf], (len(self.joint_names), 1))
        for k, i in enumerate(self.joint_index):
            if self.limbs[i].limits is not None:
                out[k] = self.limbs[i].limits
        return out

    def limb(self, name: str) -> Limb:
        try:
            return self.limbs[self.index[name]]
        except KeyError:
            raise ModelError(f"there is no limb '{shown(str(name))}'") from None

    def children(self, name: str) -> tuple[str, ...]:
        return tuple(lb.name for lb in self.limbs if lb.parent == name)

    # -- edits (each returns a new, validated assembly) ---------------------
    def with_values(self, values: Mapping[str, float]) -> Assembly:
        """Set joint values by limb name (or joint name, :meth:`limb_name`); unknown,
        fixed, mimic or out-of-limit values are refused; mimics follow their sources.

        Only the changed values are checked (nothing else changed), and the new
        assembly shares this one's :class:`Structure` and structural caches, so
        a slider tick costs O(changed joints), not a full validation.
        """
        limbs = list(self.limbs)
        for given, value in values.items():
            name = self.limb_name(given)
            limb = self.limb(name)
            if not limb.movable:
                if limb.moves:
                    assert limb.mimic is not None  # moves but not movable: a mimic
                    raise ModelError(
                        f"limb '{name}' follows limb '{limb.mimic.limb}' (mimic) and has no "
                        "value of its own to set"
                    )
                kind = "a root" if limb.parent is None else "a fixed joint"
                raise ModelError(f"limb '{name}' is {kind} and has no value to set")
            moved = replace(limb, value=JOINT.check(value, f"limb '{name}': value"))
            _check_value(moved)
            limbs[self.index[name]] = moved
        if self.mimics:
            limbs = list(self._follow(tuple(limbs)))
        new = Assembly(self.name, self.shapes, tuple(limbs), self.meta, self.keyframes,
                       self.structure, gravity=self.gravity,
                       allowed_collisions=self.allowed_collisions)
        for key in _STRUCTURAL:
            if key in self.__dict__:
                new.__dict__[key] = self.__dict__[key]
        return new

    def with_joint_vector(self, q: Iterable[float]) -> Assembly:
        """Set all joints at once, in :attr:`joint_names` order."""
        q = list(q)
        if len(q) != len(self.joint_names):
            raise ModelError(f"expected {len(self.joint_names)} joint values, got {len(q)}")
        return self.with_values(dict(zip(self.joint_names, q, strict=True)))

    def with_limbs(
        self,
        limbs: Iterable[Limb],
        keyframes: Mapping[str, Mapping[str, float]] | None = None,
        *,
        allowed_collisions: Iterable[Iterable[str]] | None = None,
    ) -> Assembly:
        """The same robot with these limbs (and ``keyframes`` and ``allowed_collisions``,
        default its own); keyframes forget joints that are gone (removed, renamed or
        made fixed), allowed pairs forget limbs that are gone."""
        limbs = tuple(limbs)
        movable = {lb.name for lb in limbs if lb.movable}
        frames = {k: {n: x for n, x in v.items() if n in movable}
                  for k, v in (self.keyframes if keyframes is None else keyframes).items()}
        names = {lb.name for lb in limbs}
        pairs = self.allowed_collisions if allowed_collisions is None else allowed_collisions
        kept = [p for p in _name_pairs(pairs) if set(p) <= names]
        return Assembly.create(self.name, self.shapes, limbs, self.meta, frames,
                               gravity=self.gravity, allowed_collisions=kept)

    def with_shapes(self, shapes: Mapping[str, Shape]) -> Assembly:
        return Assembly.create(self.name, shapes, self.limbs, self.meta, self.keyframes,
                               gravity=self.gravity, allowed_collisions=self.allowed_collisions)

    def renamed(self, name: str) -> Assembly:
        return Assembly.create(name, self.shapes, self.limbs, self.meta, self.keyframes,
                               gravity=self.gravity, allowed_collisions=self.allowed_collisions)

    def with_gravity(self, gravity: object) -> Assembly:
        """The same robot under ``gravity`` (gx, gy, gz) m/s²."""
        return Assembly.create(self.name, self.shapes, self.limbs, self.meta, self.keyframes,
                               gravity=gravity, allowed_collisions=self.allowed_collisions)

    def with_keyframes(self, keyframes: Mapping[str, Mapping[str, float]]) -> Assembly:
        """The same robot with these named poses (all of them, replacing the old)."""
        return Assembly.create(self.name, self.shapes, self.limbs, self.meta, keyframes,
                               gravity=self.gravity, allowed_collisions=self.allowed_collisions)

    def with_allowed_collisions(self, pairs: Iterable[Iterable[str]]) -> Assembly:
        """The same robot with these allowed pairs (all of them, replacing the old)."""
        return Assembly.create(self.name, self.shapes, self.limbs, self.meta, self.keyframes,
                               gravity=self.gravity, allowed_collisions=pairs)

    @cached_property
    def allowed_pairs(self) -> frozenset[frozenset[str]]:
        """Every pair of limbs never reported as colliding: each limb with its parent,
        and the pairs of ``allowed_collisions`` (docs/format.md)."""
        out = {frozenset((lb.name, lb.parent)) for lb in self.limbs if lb.parent is not None}
        return frozenset(out | {frozenset(p) for p in self.allowed_collisions})

    def keyframe(self, name: str) -> NDArray[np.float64]:
        """(J,) float: the joint vector of keyframe ``name``, in :attr:`joint_names` order."""
        if name not in self.keyframes:
            known = ", ".join(sorted(self.keyframes)) or "none"
            raise ModelError(f"there is no keyframe '{name}' (keyframes: {known})")
        q = self.joint_values()
        for limb, value in self.keyframes[name].items():
            q[self.joint_names.index(limb)] = value
        return q

    # -- validation ----------------------------------------------------------
    def _validate(self) -> None:
        # Names first: every later sentence quotes them (so they must be printable text).
        check_text(self.name, "the robot's name")
        if not self.limbs:
            raise ModelError(f"assembly '{self.name}' has no limbs")
        for key in self.shapes:
            check_text(key, "a shape name")
        for key in self.keyframes:
            check_text(key, "a keyframe name")
        seen: set[str] = set()
        for i, limb in enumerate(self.limbs):
            if not isinstance(limb.name, str) or not limb.name.strip():
                raise ModelError("every limb needs a non-empty name")
            check_text(limb.name, f"limb {i}: name")
            if limb.name in seen:
                raise ModelError(f"limb '{limb.name}' appears twice; limb names must be unique")
            seen.add(limb.name)
        aliases: dict[str, str] = {}
        for limb in self.limbs:
            self._validate_limb(limb)
            j = limb.joint_name
            if j is None or j == limb.name:
                continue
            if j in aliases:
                raise ModelError(
                    f"limb '{limb.name}': joint_name '{j}' is also the joint_name of limb "
                    f"'{aliases[j]}'; joint names must be unique"
                )
            aliases[j] = limb.name
        self._check_acyclic()
        self._validate_keyframes()
        self._validate_allowed_collisions()

    def _validate_allowed_collisions(self) -> None:
        seen: set[frozenset[str]] = set()
        for k, (a, b) in enumerate(self.allowed_collisions):
            where = f"allowed_collisions pair {k}"
            for name in (a, b):
                if name not in self.index:
                    raise ModelError(f"{where} names unknown limb '{shown(name)}'")
            if a == b:
                raise ModelError(f"{where} names limb '{a}' twice (a pair is two limbs)")
            if frozenset((a, b)) in seen:
                raise ModelError(f"{where}: limbs '{a}' and '{b}' are listed twice")
            seen.add(frozenset((a, b)))

    def _validate_keyframes(self) -> None:
        for name, values in self.keyframes.items():
            where = f"keyframe '{name}'"
            if not isinstance(values, Mapping):
                raise ModelError(f"{where} must map limb names to joint values")
            for limb_name, value in values.items():
                limb = self.limb(limb_name) if limb_name in self.index else None
                if limb is None or not limb.movable:
                    raise ModelError(f"{where}: '{shown(str(limb_name))}' is not a movable limb")
                x = JOINT.check(value, f"{where}: limb '{limb_name}'")
                if limb.limits is not None and not (
                    limb.limits[0] - TOL.limit <= x <= limb.limits[1] + TOL.limit
                ):
                    raise ModelError(f"{where}: limb '{limb_name}' {outside_words(limb, x)}")

    def _validate_limb(self, limb: Limb) -> None:
        where = f"limb '{limb.name}'"
        if not isinstance(limb.shape, str) or limb.shape not in self.shapes:
            raise ModelError(f"{where}: unknown shape '{shown(str(limb.shape))}'")
        if limb.joint not in JOINT_TYPES:
            raise ModelError(
                f"{where}: unknown joint type '{shown(str(limb.joint))}' "
                "(use revolute, prismatic or fixed)"
            )
        for name in ("value", "datum", "twist"):
            JOINT.check(getattr(limb, name), f"{where}: {name}")
        if limb.joint_name is not None and (
            not isinstance(limb.joint_name, str) or not limb.joint_name.strip()
        ):
            raise ModelError(f"{where}: joint_name must be a non-empty string")
        if limb.limits is not None:
            lo, hi = (JOINT.check(x, f"{where}: limits") for x in limb.limits)
            if lo > hi:
                raise ModelError(f"{where}: limits [{lo}, {hi}] have the lower above the upper")
        if limb.mimic is None:
            _check_value(limb)
        else:
            self._check_mimic(limb)
        _check_physics(limb)
        if limb.drive is not None:
            if not isinstance(limb.drive, Drive):
                raise ModelError(f"{where}: drive must be a Drive")
            if not limb.movable:
                raise ModelError(f"{where}: drive is only for a revolute or prismatic joint")
            if limb.drive.rotary != (limb.joint == "revolute"):
                need = "a gear" if limb.joint == "revolute" else "a pulley, rack or screw"
                raise ModelError(
                    f"{where}: drive mechanism '{limb.drive.mechanism}' does not suit a "
                    f"{limb.joint} joint (use {need})"
                )
        if limb.parent is None:
            if limb.transform is not None:
                T = check_transform(limb.transform, f"{where}: transform")
                COORDINATE.check_array(T[:3, 3], f"{where}: transform position")
            return
        if limb.transform is not None:
            raise ModelError(f"{where}: only a root may have a transform; this limb has a parent")
        if not isinstance(limb.parent, str) or limb.parent not in self.index:
            raise ModelError(f"{where}: unknown parent '{shown(str(limb.parent))}'")
        parent_shape = self.limb(limb.parent).shape
        for label, pair, shape_name in (
            ("parent_points", limb.parent_points, parent_shape),
            ("points", limb.points, limb.shape),
        ):
            self._check_hinge(where, label, pair, shape_name)

    def _check_mimic(self, limb: Limb) -> None:
        where = f"limb '{limb.name}': mimic"
        m = limb.mimic
        if not isinstance(m, Mimic):
            raise ModelError(f"{where} must be a Mimic")
        if not limb.moves:
            raise ModelError(f"{where} is only for a revolute or prismatic joint")
        JOINT.check(m.multiplier, f"{where} multiplier")
        JOINT.check(m.offset, f"{where} offset")
        if m.limb not in self.index:
            raise ModelError(f"{where} names unknown limb '{m.limb}'")
        source = self.limb(m.limb)
        if m.limb == limb.name or source.mimic is not None:
            raise ModelError(
                f"{where} names limb '{m.limb}', which is itself a mimic (follow its source)"
            )
        if not source.moves:
            raise ModelError(f"{where} names limb '{m.limb}', which has no joint that moves")
        if source.joint != limb.joint:
            raise ModelError(
                f"{where} names limb '{m.limb}', a {source.joint} joint; this is {limb.joint}"
            )
        if limb.drive is not None:
            raise ModelError(f"limb '{limb.name}': a mimic follows another limb and has no drive")

    def _check_hinge(self, where: str, label: str, pair: object, shape_name: str) -> None:
        if pair is None:
            raise ModelError(f"{where}: {label} is missing (a child needs its hinge points)")
        if (
            not isinstance(pair, tuple | list)
            or len(pair) != 2
            or not all(isinstance(i, int) and not isinstance(i, bool) for i in pair)
        ):
            raise ModelError(f"{where}: {label} must be two point indices [primary, secondary]")
        points = self.shapes[shape_name].points
        for role, i in zip(("primary", "secondary"), pair, strict=True):
            if not 0 <= i < len(points):
                raise ModelError(
                    f"{where}: {label} {role} point {i} is out of range for shape "
                    f"'{shape_name}' ({len(points)} points)"
                )
        if pair[0] == pair[1]:
            raise ModelError(f"{where}: {label} has primary and secondary the same point {pair[0]}")
        if np.linalg.norm(points[pair[1]] - points[pair[0]]) <= TOL.length:
            raise ModelError(
                f"{where}: {label} {list(pair)} is a zero-length hinge (the two points of "
                f"shape '{shape_name}' coincide)"
            )

    def _check_acyclic(self) -> None:
        state: dict[str, int] = {}  # 1 = on the current path, 2 = done
        for start in self.limbs:
            path: list[str] = []
            name: str | None = start.name
            while name is not None and state.get(name) != 2:
                if state.get(name) == 1:
                    loop = path[path.index(name) :] + [name]
                    raise ModelError(
                        f"limb '{name}' is in a closed chain ({' -> '.join(loop)}); "
                        "an assembly must be a tree"
                    )
                state[name] = 1
                path.append(name)
                name = self.limb(name).parent
            for n in path:
                state[n] = 2

    @cached_property
    def order(self) -> NDArray[np.int64]:
        """Limb positions, every parent before its children (stable in file order)."""
        depth = self.depth
        return np.argsort(depth, kind="stable")

    @cached_property
    def depth(self) -> NDArray[np.int64]:
        """(L,) int: 0 for a root, its parent's depth + 1 otherwise."""
        parent = self.parent_index.tolist()
        depth = [-1] * len(parent)
        for i in range(len(parent)):
            path = []
            j = i
            while j >= 0 and depth[j] < 0:
                path.append(j)
                j = parent[j]
            d = depth[j] if j >= 0 else -1
            for k in reversed(path):
                d += 1
                depth[k] = d
        return np.array(depth, dtype=np.int64)


def _name_pairs(pairs: Iterable[Iterable[str]]) -> tuple[tuple[str, str], ...]:
    """``pairs`` as a tuple of (name, name), or a ModelError naming the pair that is not."""
    if isinstance(pairs, str | bytes | Mapping) or not isinstance(pairs, Iterable):
        raise ModelError('allowed_collisions must be a list of limb pairs [["a", "b"], ...]')
    out = []
    for k, pair in enumerate(pairs):
        items = list(pair) if isinstance(pair, list | tuple) else None
        if items is None or len(items) != 2 or not all(isinstance(n, str) for n in items):
            raise ModelError(f"allowed_collisions pair {k} must be two limb names [\"a\", \"b\"]")
        out.append((items[0], items[1]))
    return tuple(out)


def _check_value(limb: Limb) -> None:
    """A limb's value is a finite number within its limits (the limits already checked)."""
    where = f"limb '{limb.name}'"
    JOINT.check(limb.value, f"{where}: value")
    if limb.limits is not None:
        lo, hi = limb.limits
        if not lo - TOL.limit <= limb.value <= hi + TOL.limit:
            raise ModelError(f"{where}: {outside_words(limb, limb.value)}")


def outside_words(limb: Limb, x: float) -> str:
    """"value X is outside its limits [LO, HI]" (a limb with limits) in the file's units
    (rad or m) and, for a revolute joint, in degrees too (as the page shows them)."""
    assert limb.limits is not None, "only a limb with limits has a value outside them"
    lo, hi = limb.limits
    if limb.joint == "prismatic":
        return f"value {x:g} m is outside its limits [{lo:g}, {hi:g}] m"
    deg = np.degrees
    return (f"value {x:g} rad ({deg(x):.4g}°) is outside its limits [{lo:g}, {hi:g}] rad "
            f"([{deg(lo):.4g}°, {deg(hi):.4g}°])")


def _check_physics(limb: Limb) -> None:
    """A limb's ``effort`` and ``velocity`` (positive, only on a joint that moves) and
    its ``payload`` (a Payload)."""
    where = f"limb '{limb.name}'"
    for name, bound in (("effort", EFFORT), ("velocity", VELOCITY)):
        value = getattr(limb, name)
        if value is None:
            continue
        if not limb.moves:
            raise ModelError(f"{where}: {name} is only for a revolute or prismatic joint")
        check_limit(value, f"{where}: {name}", bound)
    if limb.payload is not None and not isinstance(limb.payload, Payload):
        raise ModelError(f"{where}: payload must be a Payload")
