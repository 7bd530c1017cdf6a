"""Design comparisons with reach maps (app.kinematics.reach_run): two designs on
one grid, and a sweep of one design parameter.

Both put every map on one grid, the box around the union of the designs'
reach spheres (voxel centres sit on multiples of the voxel edge, so two maps
of one voxel size line up voxel for voxel). A design parameter
(:class:`Variation`) is one of:

- ``LIMB.hinge.x`` (``.y``, ``.z``): the limb's hinge on its parent, moved so
  that its primary point P0 has that coordinate (metres, in the parent's
  shape coordinates); the secondary point P1 moves by as much, so the hinge
  keeps its direction;
- ``LIMB.lower`` / ``LIMB.upper``: a joint limit (radians or metres);
- ``LIMB.scale``: the limb's shape scaled about its own origin (its points,
  hence the hinges of the limbs on it: a longer or shorter link).

A shape that other limbs use too is copied for the one limb changed.
"""

from __future__ import annotations

import csv
import io
import os
import re
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from app.engine.csv_table import csv_column
from app.engine.edits import put_shape, update_limb
from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.kinematics.chain import Chain, chain_to_assembly
from app.kinematics.jacobian import Kinematics
from app.kinematics.reach import reach_sphere
from app.kinematics.reach_run import MapJob, Progress, ReachMap, run_map
from app.kinematics.workspace import points_png
from app.views.plot import line_plot_png
from app.views.projection import View

FIELDS = ("hinge.x", "hinge.y", "hinge.z", "lower", "upper", "scale")
#: At most this many designs in one sweep.
MAX_DESIGNS = 200
_VARY = re.compile(r"^(?P<limb>[^=]+?)\.(?P<field>hinge\.[xyz]|lower|upper|scale)"
                   r"=(?P<start>[^:]+):(?P<stop>[^:]+):(?P<count>[^:]+)$")


@dataclass(frozen=True)
class Variation:
    """``limb``'s ``field`` (one of FIELDS) from start to stop in ``count`` even steps."""

    limb: str
    field: str
    start: float
    stop: float
    count: int

    @classmethod
    def parse(cls, text: str) -> Variation:
        """``LIMB.FIELD=START:STOP:COUNT``."""
        m = _VARY.match(text.strip())
        if not m:
            raise ModelError(
                f"--vary {text!r} must be LIMB.FIELD=START:STOP:COUNT with FIELD one of "
                f"{', '.join(FIELDS)}"
            )
        try:
            start, stop = float(m["start"]), float(m["stop"])
            count = int(m["count"])
        except ValueError:
            raise ModelError(
                f"--vary {text!r}: START and STOP must be numbers, COUNT a whole number"
            ) from None
        if not (np.isfinite(start) and np.isfinite(stop)) or not 1 <= count <= MAX_DESIGNS:
            raise ModelError(
                f"--vary {text!r}: COUNT must be 1 to {MAX_DESIGNS} and START, STOP finite"
            )
        return cls(m["limb"], m["field"], start, stop, count)

    @property
    def values(self) -> np.ndarray:
        return np.linspace(self.start, self.stop, self.count)

    @property
    def label(self) -> str:
        return f"{self.limb}.{self.field}"

    def unit(self, model: Chain | Assembly) -> str | None:
        """The parameter's unit: "m" for a hinge coordinate and a prismatic joint's
        limit, "rad" for a revolute one's, None for a scale (a ratio)."""
        if self.field == "scale":
            return None
        if self.field in ("lower", "upper"):
            a = chain_to_assembly(model) if isinstance(model, Chain) else model
            if self.limb in a.index and a.limb(self.limb).joint == "revolute":
                return "rad"
        return "m"

    def apply(self, model: Chain | Assembly, value: float) -> Assembly:
        """The design with the parameter set to ``value`` (a chain is opened as its assembly)."""
        a = chain_to_assembly(model) if isinstance(model, Chain) else model
        if self.limb not in a.index:
            raise ModelError(f"--vary: there is no limb '{self.limb}'")
        limb = a.limb(self.limb)
        if self.field in ("lower", "upper"):
            if not limb.movable:
                raise ModelError(f"--vary: limb '{self.limb}' has no joint to limit")
            lo, hi = limb.limits if limb.limits is not None else (-np.inf, np.inf)
            lo, hi = (value, hi) if self.field == "lower" else (lo, value)
            if lo > hi:
                raise ModelError(
                    f"--vary: {self.label} = {value:g} puts the lower limit above the upper"
                )
            v = float(np.clip(limb.value, lo, hi))
            return update_limb(a, self.limb, {"limits": (float(lo), float(hi)), "value": v})
        if self.field == "scale":
            if value <= 0:
                raise ModelError(f"--vary: {self.label} must stay above 0, not {value:g}")
            a, name = _own_shape(a, self.limb)
            shape = a.shapes[name]
            return put_shape(a, name, replace(shape, points=shape.points * value))
        if limb.parent is None or limb.parent_points is None:
            raise ModelError(f"--vary: limb '{self.limb}' is a root; it has no hinge to move")
        a, name = _own_shape(a, limb.parent)
        shape = a.shapes[name]
        axis = "xyz".index(self.field[-1])
        p0, p1 = limb.parent_points
        points = shape.points.copy()
        shift = value - points[p0, axis]
        points[p0, axis] += shift
        if p1 != p0:
            points[p1, axis] += shift
        return put_shape(a, name, replace(shape, points=points))


def _own_shape(a: Assembly, limb: str) -> tuple[Assembly, str]:
    """The assembly with ``limb``'s shape its own (copied when another limb uses it)."""
    name = a.limb(limb).shape
    if sum(lb.shape == name for lb in a.limbs) == 1:
        return a, name
    copy = f"{name}~{limb}"
    a = put_shape(a, copy, a.shapes[name])
    return update_limb(a, limb, {"shape": copy}), copy


def design_bounds(kins: list[Kinematics]) -> tuple[float, ...]:
    """The box (x0, y0, z0, x1, y1, z1) around every design's reach sphere."""
    spheres = [reach_sphere(k) for k in kins]
    lo = np.min([s.centre - s.radius for s in spheres], axis=0)
    hi = np.max([s.centre + s.radius for s in spheres], axis=0)
    return (*map(float, lo), *map(float, hi))


#: The unit of each of :func:`summary`'s values (None: a count or a pure number;
#: manipulability's unit depends on the joints' kinds, so it has none).
SUMMARY_UNITS: dict[str, str | None] = {
    "voxels": None, "reached": None, "volume": "m^3", "mean_index": None,
    "best_manipulability": None,
}


def summary(m: ReachMap) -> dict:
    """Voxels reached, reachable volume (m³), mean index over the reached voxels,
    and the best manipulability."""
    r = m.reached
    return {
        "voxels": len(m.index),
        "reached": int(r.sum()),
        "volume": m.volume,
        "mean_index": float(m.index[r].mean()) if r.any() else 0.0,
        "best_manipulability": float(m.manipulability.max()) if len(m.index) else 0.0,
    }


def voxel_keys(centers: np.ndarray, voxel: float) -> np.ndarray:
    """One int64 per voxel centre (N, 3) of a grid of edge ``voxel``: equal for
    the same voxel of any map of that voxel size (grid coordinates within +-2**20)."""
    k = np.round(np.asarray(centers) / voxel).astype(np.int64) + 2**20
    return (k[:, 0] << 42) | (k[:, 1] << 21) | k[:, 2]


def compare_maps(a: ReachMap, b: ReachMap) -> dict:
    """Two maps of one voxel size: each one's :func:`summary`, and the voxels
    only A reaches and only B reaches (count, volume, and centres)."""
    if a.settings["voxel"] != b.settings["voxel"]:
        raise ModelError("the two maps must have one voxel size to be compared")
    voxel = float(a.settings["voxel"])
    ca, cb = a.centers[a.reached], b.centers[b.reached]
    ka, kb = voxel_keys(ca, voxel), voxel_keys(cb, voxel)
    in_b, in_a = np.isin(ka, kb), np.isin(kb, ka)
    out = {"a": summary(a), "b": summary(b), "voxel": voxel, "both": int(in_b.sum())}
    for name, only in (("only_a", ca[~in_b]), ("only_b", cb[~in_a])):
        out[name] = {"voxels": len(only), "volume": len(only) * voxel**3,
                     "centers": np.round(only, 9).tolist()}
    return out


#: compare_png's colours: voxels both designs reach, only A, only B.
BOTH, ONLY_A, ONLY_B = (200, 200, 200), (33, 102, 172), (230, 97, 1)


def compare_png(
    a: ReachMap,
    b: ReachMap,
    path: Path | str,
    *,
    view: View | None = None,
    size: tuple[int, int] = (800, 600),
) -> None:
    """A picture of two maps of one voxel size: the voxel centres both reach in
    light grey, those only A reaches in blue and only B in orange (drawn on top)."""
    if not str(path).lower().endswith(".png"):
        raise ModelError(f"--png {str(path)!r} must end in .png")
    voxel = float(a.settings["voxel"])
    ca, cb = a.centers[a.reached], b.centers[b.reached]
    in_b = np.isin(voxel_keys(ca, voxel), voxel_keys(cb, voxel))
    in_a = np.isin(voxel_keys(cb, voxel), voxel_keys(ca, voxel))
    groups = ((ca[in_b], BOTH, 0.0), (ca[~in_b], ONLY_A, 1.0), (cb[~in_a], ONLY_B, 1.0))
    points = np.vstack([g for g, _, _ in groups])
    if not len(points):
        raise ModelError("neither design reaches any voxel: there is nothing to draw")
    rgb = np.vstack([np.tile(np.array(c, dtype=np.uint8), (len(g), 1)) for g, c, _ in groups])
    rank = np.concatenate([np.full(len(g), r) for g, _, r in groups])
    points_png(points, rgb, rank, path, view=view, size=size)


def sweep(
    model: Chain | Assembly,
    variation: Variation,
    make_job: Callable[[Assembly, tuple[float, ...] | None], MapJob],
    maps: Path,
    table: Path,
    plot: Path,
    *,
    bounds: tuple[float, ...] | None = None,
    scheduler: str | None = None,
    progress: Callable[[str], Progress] | None = None,
) -> list[dict]:
    """The map of each design of the sweep (on one grid, one scheduler), a CSV
    table (parameter, voxels reached, volume m³, mean index, best
    manipulability; its header gives the units, :data:`SUMMARY_UNITS`) and a
    PNG plot of volume and mean index against the parameter. The rows returned
    are keyed by the bare names (``variation.label``, then :func:`summary`'s).
    ``make_job(design, bounds)`` makes a design's job; ``bounds`` None: the box
    around every design's reach (:func:`design_bounds`)."""
    designs = [variation.apply(model, float(v)) for v in variation.values]
    if bounds is None:
        bounds = design_bounds([make_job(d, None).kin for d in designs])
    rows = []
    for k, (value, design) in enumerate(zip(variation.values, designs, strict=True)):
        job = make_job(design, bounds)
        bar = None if progress is None else progress(f"{variation.label}={value:g}")
        m = run_map(job, maps / f"design-{k:03d}.npz", scheduler=scheduler, progress=bar)
        rows.append({variation.label: float(value), **summary(m)})
    _write_csv(table, rows, {variation.label: variation.unit(model), **SUMMARY_UNITS})
    line_plot_png(
        variation.values,
        [("reachable volume (m³)", [r["volume"] for r in rows]),
         ("mean index", [r["mean_index"] for r in rows])],
        plot, xlabel=variation.label,
    )
    return rows


def _write_csv(path: Path, rows: list[dict], units: dict[str, str | None]) -> None:
    """The rows under a header of ``NAME [UNIT]`` columns (app.engine.csv_table)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow([csv_column(name, units[name]) for name in rows[0]])
    writer.writerows([list(r.values()) for r in rows])
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(buf.getvalue())
    os.replace(tmp, path)
