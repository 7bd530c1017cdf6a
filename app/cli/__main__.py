"""``python -m app.cli`` runs the same command line as ``robot-builder``."""

import sys

from app.cli.main import main

sys.exit(main())
