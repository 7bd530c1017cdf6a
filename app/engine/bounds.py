"""The bounds every number and name must keep, whether it comes from a file or a request.

The model's constructors (app.engine.model, app.engine.drive, app.engine.motor)
check them, so a file that loads can be saved and a saved file can be loaded,
and the server's request schemas (app.server.schemas) state the same bounds at
the edge. Each refusal is one sentence (ModelError) that names the field and
the bound. Units: metres, radians, SI; see docs/conventions.md.

Why bounds at all: a finite number can still be absurd. A limit of 1e308
overflows the first product it enters (then status, solutions, workspace and
IK fail), a root at 1e308 breaks the renders, a drive ratio of 1e-300 makes
the planner's speeds infinite, a value of 1e29 breaks viser's slider. The
bounds below are far outside any robot this builder models and far inside
what float64 arithmetic carries through.
"""

from __future__ import annotations

import math
import unicodedata
from dataclasses import dataclass

import numpy as np

from app.engine.errors import ModelError

#: Longest name (of a robot, limb, shape, keyframe, tool, gesture), in characters.
MAX_NAME = 100
#: Most limbs (links) of one robot: files, imports (the CLI's too) and the session share it.
MAX_LIMBS = 5000
#: Bidirectional-text controls: they make a name read differently from what it is.
_BIDI = frozenset("\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069\u200e\u200f")


@dataclass(frozen=True)
class Bound:
    """A closed range ``[lo, hi]`` in ``unit``; :meth:`check` refuses anything else."""

    lo: float
    hi: float
    unit: str

    def check(self, value: object, field: str) -> float:
        """``value`` as a float within the bound, else ModelError naming ``field``."""
        x = number(value, field)
        if not self.lo <= x <= self.hi:
            raise ModelError(
                f"{field} is {x:g}, outside the allowed range [{self.lo:g}, {self.hi:g}]"
                f"{' ' + self.unit if self.unit else ''}"
            )
        return x

    def check_array(self, values: np.ndarray, field: str) -> None:
        """Every entry of a float array finite and within the bound (vectorised)."""
        bad = np.flatnonzero(~np.isfinite(values) | (values < self.lo) | (values > self.hi))
        if len(bad):
            flat = values.reshape(-1)
            self.check(float(flat[bad[0]]), f"{field} (entry {int(bad[0])})")


#: A coordinate or a length: a point of a shape, a root's position, a tool target.
COORDINATE = Bound(-1e3, 1e3, "m")
#: A joint value, datum or limit (radians for revolute joints, metres for prismatic).
JOINT = Bound(-1e3, 1e3, "(radians or metres)")
#: A drive (app.engine.drive): gearbox, mechanism and load.
DRIVE = {
    "ratio": Bound(1e-3, 1e6, "motor turns per output turn"),
    "radius": Bound(1e-6, 10.0, "m"),
    "lead": Bound(1e-6, 10.0, "m"),
    "load": Bound(0.0, 1e6, "kg or kg m²"),
    "standing": Bound(0.0, 1e7, "N or N m"),
    "max_jerk": Bound(1e-6, 1e12, "per s³"),
}
#: A motor's datasheet (app.engine.motor).
MOTOR = {
    "voltage": Bound(1e-3, 1e5, "V"),
    "stall_torque": Bound(1e-6, 1e6, "N m"),
    "no_load_rpm": Bound(1e-3, 1e6, "rpm"),
    "resistance": Bound(1e-6, 1e6, "ohm"),
    "rotor_inertia": Bound(0.0, 1e3, "kg m²"),
}


def number(value: object, field: str) -> float:
    """``value`` as a finite float (bools and strings refused), else ModelError."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ModelError(f"{field} must be a number, not {shown(repr(value))[:60]}")
    try:
        x = float(value)
    except OverflowError:  # an int too big for a float
        raise ModelError(f"{field} is not a finite number") from None
    if not math.isfinite(x):
        raise ModelError(f"{field} is not a finite number")
    return x


def shown(text: str) -> str:
    """``text`` safe to print or send: control characters, lone surrogates and
    bidirectional controls written as ``\\uXXXX``."""
    if all(_printable(c) for c in text):
        return text
    return "".join(c if _printable(c) else f"\\u{ord(c):04x}" for c in text)


def _printable(c: str) -> bool:
    return unicodedata.category(c) not in ("Cc", "Cs", "Zl", "Zp") and c not in _BIDI


def check_text(value: object, field: str, *, max_length: int = MAX_NAME) -> str:
    """A name: a non-blank string of at most ``max_length`` characters of valid
    Unicode, without control characters (nor lone surrogates, line separators or
    bidirectional controls). Returns it unchanged; else ModelError naming ``field``."""
    if not isinstance(value, str):
        raise ModelError(f"{field} must be a string, not {shown(repr(value))[:60]}")
    if not value.strip():
        raise ModelError(f"{field} must not be empty")
    if len(value) > max_length:
        raise ModelError(f"{field} has {len(value)} characters, over the limit of {max_length}")
    for i, c in enumerate(value):
        if _printable(c):
            continue
        what = ("a lone surrogate, which is not valid Unicode"
                if unicodedata.category(c) == "Cs" else "a control character")
        raise ModelError(f"{field} {shown(repr(value))} has {what} (U+{ord(c):04X}) "
                         f"at position {i}")
    return value
