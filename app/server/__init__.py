"""The browser builder's server: FastAPI + viser in one process (docs/builder.md).

Public names imported when first used (app.engine.lazy).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from app.engine.lazy import exports

if TYPE_CHECKING:
    from app.server.main import create_app
    from app.server.run import Builder

__all__ = [
    "Builder",
    "create_app",
]
__getattr__, __dir__ = exports(__name__, {
    "app.server.main": ["create_app"],
    "app.server.run": ["Builder"],
})
