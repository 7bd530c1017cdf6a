"""Shared pytest options: ``--update-snapshots`` refreshes the golden files;
the hypothesis profile for CI; a temporary workspace for every test run, and a check
that no test wrote into the shipped robots/ and parts/."""

import hashlib
import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import settings

REPO = Path(__file__).resolve().parents[1]
SHIPPED = (REPO / "robots", REPO / "parts")

# Every server the tests start (in this process or in subprocesses, which inherit the
# environment) saves into a throwaway workspace, never the user's.
os.environ["ROBOT_BUILDER_WORKSPACE"] = tempfile.mkdtemp(prefix="robot-builder-tests-")


def pytest_addoption(parser):
    parser.addoption(
        "--update-snapshots",
        action="store_true",
        help="rewrite the golden pictures under tests/snapshots/ instead of comparing",
    )


def _fingerprint() -> dict[str, str]:
    return {
        str(p.relative_to(REPO)): hashlib.sha256(p.read_bytes()).hexdigest()
        for folder in SHIPPED for p in sorted(folder.rglob("*")) if p.is_file()
    }


@pytest.fixture(scope="session", autouse=True)
def shipped_library_untouched():
    """Fail the run if any test added, changed or removed a file of robots/ or parts/."""
    before = _fingerprint()
    yield
    after = _fingerprint()
    changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
    assert not changed, f"tests wrote into the shipped library: {changed}"


# CI (the CI variable set) draws the same hypothesis examples every run, so a
# submission's result does not depend on chance; locally every run explores anew.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
