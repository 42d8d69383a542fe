"""Provenance: the sources of exactly the modules a run's computation imports, measured."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from holocrack.provenance import PACKAGE, differences, module_file, provenance, source_files

MEASURE = """
import json, sys
import holocrack
from holocrack import detect, experiment
from holocrack.models import built_models
e = experiment(1)
with built_models() as built:
    detect(None, e.problem, sys.argv[1], 0, target=e.crack, max_generations=1,
           model_options=json.loads(sys.argv[2]), refine=sys.argv[3] == "1")
print(json.dumps({"built": sorted(built),
                  "imported": sorted(m for m in sys.modules if m.split(".")[0] == "holocrack")}))
"""


def _measured(strategy: str, options: dict, refine: bool) -> dict:
    out = subprocess.run([sys.executable, "-c", MEASURE, strategy, json.dumps(options),
                          "1" if refine else "0"], capture_output=True, text=True, check=True,
                         env={"OMP_NUM_THREADS": "1", "HOLOCRACK_COMPILE": "0",
                              "PATH": "/usr/bin:/bin"})
    return json.loads(out.stdout)


@pytest.mark.parametrize("strategy, options, refine, model", [
    ("ga-xfem", {"mesh_size": 0.12}, False, "holocrack.xfem"),
    ("ga-hnn", {"epochs": 5}, False, "holocrack.hnn"),
    ("ga-xfem-modified", {"mesh_size": 0.12}, True, "holocrack.xfem"),
])
def test_the_sources_are_the_modules_the_computation_imports(strategy, options, refine, model):
    m = _measured(strategy, options, refine)
    built = set(m["built"])
    assert model in built and ("holocrack.trefftz" in built) == refine
    files = {module_file(n).relative_to(PACKAGE).as_posix() for n in m["imported"]}
    python = {f for f in source_files(tuple(built)) if f.endswith(".py")}
    assert python == files
    # the models the run did not use are not in its provenance
    others = {"hnn.py", "xfem.py", "trefftz.py"} - {f"{model.split('.')[1]}.py"}
    if refine:
        others.discard("trefftz.py")
    assert not others & python


def test_the_closure_follows_subfolders_and_the_kernel_source():
    files = source_files(("holocrack.companion.studies",))
    assert {"companion/studies.py", "companion/__init__.py", "spec.py", "strategies.py",
            "__init__.py"} <= set(files)
    assert "hnn_kernel.c" in source_files(("holocrack.hnn",))
    assert "hnn_kernel.c" not in source_files(("holocrack.xfem",))


def test_differences_name_what_changed():
    p = provenance("xfem", ["holocrack.xfem"], None)
    assert p["modules"] == ["holocrack", "holocrack.xfem"] and differences(p) == []
    assert differences(None) == ["unknown"]
    edited = {**p, "sources": {**p["sources"], "xfem_geometry.py": "0" * 64}}
    assert differences(edited) == ["sources differ: xfem_geometry.py"]
    moved = {**p, "sources": {"detect.py" if f == "detection.py" else f: h
                              for f, h in p["sources"].items()}}
    assert differences(moved) == ["sources differ: detect.py, detection.py"]
    # a record made before "modules" existed: the package and its model's module
    old = {k: v for k, v in p.items() if k != "modules"}
    assert differences(old) == [] and differences({**p, "version": "0.0.9"}) == ["version 0.0.9"]
