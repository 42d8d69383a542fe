"""Tests run the torch kernel eagerly (no 30 s compiles per population size); one test
compiles. The default HNN kernel is the C one (built once into the user cache)."""

import os

os.environ.setdefault("HOLOCRACK_COMPILE", "0")

#: The longest test files, longest first (seconds at session 22's end, two workers beside
#: other work): ``make test``'s two workers (pytest-xdist, whole files, in this order with
#: ``--no-loadscope-reorder``; xdist's own order, by the number of tests in a file, ran the
#: far pair's one-test file last) start them first, and the short files fill in around them.
LONGEST = ("test_several.py",  # experiment I's count: about 800 s
           "test_several_pair.py",  # the far pair's count: about 740 s
           "test_notebooks.py",  # the notebooks at the quick profile and the book: about 240 s
           "test_several_edge.py",  # the mixed fits: about 320 s
           "test_search.py",  # GA-Trefftz on short_corner: about 130 s
           "test_cracks.py")  # fmt: skip


def pytest_collection_modifyitems(items) -> None:
    """The :data:`LONGEST` files first, in that order (a stable sort: the rest as collected)."""
    rank = {f"tests/{name}": i for i, name in enumerate(LONGEST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::")[0], len(LONGEST)))
