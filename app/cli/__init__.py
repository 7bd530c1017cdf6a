"""The ``robot-builder`` command line: ``robot-builder COMMAND --help``."""

from app.cli.main import main

__all__ = ["main"]
