"""A permanent-magnet DC motor from its datasheet (book section 9.1.1 and 9.1.2).

Units: volts, newton-metres, radians per second, ohms, kg m², watts, seconds.
The datasheet gives the rated voltage ``V``, the stall torque, the no-load
speed ``ω0`` and the winding resistance ``R``; from them

- ``k_V = V / ω0`` (V s/rad): the back-emf per radian per second;
- ``k_T = stall_torque · R / V`` (N m/A): the torque per ampere.

The book shows that the two are one constant k (mechanical power out is both
``k_T ω i`` and ``k_V ω i``); a datasheet whose numbers make them differ by
more than :data:`K_MISMATCH` gets a warning. Formulas keep the two apart
where the physics does (torque uses ``k_T``, back-emf ``k_V``), so the
datasheet's own torque–speed line ``τ = τ_stall (1 − ω/ω0)`` holds exactly.
Functions of speed broadcast over numpy arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from app.engine.bounds import MOTOR
from app.engine.errors import ModelError
from app.engine.transforms import Array

#: Standard gravity as the book rounds it (1 kilogram force = 9.81 newtons).
G = 9.81
#: Relative difference between k_V and k_T above which a datasheet is suspect.
K_MISMATCH = 0.10
RPM = 2 * math.pi / 60  # rad/s per rev/min


def positive(value: object, field: str, *, allow_zero: bool = False) -> float:
    """``value`` as a finite float > 0 (or >= 0), else ModelError naming ``field``."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ModelError(f"{field} must be a number, not {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ModelError(f"{field} is not a finite number")
    if x < 0 or (x == 0 and not allow_zero):
        bound = "zero or more" if allow_zero else "more than zero"
        raise ModelError(f"{field} must be {bound}, not {x:g}")
    return x


@dataclass(frozen=True)
class Motor:
    """A PM DC motor. Build it with :meth:`create` (checked), which takes rpm.

    voltage : V (rated); stall_torque : N m; no_load_speed : rad/s;
    resistance : ohm; rotor_inertia : kg m²; efficiency : 0 < η <= 1 or None
    (the datasheet's overall efficiency, used only for the supply power a
    mechanical output needs).
    """

    voltage: float
    stall_torque: float
    no_load_speed: float
    resistance: float
    rotor_inertia: float = 0.0
    efficiency: float | None = None

    @classmethod
    def create(
        cls,
        *,
        voltage: object,
        stall_torque: object,
        no_load_rpm: object,
        resistance: object,
        rotor_inertia: object = 0.0,
        efficiency: object = None,
        where: str = "motor",
    ) -> Motor:
        """Check the datasheet figures (positive, within app.engine.bounds.MOTOR);
        errors name ``where`` and the field."""
        eff = None
        if efficiency is not None:
            eff = positive(efficiency, f"{where}: efficiency")
            if eff > 1:
                raise ModelError(f"{where}: efficiency must be at most 1, not {eff:g}")
        def figure(name: str, value: object, allow_zero: bool = False) -> float:
            field = f"{where}: {name}"
            return MOTOR[name].check(positive(value, field, allow_zero=allow_zero), field)

        return cls(
            voltage=figure("voltage", voltage),
            stall_torque=figure("stall_torque", stall_torque),
            no_load_speed=figure("no_load_rpm", no_load_rpm) * RPM,
            resistance=figure("resistance", resistance),
            rotor_inertia=figure("rotor_inertia", rotor_inertia, allow_zero=True),
            efficiency=eff,
        )

    def to_dict(self) -> dict:
        """The datasheet form that :meth:`create` reads back (speed in rpm)."""
        out: dict = {
            "voltage": self.voltage,
            "stall_torque": self.stall_torque,
            "no_load_rpm": self.no_load_rpm,
            "resistance": self.resistance,
            "rotor_inertia": self.rotor_inertia,
        }
        if self.efficiency is not None:
            out["efficiency"] = self.efficiency
        return out

    # -- constants -------------------------------------------------------------
    @property
    def no_load_rpm(self) -> float:
        return self.no_load_speed / RPM

    @property
    def k_v(self) -> float:
        """Back-emf constant V / ω0, volts per rad/s."""
        return self.voltage / self.no_load_speed

    @property
    def k_t(self) -> float:
        """Torque constant stall_torque · R / V, N m per ampere."""
        return self.stall_torque * self.resistance / self.voltage

    @property
    def k_mismatch(self) -> float:
        """|k_V − k_T| / max(k_V, k_T): zero for a self-consistent datasheet."""
        return abs(self.k_v - self.k_t) / max(self.k_v, self.k_t)

    @property
    def warnings(self) -> tuple[str, ...]:
        if self.k_mismatch <= K_MISMATCH:
            return ()
        return (
            f"k_V = {self.k_v:.4g} V s/rad and k_T = {self.k_t:.4g} N m/A differ by "
            f"{100 * self.k_mismatch:.0f}%; they are one constant (book 9.1.1), so the "
            "datasheet's voltage, stall torque, no-load speed or resistance is suspect",
        )

    @property
    def stall_current(self) -> float:
        """V / R, amperes."""
        return self.voltage / self.resistance

    @property
    def max_power(self) -> float:
        """Greatest mechanical power, at half the no-load speed: τ_stall ω0 / 4, watts."""
        return self.stall_torque * self.no_load_speed / 4

    @property
    def speed_at_max_power(self) -> float:
        """ω0 / 2, rad/s (where the back-emf is V / 2)."""
        return self.no_load_speed / 2

    @property
    def time_constant(self) -> float:
        """Unloaded time constant I R / k² (k² = k_T k_V), seconds."""
        return self.rotor_inertia * self.resistance / (self.k_t * self.k_v)

    # -- functions of speed (broadcast) ----------------------------------------
    def current(self, speed: ArrayLike) -> Array:
        """i = (V − k_V ω) / R at motor speed ω (rad/s), amperes, full voltage."""
        return (self.voltage - self.k_v * np.asarray(speed, dtype=np.float64)) / self.resistance

    def torque(self, speed: ArrayLike) -> Array:
        """The torque–speed line k_T i = τ_stall (1 − ω/ω0), N m."""
        return self.k_t * self.current(speed)

    def power(self, speed: ArrayLike) -> Array:
        """Mechanical output k_T ω (V − k_V ω) / R, watts."""
        return self.torque(speed) * np.asarray(speed, dtype=np.float64)

    def heat(self, speed: ArrayLike) -> Array:
        """Power dissipated in the winding, i² R, watts."""
        return self.current(speed) ** 2 * self.resistance

    def speed_at_torque(self, torque: ArrayLike) -> Array:
        """Steady speed at full voltage against a load torque: ω0 (1 − τ/τ_stall)."""
        return self.no_load_speed * (1 - np.asarray(torque, dtype=np.float64) / self.stall_torque)

    def supply_power(self, mechanical_power: ArrayLike) -> Array:
        """Supply power a mechanical output needs at the datasheet efficiency (1 if none)."""
        return np.asarray(mechanical_power, dtype=np.float64) / (self.efficiency or 1.0)


def lift_power(mass: ArrayLike, speed: ArrayLike) -> Array:
    """Mechanical power to lift ``mass`` (kg) at ``speed`` (m/s): m g v, watts (9.1)."""
    return np.asarray(mass, dtype=np.float64) * G * np.asarray(speed, dtype=np.float64)
