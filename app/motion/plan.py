"""A planned motion sampled over time, and its CSV and JSON export.

The one result type of :mod:`app.motion.coordinated` and :mod:`app.motion.cartesian`, shaped for a
server and a timeline: every array is indexed by sample first.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.csv_table import csv_column
from app.engine.errors import ModelError
from app.engine.transforms import Array
from app.motion.trajectory import LIMIT_KINDS, PROFILES

#: Default sampling interval of a plan (seconds), and the most samples a plan has.
DT = 0.01
MAX_SAMPLES = 1_000_000
MOTION_FORMAT = "robot-builder.motion"


@dataclass(frozen=True)
class Segment:
    """One move of a motion: from keyframe ``start`` to ``goal`` (names, or
    None for a raw joint vector), between ``t0`` and ``t1`` seconds."""

    start: str | None
    goal: str | None
    kind: str
    t0: float
    t1: float


@dataclass(frozen=True, eq=False)
class Plan:
    """A sampled motion. Shapes: times (N,); positions, velocities,
    accelerations (N, J); limiting (N,) joint index (-1 where nothing moves);
    limit_kind (N,) str, one of LIMIT_KINDS or ""; limits (J, 3) the speed,
    acceleration and jerk limits used (jerk inf for a trapezoid); tool
    (N, 3) the tool point for straight-line moves, else None; units (J,)
    each joint's position unit, "rad" or "m" (app.engine.csv_table.joint_units;
    velocities are that per second, accelerations per second squared), () for
    a plan made from bare joint names, which has no CSV form."""

    joint_names: tuple[str, ...]
    times: Array
    positions: Array
    velocities: Array
    accelerations: Array
    limiting: NDArray[np.int64]
    limit_kind: np.ndarray
    limits: Array
    profile: str
    segments: tuple[Segment, ...] = ()
    tool: Array | None = field(default=None)
    units: tuple[str, ...] = ()

    @classmethod
    def at_rest(
        cls, joint_names: Sequence[str], q: ArrayLike, limits: ArrayLike, profile: str
    ) -> Plan:
        """A motion that stays at ``q`` (J,): one sample at time 0."""
        q = np.asarray(q, dtype=np.float64)[None, :]
        zero = np.zeros_like(q)
        return cls(
            tuple(joint_names),
            np.zeros(1),
            q,
            zero,
            zero,
            np.array([-1]),
            np.array([""]),
            np.asarray(limits, dtype=np.float64),
            profile,
        )

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def limiting_names(self) -> list[str | None]:
        """The limiting joint's name at every sample (None where nothing moves)."""
        return [self.joint_names[i] if i >= 0 else None for i in self.limiting.tolist()]

    def peak_usage(self) -> Array:
        """(J, 2): each joint's largest |velocity| and |acceleration| over its limits."""
        peaks = np.stack([np.abs(self.velocities).max(0), np.abs(self.accelerations).max(0)], -1)
        return peaks / self.limits[:, :2]

    def limiting_runs(self) -> list[tuple[float, float, str | None, str]]:
        """Where each axis limits the motion: runs of samples with the same
        limiting joint and kind, as (t_start, t_end, joint or None, kind)."""
        names, kinds = self.limiting_names(), self.limit_kind.tolist()
        runs: list[tuple[float, float, str | None, str]] = []
        for t, who, kind in zip(self.times.tolist(), names, kinds, strict=True):
            if runs and runs[-1][2:] == (who, kind):
                runs[-1] = (runs[-1][0], t, who, kind)
            else:
                runs.append((t, t, who, kind))
        return runs

    def to_dict(self) -> dict:
        """JSON form (format robot-builder.motion): infinite limits become null."""
        def finite(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        out = {
            "format": MOTION_FORMAT,
            "version": 1,
            "profile": self.profile,
            "duration": self.duration,
            "joints": list(self.joint_names),
            "limits": {
                n: dict(zip(LIMIT_KINDS, map(finite, row), strict=True))
                for n, row in zip(self.joint_names, self.limits.tolist(), strict=True)
            },
            "segments": [vars(s).copy() for s in self.segments],
            "times": self.times.tolist(),
            "positions": self.positions.tolist(),
            "velocities": self.velocities.tolist(),
            "accelerations": self.accelerations.tolist(),
            "limiting": self.limiting_names(),
            "limit_kind": self.limit_kind.tolist(),
        }
        if self.tool is not None:
            out["tool"] = self.tool.tolist()
        out["units"] = self.units_dict()
        return out

    def units_dict(self) -> dict:
        """The JSON form's units: ``time`` (and ``duration``, the segments' ``t0``/``t1``)
        in s, ``tool`` in m and, when the plan knows its joints' units (planned from the
        robot), each joint's ``positions`` ("rad" or "m"), ``velocities`` ("rad/s"),
        ``accelerations`` ("rad/s^2") and ``limits`` (``speed``, ``acceleration``,
        ``jerk``: "rad/s", "rad/s^2", "rad/s^3"); "m" for a prismatic joint."""
        units: dict = {"time": "s"}
        if self.tool is not None:
            units["tool"] = "m"
        if len(self.units) == len(self.joint_names):
            names = self.joint_names
            units["positions"] = dict(zip(names, self.units, strict=True))
            units["velocities"] = {n: f"{u}/s" for n, u in zip(names, self.units, strict=True)}
            units["accelerations"] = {n: f"{u}/s^2"
                                      for n, u in zip(names, self.units, strict=True)}
            units["limits"] = {n: {"speed": f"{u}/s", "acceleration": f"{u}/s^2",
                                   "jerk": f"{u}/s^3"}
                               for n, u in zip(names, self.units, strict=True)}
        return units

    def to_csv(self) -> str:
        """CSV: time, each joint's position then each joint's velocity, the
        limiting joint and its limit kind; one row a sample. The header gives
        each column's unit (app.engine.csv_table): ``time [s]``,
        ``JOINT_position [rad]`` (``[m]`` for a prismatic joint),
        ``JOINT_velocity [rad/s]`` (``[m/s]``), ``limiting``, ``limit``."""
        if len(self.units) != len(self.joint_names):
            raise ModelError("the motion does not know its joints' units (rad or m): "
                             "plan it from the robot to write it as CSV")
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        names = self.joint_names
        w.writerow(
            [csv_column("time", "s")]
            + [csv_column(f"{n}_position", u) for n, u in zip(names, self.units, strict=True)]
            + [csv_column(f"{n}_velocity", f"{u}/s")
               for n, u in zip(names, self.units, strict=True)]
            + ["limiting", "limit"]
        )
        table = np.column_stack([self.times, self.positions, self.velocities])
        for row, who, kind in zip(
            table.tolist(), self.limiting_names(), self.limit_kind.tolist(), strict=True
        ):
            w.writerow([repr(x) for x in row] + [who or "", kind])
        return buf.getvalue()


def sample_times(duration: float, dt: float = DT) -> Array:
    """(N,) evenly spaced times from 0 to ``duration`` inclusive, at most ``dt`` apart."""
    if not (dt > 0 and math.isfinite(dt)):
        raise ModelError(f"the sampling interval dt must be above zero, not {dt}")
    if duration <= 0:
        return np.zeros(1)
    if duration / dt > MAX_SAMPLES:
        raise ModelError(
            f"the motion takes {duration:.4g} s, over {MAX_SAMPLES} samples at dt = {dt:g} s; "
            "sample it less often (a larger dt) or allow faster axes"
        )
    return np.linspace(0.0, duration, max(2, math.ceil(duration / dt - 1e-9) + 1))


def check_profile(profile: str) -> None:
    if profile not in PROFILES:
        raise ModelError(f"unknown profile {profile!r} (use {' or '.join(PROFILES)})")
