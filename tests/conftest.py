"""Tests run the torch kernel eagerly (no 30 s compiles per population size); one test
compiles. The default HNN kernel is the C one (built once into the user cache)."""

import os

os.environ.setdefault("HOLOCRACK_COMPILE", "0")

#: The longest test files, started first in this order by ``make test``'s two workers
#: (pytest-xdist, whole files, kept in this order by ``--no-loadscope-reorder``: xdist's own
#: order, by the number of tests in a file, ran the far pair's one-test file last). The two
#: counts go to one worker each; the worker of the one-test file takes the next file at once,
#: so the notebooks come before the longer mixed fits. Seconds in session 26, beside other
#: processes (the far pair's with two more on the 2 cores):
LONGEST = ("test_several_pair.py",  # the far pair's count: 2787 s
           "test_several.py",  # experiment I's count 488 s, the file's other tests 761 s
           "test_notebooks.py",  # the notebooks at the quick profile and the book: 270 s (session 23)
           "test_several_edge.py",  # the mixed fits: 660 s (session 25)
           "test_edge_search.py",  # an edge crack near a side at 5 %: 421 s beside two counts (session 29)
           "test_search.py",  # GA-Trefftz on short_corner: 91 s
           "test_cracks.py")  # fmt: skip


def pytest_collection_modifyitems(items) -> None:
    """The :data:`LONGEST` files first, in that order (a stable sort: the rest as collected)."""
    rank = {f"tests/{name}": i for i, name in enumerate(LONGEST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::")[0], len(LONGEST)))
