"""Engine commands: ``check``, ``pose`` and ``render`` (``export``: app/cli/formats.py)."""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

from app.cli.robots import ROBOT_HELP, robot_path
from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.engine.pose import pose as pose_of
from app.formats import load_assembly
from app.views.projection import VIEWS, View
from app.views.render import DrawingOptions, render_png, render_svg

_DEG = re.compile(r"^\s*([-+0-9.eE]+)\s*deg\s*$")


def parse_quantity(text: str, what: str) -> float:
    """A number, or an angle written ``30deg`` (converted to radians)."""
    m = _DEG.match(text)
    try:
        value = math.radians(float(m.group(1))) if m else float(text)
    except ValueError:
        raise ModelError(
            f"{what}: {text!r} is not a number (write 0.5, or 30deg for degrees)"
        ) from None
    if not math.isfinite(value):
        raise ModelError(f"{what}: {text!r} is not a finite number")
    return value


def positive_number(text: str) -> float:
    """An argparse type: a finite number above zero (``--seconds``, ``--radius``, ...)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive number")
    return value


def apply_settings(assembly: Assembly, settings: list[str]) -> Assembly:
    """Apply ``--set LIMB=VALUE`` options (VALUE in radians or metres, or ``30deg``)."""
    values: dict[str, float] = {}
    for item in settings:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise ModelError(f"--set {item!r} must be written LIMB=VALUE")
        values[name] = parse_quantity(text, f"--set {name}")
    return assembly.with_values(values) if values else assembly


def parse_size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"(\d+)[xX](\d+)", text)
    if not m:
        raise ModelError(f"--size {text!r} must be written WIDTHxHEIGHT, for example 800x600")
    return int(m.group(1)), int(m.group(2))


def describe(assembly: Assembly) -> str:
    kinds = [assembly.limb(n).joint for n in assembly.joint_names]
    counts = ", ".join(f"{kinds.count(k)} {k}" for k in ("revolute", "prismatic") if k in kinds)
    roots = sum(limb.parent is None for limb in assembly.limbs)
    used = {limb.shape for limb in assembly.limbs}
    points = sum(len(assembly.shapes[limb.shape].points) for limb in assembly.limbs)
    return (
        f"assembly '{assembly.name}': {len(assembly.limbs)} limbs ({roots} root"
        f"{'s' if roots != 1 else ''}, depth {int(assembly.depth.max())}), "
        f"{len(assembly.joint_names)} joints ({counts or 'none movable'}), "
        f"{len(used)} shapes, {points} points"
    )


def _check(args: argparse.Namespace) -> int:
    print(f"{args.file}: ok, {describe(load_assembly(robot_path(args.file)))}")
    return 0


def _pose(args: argparse.Namespace) -> int:
    assembly = apply_settings(load_assembly(robot_path(args.file)), args.set)
    pose = pose_of(assembly)
    out = {
        "limbs": [
            {
                "name": limb.name,
                "transform": pose.transforms[i].tolist(),
                "points": pose.points_of(i).tolist(),
            }
            for i, limb in enumerate(assembly.limbs)
        ]
    }
    json.dump(out, sys.stdout, indent=None if args.compact else 1)
    sys.stdout.write("\n")
    return 0


def _render(args: argparse.Namespace) -> int:
    assembly = apply_settings(load_assembly(robot_path(args.file)), args.set)
    width, height = parse_size(args.size)
    view = view_from_args(args)
    options = DrawingOptions(
        view=view,
        width=width,
        height=height,
        point_indices=args.indices,
        hinges=not args.no_hinges,
        grid=not args.no_grid,
        title=None if args.no_title else assembly.name,
    )
    out = Path(args.out)
    if out.suffix.lower() == ".svg":
        out.write_text(render_svg(assembly, **options), encoding="utf-8")
    elif out.suffix.lower() == ".png":
        out.write_bytes(render_png(assembly, **options))
    else:
        raise ModelError(f"--out {args.out!r} must end in .png or .svg")
    print(f"wrote {out} ({width}x{height}, {args.view} view)")
    return 0


def add_view_options(
    parser: argparse.ArgumentParser, *, default: str, azimuth: float = 0.0,
    elevation: float = 0.0,
) -> None:
    """``--view``, ``--distance``, ``--azimuth``, ``--elevation`` (degrees) and ``--size``."""
    parser.add_argument("--view", choices=VIEWS, default=default)
    parser.add_argument(
        "--distance",
        type=float,
        default=5.0,
        help="perspective viewing distance r in metres (default 5)",
    )
    parser.add_argument(
        "--azimuth", type=float, default=None,
        help=f"turn of the view about z, degrees (default {azimuth:g} for perspective, "
        "else 0)",
    )
    parser.add_argument(
        "--elevation",
        type=float,
        default=None,
        help=f"turn of the view about x, degrees (positive looks from above; default "
        f"{elevation:g} for perspective, else 0)",
    )
    parser.add_argument(
        "--size", default="800x600", help="WIDTHxHEIGHT in pixels (default 800x600)"
    )
    parser.set_defaults(view_angles=(azimuth, elevation))


def view_from_args(args: argparse.Namespace) -> View:
    """The View the options of :func:`add_view_options` describe (angles to radians)."""
    perspective = args.view == "perspective"
    azimuth, elevation = args.view_angles if perspective else (0.0, 0.0)
    return View(
        args.view,
        distance=args.distance,
        azimuth=math.radians(azimuth if args.azimuth is None else args.azimuth),
        elevation=math.radians(elevation if args.elevation is None else args.elevation),
    )


def add_set_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="LIMB=VALUE",
        help="set a joint value (radians or metres; 30deg for degrees); repeatable",
    )


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "check",
        help="validate an assembly file and say what it holds",
        description="Exit 0 and describe the file, or exit 1 with the error.",
    )
    p.add_argument("file", help=ROBOT_HELP)
    p.set_defaults(run=_check)

    p = sub.add_parser(
        "pose",
        help="print every limb's world transform and points as JSON",
        description='Print {"limbs": [{"name", "transform", "points"}]} in file order.',
    )
    p.add_argument("file", help=ROBOT_HELP)
    add_set_option(p)
    p.add_argument("--compact", action="store_true", help="one line of JSON")
    p.set_defaults(run=_pose)

    p = sub.add_parser(
        "render",
        help="draw the robot to a PNG or SVG picture",
        description="Render the posed robot headless in one of four views.",
    )
    p.add_argument("file", help=ROBOT_HELP)
    add_set_option(p)
    # the builder page's default view: azimuth 30°, elevation 20°
    add_view_options(p, default="perspective", azimuth=30.0, elevation=20.0)
    p.add_argument("--indices", action="store_true", help="label every point with its index")
    p.add_argument("--no-hinges", action="store_true", help="leave out the hinge markers")
    p.add_argument("--no-grid", action="store_true", help="leave out the ground grid")
    p.add_argument("-o", "--out", required=True, help="FILE.png or FILE.svg")
    p.add_argument("--no-title", action="store_true", help="leave out the title")
    p.set_defaults(run=_render)
