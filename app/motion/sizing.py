"""A drive's motor, sampled for plotting, and where a planned motion runs it (book 9.1).

:func:`drive_analysis` gathers for one :class:`app.engine.drive.Drive` what a motor
panel shows: the datasheet constants, the torque–speed line, the output power
and the heat sampled from stall to no-load speed, the drive's figures and
limits, the table of the compromise against the gear ratio, and operating
points on the torque–speed plane. All in SI units at the motor shaft (rad/s,
N·m, W) unless named for the load (m/s or rad/s of the joint).

The torque a motion asks of the motor at a sample with joint speed v and
acceleration a is ``τ_L + J |a| / r`` with ``J = I + M r² / η`` (the reflected
inertia) and the standing torque ``τ_L``; its speed is ``|v| / r``. A point
under the torque–speed line can be reached at full voltage.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from app.engine.drive import RATIO_FACTORS, Drive, matched_pulley, ratio_table

#: Samples of each curve, from stall (0) to the no-load speed.
CURVE_SAMPLES = 101


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def motor_curves(drive: Drive, samples: int = CURVE_SAMPLES) -> dict[str, list[float]]:
    """``speed`` (motor rad/s, 0 to ω0) and, at each, ``torque`` (N m), ``current`` (A),
    ``power`` (output, W) and ``heat`` (i² R, W)."""
    m = drive.motor
    w = np.linspace(0.0, m.no_load_speed, samples)
    return {
        "speed": w.tolist(),
        "torque": m.torque(w).tolist(),
        "current": m.current(w).tolist(),
        "power": m.power(w).tolist(),
        "heat": m.heat(w).tolist(),
    }


def demand(drive: Drive, velocity: ArrayLike, acceleration: ArrayLike) -> tuple[np.ndarray, ...]:
    """Motor speed ``|v| / r`` and torque ``τ_L + J |a| / r`` for joint velocities and
    accelerations (any shape, broadcast), as (speed, torque) arrays."""
    r = drive.pulley
    inertia = drive.motor.rotor_inertia + drive.load * r**2 / drive.efficiency
    speed = np.abs(np.asarray(velocity, dtype=np.float64)) / r
    torque = drive.figures()["standing_torque"] + inertia * np.abs(np.asarray(acceleration)) / r
    return speed, torque


def _point(drive: Drive, label: str, speed: float, torque: float, time: float | None) -> dict:
    return {
        "label": label,
        "time": time,
        "speed": float(speed),
        "torque": float(torque),
        "power": float(speed * torque),
        "available_torque": float(drive.motor.torque(speed)),
        "within": bool(torque <= drive.motor.torque(speed) + 1e-9),
    }


def operating_points(
    drive: Drive,
    times: ArrayLike | None = None,
    velocity: ArrayLike | None = None,
    acceleration: ArrayLike | None = None,
) -> list[dict]:
    """The drive's design point (its speed limit, and the torque its acceleration limit
    takes there: on the torque–speed line) and, given a planned joint's samples (N,),
    the planned peak speed and peak torque."""
    v_lim = drive.speed_limit
    design = demand(drive, v_lim, drive.acceleration_limit)
    points = [_point(drive, "design limit", float(design[0]), float(design[1]), None)]
    if times is not None and velocity is not None and acceleration is not None:
        t = np.asarray(times, dtype=np.float64)
        speed, torque = demand(drive, velocity, acceleration)
        for label, k in (("planned peak speed", int(np.argmax(speed))),
                         ("planned peak torque", int(np.argmax(torque)))):
            points.append(_point(drive, label, speed[k], torque[k], float(t[k])))
    return points


def drive_table(drive: Drive) -> list[dict]:
    """:func:`app.engine.drive.ratio_table` for this drive's load, each row with its gear
    ``ratio``; the drive's own ratio gets a row too unless one is within 5% of it."""
    factors = np.array(RATIO_FACTORS)
    own = drive.ratio / drive.matched_ratio
    if math.isfinite(own) and np.all(np.abs(factors / own - 1) > 0.05):
        factors = np.sort(np.append(factors, own))
    table = ratio_table(
        drive.motor, drive.load, standing=drive.standing, efficiency=drive.efficiency,
        factors=factors,
    )
    ratio_per_pulley = drive.ratio * drive.pulley  # r is inversely proportional to the ratio
    rows = []
    for i in range(len(table["factor"])):
        row = {k: _finite(float(v[i])) for k, v in table.items()}
        row["ratio"] = _finite(ratio_per_pulley / float(table["pulley"][i]))
        rows.append(row)
    return rows


def drive_analysis(
    drive: Drive,
    times: ArrayLike | None = None,
    velocity: ArrayLike | None = None,
    acceleration: ArrayLike | None = None,
) -> dict:
    """Everything a motor panel shows for ``drive`` (see the module text), JSON-ready."""
    m = drive.motor
    half = m.speed_at_max_power
    return {
        "drive": drive.to_dict(),
        "motor": {
            "k_v": m.k_v,
            "k_t": m.k_t,
            "k_mismatch": m.k_mismatch,
            "stall_current": m.stall_current,
            "no_load_speed": m.no_load_speed,
            "max_power": m.max_power,
            "speed_at_max_power": half,
            "heat_at_max_power": float(m.heat(half)),
            "time_constant": m.time_constant,
        },
        "warnings": list(m.warnings),
        "pulley": drive.pulley,
        "matched_pulley": _finite(matched_pulley(m, drive.load, drive.efficiency)),
        "matched_ratio": _finite(drive.matched_ratio),
        "figures": {k: _finite(v) for k, v in drive.figures().items()},
        "limits": {
            "speed": drive.speed_limit,
            "acceleration": _finite(drive.acceleration_limit),
            "jerk": _finite(drive.jerk_limit),
        },
        "curves": motor_curves(drive),
        "operating_points": operating_points(drive, times, velocity, acceleration),
        "ratio_table": drive_table(drive),
    }
