"""Shared pytest options: ``--update-snapshots`` refreshes the golden files."""


def pytest_addoption(parser):
    parser.addoption(
        "--update-snapshots",
        action="store_true",
        help="rewrite the golden pictures under tests/snapshots/ instead of comparing",
    )
