"""A motor moving a load through a gearbox and a mechanism (book 9.1.2, 9.1.3).

The mechanism reduces to the *effective pulley* ``r``: the distance the load
moves per radian of motor, gearbox included.

========  ==============================  =========================
kind      r                               load, standing load
========  ==============================  =========================
pulley    radius / ratio  (m/rad)         mass kg, force N
rack      pinion radius / ratio  (m/rad)  mass kg, force N
screw     lead / (2π ratio)  (m/rad)      mass kg, force N
gear      1 / ratio  (rad/rad)            inertia kg m², torque N m
========  ==============================  =========================

``ratio`` is the gearbox's motor turns per output turn. ``gear`` is a plain
gear ratio on a revolute joint; everything below then reads with the load's
inertia for M, radians for metres and torque for force.

An efficiency η (lead screws are poor) scales what the motor feels: the load's
inertia reflects as ``M r² / η`` and a standing force F as the motor torque
``F r / η``. From these, with τ_s the stall torque, I the rotor inertia and
ω0 the no-load speed:

- peak acceleration from rest ``a = r (τ_s − F r/η) / (I + M r²/η)``
  (the book's ``r (k V / R) / (I + M r²)`` when F = 0, η = 1);
- the matched pulley ``M r²/η = I``, which makes ``a`` greatest;
- top speed ``r ω0 (1 − τ_load/τ_s)``, the load moving at the steady speed
  where motor torque meets the standing torque;
- holding the standing torque at rest: current ``τ/k_T``, heat ``i² R``, and
  (book) the supply power of a linear drive at rated voltage, ``τ ω0``.

Multiplying the gear ratio by n from the match divides r by n and scales the
peak acceleration by ``2n / (1 + n²)``: 0.8 at n = 2, one half at n = 2 + √3
(the book's 3.7). Every function of r broadcasts over numpy arrays.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from app.engine.errors import ModelError, check_fields
from app.engine.motor import Motor, positive
from app.engine.transforms import Array

MECHANISMS = ("gear", "pulley", "rack", "screw")
#: Gear-ratio factors (times the matched ratio) of :func:`ratio_table`; 2 + √3
#: is where the peak acceleration falls to one half (the book's "3.7").
RATIO_FACTORS = (0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 2 + math.sqrt(3), 5.0, 10.0)
#: Default share of the top speed that a planned move may use (see Drive).
SPEED_FRACTION = 0.5

_DRIVE_KEYS = {
    "motor", "ratio", "mechanism", "radius", "lead", "efficiency", "load", "standing",
    "speed_fraction", "max_jerk",
}
_MOTOR_KEYS = {
    "voltage", "stall_torque", "no_load_rpm", "resistance", "rotor_inertia", "efficiency",
}
_MOTOR_NEEDS = ("voltage", "stall_torque", "no_load_rpm", "resistance")


def load_figures(
    motor: Motor, r: ArrayLike, load: float, *, standing: float = 0.0, efficiency: float = 1.0
) -> dict[str, Array]:
    """What a motor does to a load through effective pulley(s) ``r`` (any shape).

    Returns arrays shaped like ``r``: ``max_acceleration`` (peak from rest,
    m/s² or rad/s²), ``top_speed`` (m/s or rad/s; 0 when the motor cannot hold
    the standing load), ``standing_torque`` (N m at the motor),
    ``holding_current`` (A), ``holding_heat`` (W, i² R) and
    ``holding_supply_power`` (W, the book's ``τ ω0``).
    """
    r = np.asarray(r, dtype=np.float64)
    tau_load = standing * r / efficiency
    inertia = motor.rotor_inertia + load * r**2 / efficiency
    with np.errstate(divide="ignore", invalid="ignore"):
        accel = np.where(inertia > 0, r * (motor.stall_torque - tau_load) / inertia, np.inf)
    current = tau_load / motor.k_t
    return {
        "max_acceleration": accel,
        "top_speed": np.maximum(r * motor.speed_at_torque(tau_load), 0.0),
        "standing_torque": tau_load,
        "holding_current": current,
        "holding_heat": current**2 * motor.resistance,
        "holding_supply_power": tau_load * motor.no_load_speed,
    }


def matched_pulley(motor: Motor, load: float, efficiency: float = 1.0) -> float:
    """The r with ``M r² / η = I`` (greatest peak acceleration), or nan without M and I."""
    if load <= 0 or motor.rotor_inertia <= 0:
        return math.nan
    return math.sqrt(efficiency * motor.rotor_inertia / load)


def ratio_table(
    motor: Motor,
    load: float,
    *,
    standing: float = 0.0,
    efficiency: float = 1.0,
    factors: ArrayLike = RATIO_FACTORS,
) -> dict[str, Array]:
    """The compromise between acceleration, speed and holding, around the match.

    Row k multiplies the matched gear ratio by ``factors[k]`` (r = r_match /
    factor). Columns: ``factor``, ``pulley`` (r), ``relative_acceleration``
    (to the match) and the :func:`load_figures`. Empty without a load mass and
    a rotor inertia (no match to go around).
    """
    r0 = matched_pulley(motor, load, efficiency)
    f = np.asarray(factors, dtype=np.float64) if math.isfinite(r0) else np.zeros(0)
    r = r0 / f
    out = {"factor": f, "pulley": r}
    out.update(load_figures(motor, r, load, standing=standing, efficiency=efficiency))
    best = load_figures(motor, r0, load, standing=standing, efficiency=efficiency)
    out["relative_acceleration"] = out["max_acceleration"] / best["max_acceleration"]
    return out


def default_jerk(speed: ArrayLike, acceleration: ArrayLike) -> Array:
    """The jerk limit used when none is given: ``4 a² / v``, so that each
    acceleration ramp takes a quarter of the time to reach full speed."""
    a = np.asarray(acceleration, dtype=np.float64)
    return 4 * a**2 / np.asarray(speed, dtype=np.float64)


def effective_pulley(kind: str, ratio: float, radius: float | None, lead: float | None) -> float:
    """r for a mechanism (see the module table): m/rad, or rad/rad for ``gear``."""
    if kind == "gear":
        return 1.0 / ratio
    if kind == "screw":
        if lead is None:
            raise ModelError("a screw drive needs its lead (metres per turn)")
        return lead / (2 * math.pi * ratio)
    if radius is None:
        raise ModelError(f"a {kind} drive needs its radius (metres)")
    return radius / ratio


@dataclass(frozen=True)
class Drive:
    """A joint's motor, gearbox and mechanism, and the load it moves.

    motor : Motor; ratio : motor turns per output turn; mechanism : one of
    MECHANISMS; radius (pulley, rack) or lead (screw), metres; efficiency : η;
    load : kg (linear) or kg m² (gear); standing : N or N m, a force that is
    always there (gravity on a vertical axis, a cutting force);
    speed_fraction : the share of the top speed a planned move may use;
    max_jerk : optional jerk limit for smooth profiles (units/s³).

    A planned move gets :attr:`speed_limit` and :attr:`acceleration_limit`:
    because the torque falls along the torque–speed line, the acceleration
    allowed is the one still available at the planned top speed, so the limit
    holds all the way to it. The default fraction one half runs the motor
    up to the speed of its greatest power.
    """

    motor: Motor
    ratio: float = 1.0
    mechanism: str = "gear"
    radius: float | None = None
    lead: float | None = None
    efficiency: float = 1.0
    load: float = 0.0
    standing: float = 0.0
    speed_fraction: float = SPEED_FRACTION
    max_jerk: float | None = None

    @classmethod
    def from_dict(cls, data: object, where: str = "drive") -> Drive:
        """Check and build a drive from its JSON object; errors name ``where``."""
        if not isinstance(data, Mapping):
            raise ModelError(f"{where} must be an object with a motor and a mechanism")
        check_fields(data, _DRIVE_KEYS, where)
        m = data.get("motor")
        if not isinstance(m, Mapping):
            raise ModelError(f"{where}: motor must be an object with the motor's datasheet")
        check_fields(m, _MOTOR_KEYS, f"{where}: motor")
        missing = [k for k in _MOTOR_NEEDS if k not in m]
        if missing:
            raise ModelError(f"{where}: motor has no {missing[0]}")
        motor = Motor.create(where=f"{where}: motor", **m)
        kind = data.get("mechanism", "gear")
        if kind not in MECHANISMS:
            raise ModelError(
                f"{where}: unknown mechanism {kind!r} (use {', '.join(MECHANISMS)})"
            )
        need = {"pulley": "radius", "rack": "radius", "screw": "lead"}.get(kind)
        for name in ("radius", "lead"):
            if name in data and name != need:
                raise ModelError(f"{where}: a {kind} mechanism has no {name}")
        if need is not None and need not in data:
            raise ModelError(f"{where}: a {kind} mechanism needs its {need} (metres)")
        eff = positive(data.get("efficiency", 1.0), f"{where}: efficiency")
        fraction = positive(data.get("speed_fraction", SPEED_FRACTION), f"{where}: speed_fraction")
        for name, x in (("efficiency", eff), ("speed_fraction", fraction)):
            if x > 1 or (name == "speed_fraction" and x == 1):
                raise ModelError(f"{where}: {name} must be below 1, not {x:g}")
        jerk = data.get("max_jerk")
        drive = cls(
            motor=motor,
            ratio=positive(data.get("ratio", 1.0), f"{where}: ratio"),
            mechanism=kind,
            radius=positive(data["radius"], f"{where}: radius") if need == "radius" else None,
            lead=positive(data["lead"], f"{where}: lead") if need == "lead" else None,
            efficiency=eff,
            load=positive(data.get("load", 0.0), f"{where}: load", allow_zero=True),
            standing=positive(data.get("standing", 0.0), f"{where}: standing", allow_zero=True),
            speed_fraction=fraction,
            max_jerk=None if jerk is None else positive(jerk, f"{where}: max_jerk"),
        )
        if drive.motor.rotor_inertia + drive.load == 0:
            raise ModelError(f"{where}: needs a load or a motor rotor_inertia (both are zero)")
        need_torque = drive.figures()["standing_torque"]
        if need_torque >= motor.stall_torque:
            raise ModelError(
                f"{where}: the standing load needs {need_torque:.4g} N m at the motor, at or "
                f"above its stall torque {motor.stall_torque:.4g} N m; raise the ratio"
            )
        return drive

    def to_dict(self) -> dict:
        out: dict = {
            "motor": self.motor.to_dict(), "ratio": self.ratio, "mechanism": self.mechanism,
        }
        for name in ("radius", "lead", "max_jerk"):
            if getattr(self, name) is not None:
                out[name] = getattr(self, name)
        out.update(
            efficiency=self.efficiency,
            load=self.load,
            standing=self.standing,
            speed_fraction=self.speed_fraction,
        )
        return out

    @property
    def rotary(self) -> bool:
        """True for a gear on a revolute joint; the others drive prismatic joints."""
        return self.mechanism == "gear"

    @property
    def pulley(self) -> float:
        """Effective pulley r (m or rad of load per radian of motor)."""
        return effective_pulley(self.mechanism, self.ratio, self.radius, self.lead)

    def figures(self) -> dict[str, float]:
        """:func:`load_figures` at this drive's r, as floats."""
        f = load_figures(
            self.motor, self.pulley, self.load, standing=self.standing, efficiency=self.efficiency
        )
        return {k: float(v) for k, v in f.items()}

    @property
    def matched_ratio(self) -> float:
        """The gear ratio that would match this load (nan without load or rotor inertia)."""
        return self.ratio * self.pulley / matched_pulley(self.motor, self.load, self.efficiency)

    @property
    def speed_limit(self) -> float:
        """speed_fraction × top speed (m/s or rad/s)."""
        return self.speed_fraction * self.figures()["top_speed"]

    @property
    def acceleration_limit(self) -> float:
        """Acceleration still available at :attr:`speed_limit` (m/s² or rad/s²)."""
        r, f = self.pulley, self.figures()
        omega = self.speed_limit / r
        inertia = self.motor.rotor_inertia + self.load * r**2 / self.efficiency
        spare = float(self.motor.torque(omega)) - f["standing_torque"]
        return r * spare / inertia if inertia > 0 else math.inf

    @property
    def jerk_limit(self) -> float:
        """max_jerk, or by default :func:`default_jerk`."""
        if self.max_jerk is not None:
            return self.max_jerk
        return float(default_jerk(self.speed_limit, self.acceleration_limit))
