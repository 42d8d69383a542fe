"""Tests run the HNN eagerly (no 30 s compiles per population size); one test compiles."""

import os

os.environ.setdefault("HOLOCRACK_COMPILE", "0")
