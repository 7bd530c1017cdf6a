"""A bounded schemathesis run over /openapi.json against the real server: no 5xx, and
answers that match the schema.

The whole builder (the app under uvicorn, viser, the IK handle, the timeline:
every listener a change reaches) runs on a free loopback port over temporary
copies of robots/ and parts/ and a temporary workspace; schemathesis draws
requests for every operation from the schema (at most ``EXAMPLES`` each, a minute
or two in all) and checks each answer. The schema itself must be valid OpenAPI
(openapi-spec-validator).
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from openapi_spec_validator import validate
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import response_schema_conformance

from app.formats import load_assembly
from app.server.run import Builder

REPO = Path(__file__).resolve().parents[2]
#: Examples per operation (about 60 operations).
EXAMPLES = 10
#: The slow ones: a picture, the list of every IK solution, playback.
SLOW = ("/api/render.png", "/api/kinematics/solutions")


def _serve() -> tuple[str, Builder]:
    root = Path(tempfile.mkdtemp(prefix="schemathesis-"))
    shutil.copytree(REPO / "robots", root / "robots")
    shutil.copytree(REPO / "parts", root / "parts")
    builder = Builder(load_assembly(root / "robots" / "puma.json", library=root / "parts"),
                      file="library/puma", port=0, robots=root / "robots",
                      parts=root / "parts", workspace=root / "workspace").start()
    return f"http://127.0.0.1:{builder.port}", builder


BASE, BUILDER = _serve()
schema = schemathesis.openapi.from_url(f"{BASE}/openapi.json")


def test_the_schema_is_valid_openapi():
    import httpx

    validate(httpx.get(f"{BASE}/openapi.json").json())


@schema.parametrize()
@settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
def test_no_request_gets_a_server_error(case):
    if case.path in SLOW and case.method.upper() == "GET":
        case.query = {k: v for k, v in (case.query or {}).items() if k != "size"}
    case.call_and_validate(
        base_url=BASE, timeout=60,
        checks=[not_a_server_error, response_schema_conformance],
    )


@pytest.fixture(scope="module", autouse=True)
def _stop_server():
    yield
    BUILDER.stop()
