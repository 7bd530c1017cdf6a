"""One APIRouter per concern; app.server.main includes them all."""
