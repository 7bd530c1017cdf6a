"""Shared pytest options: ``--update-snapshots`` refreshes the golden files;
the hypothesis profile for CI."""

import os

from hypothesis import settings


def pytest_addoption(parser):
    parser.addoption(
        "--update-snapshots",
        action="store_true",
        help="rewrite the golden pictures under tests/snapshots/ instead of comparing",
    )


# CI (the CI variable set) draws the same hypothesis examples every run, so a
# submission's result does not depend on chance; locally every run explores anew.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
