"""Every difference between the paper and this companion, and every page's numbers beside
the paper's."""

from __future__ import annotations

from ..figure import Figure

FIGURE = Figure("differences", paper={}, last=True, fresh_s=40, numbers="differences")
