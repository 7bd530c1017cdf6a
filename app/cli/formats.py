"""Format commands: ``import`` (another tool's robot file -> an assembly) and
``export`` (an assembly -> the format its ``--out`` extension names).

The formats and their extensions are in :mod:`app.formats.registry`;
docs/format.md describes each mapping.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from app.cli.engine import add_set_option, apply_settings, positive_number
from app.cli.robots import ROBOT_HELP, robot_path
from app.formats import (
    READERS,
    WRITERS,
    export_assembly,
    import_robot,
    load_assembly,
    writer_for,
)
from app.formats.meshes import write_beside
from app.formats.xacro_import import parse_args


def _import(args: argparse.Namespace) -> int:
    writer_for(args.out)  # an unknown --out extension is refused before anything is read
    # everything checked before anything is written
    imported = import_robot(args.file, out=Path(args.out), args=parse_args(args.arg))
    a = apply_settings(imported.assembly, args.set)
    for warning in imported.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    # the mesh files an import made (MJCF's), in OUT_meshes/ beside --out
    write_beside(Path(args.out).parent, getattr(imported, "files", {}))
    # a .json refers to the meshes where they are (an export carries them along)
    summary = export_assembly(a, args.out, carry_meshes=False)
    print(f"wrote {args.out}: '{a.name}', {len(a.limbs)} limbs, {len(a.joint_names)} joints "
          f"({len(a.mimics)} mimics); {summary}")
    return 0


def _export(args: argparse.Namespace) -> int:
    writer_for(args.out)  # an unknown extension is refused before anything is read
    assembly = apply_settings(load_assembly(robot_path(args.file)), args.set)
    options = {} if args.radius is None else {"radius": args.radius}
    summary = export_assembly(assembly, args.out, **options)
    print(f"wrote {args.out}: {summary}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "import",
        help="read another tool's robot file (URDF, MJCF, xacro) into an assembly file",
        description=(
            "Read ROBOT (" + ", ".join(sorted(READERS)) + ") and write it to --out (its "
            "extension names the format, usually .json). Every URDF link becomes a limb "
            "named after it; joint names are kept. An MJCF .xml is read by MuJoCo: every "
            "body becomes a limb named after it (docs/format.md, 'MJCF in'); the meshes "
            "it needs are written in OUT_meshes/ beside --out. A .xacro (.urdf.xacro) is "
            "expanded by the xacro package with the --arg values, $(find PKG) found as "
            "package:// is, then read as URDF. A mesh that cannot be "
            "found is a warning; a bad file writes nothing and exits 1."
        ),
    )
    p.add_argument("file", metavar="ROBOT")
    p.add_argument("--out", required=True, help="robots/NAME.json")
    p.add_argument("--arg", action="append", default=[], metavar="NAME=VALUE",
                   help="a xacro argument ($(arg NAME)); repeat for several")
    add_set_option(p)
    p.set_defaults(run=_import)

    p = sub.add_parser(
        "export",
        help="write the robot in the format the --out extension names",
        description=(
            "Write FILE (any robot file) to --out; the extension names the format ("
            + ", ".join(sorted(WRITERS)) + "). .json is self-contained (every shape "
            "embedded); .urdf has a link per limb whose frame is the limb's frame; "
            ".json, .urdf and .xml write the parts' mesh files beside them in X_meshes/."
        ),
    )
    p.add_argument("file", help=ROBOT_HELP)
    p.add_argument("--out", required=True, help="X.json, X.urdf, ...")
    add_set_option(p)
    p.add_argument("--radius", type=positive_number, default=None,
                   help="tube and sphere radius (m) for parts without a mesh "
                        "(default 1.2%% of the robot's largest extent)")
    p.set_defaults(run=_export)


__all__ = ["register"]
