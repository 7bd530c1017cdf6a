"""A part's mass, a limb's payload and limits, an assembly's gravity (docs/format.md,
"A part's physics").

What the file states, checked: :class:`Inertial` is a part's ``inertial`` in one of
three forms (explicit mass, centre and inertia; a density; a mass alone), and
:class:`Payload` a point mass a limb carries. The density and mass-alone forms need
the part's solid, which app.dynamics.mass computes; this module only checks the
numbers. Units: kg, metres, kg m² (about the centre of mass, along the shape's axes,
products as URDF writes them), kg/m³, m/s²; see docs/conventions.md, "Mass".
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.engine.bounds import COORDINATE, Bound
from app.engine.errors import ModelError, check_fields
from app.engine.motor import positive

#: The default gravity of an assembly (m/s², world z up).
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)
#: Bounds of the physics figures: far outside any robot, far inside float64.
MASS = Bound(0.0, 1e6, "kg")
DENSITY = Bound(0.0, 1e6, "kg/m³")
INERTIA = Bound(-1e6, 1e6, "kg m²")
EFFORT = Bound(0.0, 1e9, "N m or N")
VELOCITY = Bound(0.0, 1e6, "rad/s or m/s")
GRAVITY = Bound(-1e3, 1e3, "m/s²")
#: Relative slack (of the trace) allowed in the triangle inequality: a flat plate
#: meets it with equality, which rounding may break by a few ulps.
TRIANGLE_SLACK = 1e-9

_INERTIAL_KEYS = {"mass", "com", "inertia", "density"}
_PAYLOAD_KEYS = {"mass", "com"}


def inertia_matrix(six: NDArray[np.float64] | tuple[float, ...]) -> NDArray[np.float64]:
    """``[ixx, iyy, izz, ixy, ixz, iyz]`` -> the symmetric (3, 3) inertia matrix."""
    ixx, iyy, izz, ixy, ixz, iyz = (float(x) for x in six)
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def inertia_six(matrix: NDArray[np.float64]) -> tuple[float, ...]:
    """A symmetric (3, 3) inertia matrix -> ``(ixx, iyy, izz, ixy, ixz, iyz)``."""
    M = np.asarray(matrix, dtype=np.float64)
    return (float(M[0, 0]), float(M[1, 1]), float(M[2, 2]),
            float(M[0, 1]), float(M[0, 2]), float(M[1, 2]))


def check_mass_properties(where: str, mass: float, inertia: NDArray[np.float64]) -> None:
    """Refuse (ModelError naming ``where``) a mass that is not positive, an inertia
    (3, 3) that is not positive definite, or one that breaks the triangle inequality
    (ixx + iyy >= izz and the other two, on the diagonal and on the principal moments)."""
    if not mass > 0:
        raise ModelError(f"{where}: mass must be more than zero, not {mass:g}")
    I = np.asarray(inertia, dtype=np.float64)
    d = np.diag(I)
    slack = TRIANGLE_SLACK * max(float(np.trace(I)), 0.0)
    for k, name in enumerate(("izz", "iyy", "ixx")):
        a, b, c = d[[0, 0, 1][k]], d[[1, 2, 2][k]], d[[2, 1, 0][k]]
        if a + b < c - slack:
            others = {"izz": "ixx + iyy", "iyy": "ixx + izz", "ixx": "iyy + izz"}[name]
            raise ModelError(
                f"{where}: the inertia breaks the triangle inequality ({others} = {a + b:g} "
                f"is less than {name} = {c:g})"
            )
    moments = np.linalg.eigvalsh(I)
    if moments[0] <= 0:
        raise ModelError(
            f"{where}: the inertia is not positive definite (principal moments "
            f"{', '.join(f'{m:.6g}' for m in moments)} kg m²)"
        )
    if moments[0] + moments[1] < moments[2] - slack:
        raise ModelError(
            f"{where}: the inertia's principal moments {', '.join(f'{m:.6g}' for m in moments)}"
            " break the triangle inequality (the two smaller must add up to the largest)"
        )


def _vector(value: object, field: str) -> NDArray[np.float64]:
    if not isinstance(value, list | tuple | np.ndarray) or len(value) != 3:
        raise ModelError(f"{field} must be 3 numbers [x, y, z]")
    out = np.array([COORDINATE.check(x, field) for x in value], dtype=np.float64)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Inertial:
    """A part's ``inertial`` as written (docs/format.md, "A part's physics").

    ``kind`` is ``"explicit"`` (``mass`` kg, ``com`` (3,) m and ``inertia``
    (ixx, iyy, izz, ixy, ixz, iyz) kg m² about the centre of mass, shape axes),
    ``"density"`` (``density`` kg/m³: everything from the part's solid) or
    ``"mass"`` (``mass`` alone: the solid's distribution scaled to it).
    """

    kind: str
    mass: float | None = None
    com: NDArray[np.float64] | None = None
    inertia: tuple[float, ...] | None = None
    density: float | None = None

    @classmethod
    def from_dict(cls, data: object, where: str) -> Inertial:
        """Check and build one from its file form; errors name ``where`` (the part)."""
        if not isinstance(data, Mapping):
            raise ModelError(f'{where}: inertial must be an object such as {{"mass": 1.2, '
                             '"com": [0, 0, 0.1], "inertia": [...]}} or {"density": 2700}')
        check_fields(data, _INERTIAL_KEYS, f"{where}: inertial")
        keys = set(data)
        if keys == {"density"}:
            rho = DENSITY.check(positive(data["density"], f"{where}: inertial density"),
                                f"{where}: inertial density")
            return cls("density", density=rho)
        if keys == {"mass"}:
            return cls("mass", mass=_mass(data["mass"], where))
        if "density" in keys:
            raise ModelError(f"{where}: inertial density goes alone (mass, com and inertia "
                             "then come from the part's solid)")
        if "inertia" not in keys or "mass" not in keys:
            raise ModelError(f"{where}: inertial needs a mass and an inertia (and com), a "
                             "density alone, or a mass alone")
        return cls.explicit(where, _mass(data["mass"], where), data.get("com", [0, 0, 0]),
                            data["inertia"])

    @classmethod
    def explicit(cls, where: str, mass: float, com: object, inertia: object) -> Inertial:
        """An explicit inertial, checked (mass, triangle inequality, positive definite)."""
        c = _vector(com, f"{where}: inertial com")
        if not isinstance(inertia, list | tuple | np.ndarray) or len(inertia) != 6:
            raise ModelError(f"{where}: inertial inertia must be 6 numbers "
                             "[ixx, iyy, izz, ixy, ixz, iyz]")
        six = tuple(INERTIA.check(x, f"{where}: inertial inertia") for x in inertia)
        m = _mass(mass, where)
        check_mass_properties(f"{where}: inertial", m, inertia_matrix(six))
        return cls("explicit", mass=m, com=c, inertia=six)

    @property
    def matrix(self) -> NDArray[np.float64]:
        """(3, 3) inertia about the centre of mass (explicit form only)."""
        if self.inertia is None:
            raise ModelError(f"a {self.kind} inertial has no inertia of its own")
        return inertia_matrix(self.inertia)

    def to_dict(self) -> dict:
        if self.kind == "density":
            return {"density": self.density}
        if self.kind == "mass":
            return {"mass": self.mass}
        assert self.com is not None and self.inertia is not None  # explicit
        return {"mass": self.mass, "com": self.com.tolist(), "inertia": list(self.inertia)}


def _mass(value: object, where: str) -> float:
    return MASS.check(positive(value, f"{where}: inertial mass"), f"{where}: inertial mass")


@dataclass(frozen=True, eq=False)
class Payload:
    """A point mass a limb carries: ``mass`` kg at ``com`` (3,), the limb's shape
    coordinates, metres (what the gripper holds)."""

    mass: float
    com: NDArray[np.float64]

    @classmethod
    def from_dict(cls, data: object, where: str) -> Payload:
        if not isinstance(data, Mapping) or "mass" not in data:
            raise ModelError(f'{where}: payload must be {{"mass": kg, "com": [x, y, z]}}')
        check_fields(data, _PAYLOAD_KEYS, f"{where}: payload")
        field = f"{where}: payload mass"
        return cls(MASS.check(positive(data["mass"], field), field),
                   _vector(data.get("com", [0, 0, 0]), f"{where}: payload com"))

    def to_dict(self) -> dict:
        return {"mass": self.mass, "com": self.com.tolist()}


def check_limit(value: object, field: str, bound: Bound) -> float:
    """An ``effort`` or ``velocity`` limit: a finite number above zero within ``bound``."""
    return bound.check(positive(value, field), field)


def check_gravity(value: object) -> tuple[float, float, float]:
    """An assembly's ``gravity``: 3 finite numbers in m/s² (each within GRAVITY)."""
    if not isinstance(value, list | tuple | np.ndarray) or len(value) != 3:
        raise ModelError("gravity must be 3 numbers [gx, gy, gz] in m/s²")
    gx, gy, gz = (GRAVITY.check(x, "gravity") for x in value)
    return (gx, gy, gz)
