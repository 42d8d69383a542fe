"""Tests run the torch kernel eagerly (no 30 s compiles per population size); one test
compiles. The default HNN kernel is the C one (built once into the user cache)."""

import os

os.environ.setdefault("HOLOCRACK_COMPILE", "0")
