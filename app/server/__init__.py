"""The browser builder's server: FastAPI + viser in one process (docs/builder.md)."""

from app.server.main import create_app

__all__ = ["create_app"]
