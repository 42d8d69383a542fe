"""Tests run the torch kernel eagerly (no 30 s compiles per population size); one test
compiles. The default HNN kernel is the C one (built once into the user cache)."""

import os

os.environ.setdefault("HOLOCRACK_COMPILE", "0")


def pytest_collection_modifyitems(items) -> None:
    """The notebooks' module first: the longest by far, so that under ``make test``'s two
    workers (pytest-xdist, whole files) one of them starts it at once."""
    items.sort(key=lambda item: not item.nodeid.startswith("tests/test_notebooks.py"))
