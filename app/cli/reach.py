"""Reach commands: ``reach`` (a reachability or capability map), ``compare``
(two designs on one grid) and ``sweep`` (one design parameter varied).

``reach FILE --voxel V --out M.npz`` writes the map of app.kinematics.reach:
arrays ``centers`` (N, 3, metres, world), ``index`` (N,), ``manipulability``
(N,), ``q`` (N, J) and ``settings`` (JSON text). ``--position-only`` (the
default) asks whether the tool's point can be placed at each voxel centre;
``--orientations N`` gives the reachability index over N orientations. A
progress bar with the time left runs on stderr; interrupted (Ctrl-C) and run
again with the same arguments, it resumes from the chunks already written.
``--scheduler tcp://HOST:PORT`` runs the chunks on that Dask cluster.

Exit codes: 0 done, 1 bad input (the error sentence on stderr), 130 when
interrupted (the chunks done are kept).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from app.cli.engine import add_view_options, parse_size, view_from_args
from app.cli.kinematics import load_model
from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.kinematics.chain import Chain
from app.kinematics.jacobian import parse_tool
from app.kinematics.reach import RESTARTS, SEEDED_RESTARTS, sphere_orientations
from app.kinematics.reach_compare import (
    Variation,
    compare_maps,
    compare_png,
    design_bounds,
    sweep,
)
from app.kinematics.reach_run import CHUNK, MapJob, run_map

INTERRUPTED = 130


def parse_voxel(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value <= 0:
        raise ModelError(f"--voxel {text!r} must be a voxel edge in metres above 0, such as 0.05")
    return value


def parse_bounds(text: str | None) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        values = tuple(float(t) for t in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 6 or not all(math.isfinite(v) for v in values):
        raise ModelError(f"--bounds {text!r} must be six numbers X0,Y0,Z0,X1,Y1,Z1 in metres")
    if any(values[i] >= values[i + 3] for i in range(3)):
        raise ModelError(f"--bounds {text!r}: each of X0, Y0, Z0 must be below X1, Y1, Z1")
    return values


class Bar:
    """A progress bar with the time left, on stderr; chunks found at the start
    (a resumed job) do not count towards the rate."""

    def __init__(self, what: str) -> None:
        self.what = what
        self.start: float | None = None
        self.first = 0

    def __call__(self, done: int, total: int) -> None:
        now = time.monotonic()
        if self.start is None:
            self.start, self.first = now, done
        rate = (done - self.first) / max(now - self.start, 1e-9)
        left = "" if rate <= 0 or done >= total else f", {_clock((total - done) / rate)} left"
        filled = int(30 * done / max(total, 1))
        sys.stderr.write(
            f"\r{self.what} [{'#' * filled}{'.' * (30 - filled)}] {done}/{total} voxels{left}   "
        )
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _clock(seconds: float) -> str:
    s = round(seconds)
    if s >= 3600:
        return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"
    return f"{s // 60}:{s % 60:02d}"


def _job(
    args: argparse.Namespace, model: Chain | Assembly, bounds: tuple[float, ...] | None
) -> MapJob:
    """The map job the options ask for; the tool, grid and reach are checked
    here, before any solving."""
    tool = parse_tool(args.tool) if args.tool else None
    if args.orientations is not None:
        sphere_orientations(args.orientations)  # 1 or more: a sentence otherwise
    job = MapJob(
        model, tool, parse_voxel(args.voxel), args.orientations or 0, bounds, args.chunk,
        args.restarts, args.seeded_restarts, args.seed,
    )
    job.coords  # noqa: B018 -- computing it checks the tool, grid and reach
    return job


def _reach(args: argparse.Namespace) -> int:
    job = _job(args, load_model(args.file), parse_bounds(args.bounds))
    result = run_map(job, args.out, scheduler=args.scheduler, progress=Bar("reach"))
    reached = int(result.reached.sum())
    mean = float(result.index[result.reached].mean()) if reached else 0.0
    print(
        f"wrote {args.out}: {len(result.index)} voxels within reach, {reached} reached "
        f"({result.volume:.4g} m³), mean index {mean:.3g}"
    )
    return 0


def _maps_dir(args: argparse.Namespace) -> Path:
    if args.maps:
        return Path(args.maps)
    return Path(tempfile.mkdtemp(prefix="robot-builder-reach-"))


def _compare(args: argparse.Namespace) -> int:
    models = [load_model(args.a), load_model(args.b)]
    bounds = parse_bounds(args.bounds)
    if bounds is None:
        bounds = design_bounds([_job(args, m, None).kin for m in models])
    folder = _maps_dir(args)
    maps = [
        run_map(_job(args, m, bounds), folder / f"{name}.npz", scheduler=args.scheduler,
                progress=Bar(f"reach {name}"))
        for m, name in zip(models, ("a", "b"), strict=True)
    ]
    out = compare_maps(*maps)
    out["files"] = [args.a, args.b]
    out["maps"] = [str(folder / "a.npz"), str(folder / "b.npz")]
    if args.png:
        compare_png(maps[0], maps[1], args.png, view=view_from_args(args),
                    size=parse_size(args.size))
        out["picture"] = args.png
    print(json.dumps(out, indent=2))
    return 0


def _sweep(args: argparse.Namespace) -> int:
    model = load_model(args.file)
    variation = Variation.parse(args.vary)
    out = Path(args.out)
    if out.suffix.lower() != ".csv":
        raise ModelError(f"--out {args.out!r} must end in .csv")
    plot = Path(args.plot) if args.plot else out.with_suffix(".png")
    if plot.suffix.lower() != ".png":
        raise ModelError(f"--plot {args.plot!r} must end in .png")
    rows = sweep(
        model, variation, lambda m, bounds: _job(args, m, bounds), _maps_dir(args),
        out, plot, bounds=parse_bounds(args.bounds), scheduler=args.scheduler, progress=Bar,
    )
    print(f"wrote {out} and {plot}: {len(rows)} designs")
    return 0


def _run(fn: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """Ctrl-C ends a map cleanly: the chunks done are kept for a rerun."""

    def run(args: argparse.Namespace) -> int:
        try:
            return fn(args)
        except KeyboardInterrupt:
            print("\ninterrupted: run the same command again to resume", file=sys.stderr)
            return INTERRUPTED

    return run


def _map_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--tool", help="the tool: LIMB or LIMB:POINT (point index on the limb's shape)")
    p.add_argument("--voxel", required=True, help="voxel edge in metres, e.g. 0.05")
    kind = p.add_mutually_exclusive_group()
    kind.add_argument("--position-only", action="store_true",
                      help="place the tool's point at each voxel centre (the default)")
    kind.add_argument("--orientations", type=int, metavar="N",
                      help="the reachability index over N tool orientations per voxel")
    p.add_argument("--bounds", metavar="X0,Y0,Z0,X1,Y1,Z1",
                   help="the box to map (metres, world); default: around the reach sphere")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run the chunks on this Dask cluster (default: in this process)")
    p.add_argument("--chunk", type=int, default=CHUNK, metavar="K",
                   help=f"voxels per chunk (default {CHUNK})")
    p.add_argument("--restarts", type=int, default=RESTARTS,
                   help="random restarts per problem without a solved neighbour "
                   f"(default {RESTARTS})")
    p.add_argument("--seeded-restarts", type=int, default=SEEDED_RESTARTS,
                   help="random restarts per problem seeded from a neighbour "
                   f"(default {SEEDED_RESTARTS})")
    p.add_argument("--seed", type=int, default=0, help="the random restarts' seed (default 0)")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reach",
        help="reachability map: which voxels the tool reaches, in how many orientations",
        description="Write M.npz with centers (N, 3), index (N,), manipulability (N,), q, "
        "settings. Rerun after an interruption to resume.",
    )
    p.add_argument("file")
    _map_options(p)
    p.add_argument("--out", required=True, help="the map, FILE.npz")
    p.set_defaults(run=_run(_reach))

    p = sub.add_parser(
        "compare",
        help="two designs' reach maps on one grid: volume, mean index, voxels only one reaches",
        description="Print JSON: per design the voxels reached, volume (m³) and mean index, "
        "and the voxels only A or only B reaches.",
    )
    p.add_argument("a", metavar="A")
    p.add_argument("b", metavar="B")
    _map_options(p)
    p.add_argument("--maps", metavar="DIR",
                   help="where to keep the two maps (default: a temporary folder)")
    p.add_argument("--png", metavar="P.png",
                   help="a picture: voxels both reach grey, only A blue, only B orange")
    add_view_options(p, default="front")
    p.set_defaults(run=_run(_compare))

    p = sub.add_parser(
        "sweep",
        help="reach maps of a design with one parameter varied: a CSV table and a plot",
        description="--vary LIMB.FIELD=START:STOP:COUNT, FIELD one of hinge.x, hinge.y, "
        "hinge.z (the limb's hinge on its parent), lower, upper (a joint limit), scale "
        "(the limb's shape).",
    )
    p.add_argument("file")
    p.add_argument("--vary", required=True, metavar="LIMB.FIELD=START:STOP:COUNT")
    _map_options(p)
    p.add_argument("--out", required=True, help="the table, FILE.csv")
    p.add_argument("--plot", help="the plot, FILE.png (default: beside the table)")
    p.add_argument("--maps", metavar="DIR",
                   help="where to keep the maps (default: a temporary folder)")
    p.set_defaults(run=_run(_sweep))
