"""Entry point: builds the argument parser from each command module.

Each module in ``COMMAND_MODULES`` has ``register(subparsers)``, which adds its
commands with ``set_defaults(run=fn)``; ``fn(args) -> int`` is the exit code.
Printing happens only in the CLI; a ModelError becomes its sentence and exit 1.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from app.cli import (
    collision,
    dynamics,
    engine,
    formats,
    kinematics,
    loads,
    motion,
    reach,
    serve,
    simulate,
    workspace,
)
from app.engine.errors import ModelError

COMMAND_MODULES = [engine, formats, serve, motion, kinematics, workspace, dynamics, loads,
                   collision, simulate, reach]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="robot-builder",
        description="Design, assemble, pose and render robot mechanisms (parts on hinges).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMAND_MODULES:
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except ModelError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except BrokenPipeError:
        return 0
    except OSError as e:  # a full disk, a read-only folder: the file and the reason
        where = f"{e.filename}: " if e.filename else ""
        print(f"error: {where}could not be written ({e.strerror or type(e).__name__})",
              file=sys.stderr)
        return 1
