"""Settings several figures share (the HNN's kernel, the XFEM's mesh, the quick GA)."""

from __future__ import annotations

#: the HNN at the paper's scale: the C kernel (the paper's single-CPU timings)
HNN_PAPER = {"kernel": "c"}
#: the HNN at the quick profile
HNN_QUICK = {"epochs": 20, "n_boundary": 100}
#: the XFEM's element size (/L)
XFEM = {"mesh_size": 0.06}
#: the GA at the quick profile
GA_QUICK = {"max_generations": 6, "f_switch": 0.05}
