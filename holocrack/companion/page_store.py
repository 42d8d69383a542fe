"""The pages' own computations in the run store (beyond the detections): a model sweep, a
training, a set of refinements is a record like a run, computed only when missing.

:func:`stored` returns ``fn(**params)`` read back from ``<store>/pages/<key>.json`` where
it was saved and is valid, else computed, saved with its provenance
(:func:`holocrack.provenance.provenance` of ``fn``'s module and all it imports) and
returned. The key is the SHA-256 of ``fn``'s name and ``params`` (a crack as its tips); a
record is read back as :mod:`holocrack.calibration_store` reads its own (set aside when
it is not the record of its key, resumed after a kill, written whole or not at all). What
``fn`` returns may hold data frames, arrays, tuples, dicts and lists: they come back as
they went in, every float to the bit.
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..calibration_store import CalibrationError, Task, _sha256, stored_or_computed
from ..provenance import provenance

__all__ = ["PageStoreError", "decode", "encode", "stored"]


class PageStoreError(RuntimeError):
    """A page's computation failed; its message names the computation and why."""


def _default(x: Any) -> Any:
    """JSON for what :func:`json.dumps` does not know in a computation's parameters: a
    crack (its tips, ``as_array``), numpy scalars and arrays."""
    if hasattr(x, "as_array"):
        return [float(v) for v in x.as_array()]
    if isinstance(x, (np.generic, np.ndarray)):
        return x.tolist()
    raise TypeError(f"a page computation's parameter of type {type(x).__name__} has no JSON form")


def _jsonable(params: dict) -> dict:
    """``params`` as JSON reads them back (tuples as lists, cracks as their tips)."""
    return json.loads(json.dumps(params, default=_default))


def encode(x: Any) -> Any:
    """``x`` as JSON: frames, arrays and tuples tagged so that :func:`decode` restores them."""
    if isinstance(x, pd.DataFrame):
        return {"__frame__": {"columns": [str(c) for c in x.columns],
                              "data": [encode(x[c].tolist()) for c in x.columns]}}
    if isinstance(x, np.ndarray):
        return {"__array__": x.tolist(), "dtype": str(x.dtype)}
    if isinstance(x, tuple):
        return {"__tuple__": [encode(v) for v in x]}
    if isinstance(x, list):
        return [encode(v) for v in x]
    if isinstance(x, dict):
        return {str(k): encode(v) for k, v in x.items()}
    return x.item() if isinstance(x, np.generic) else x


def decode(x: Any) -> Any:
    """The inverse of :func:`encode`."""
    if isinstance(x, list):
        return [decode(v) for v in x]
    if not isinstance(x, dict):
        return x
    if "__frame__" in x:
        f = x["__frame__"]
        return pd.DataFrame(dict(zip(f["columns"], (decode(c) for c in f["data"]), strict=True)),
                            columns=f["columns"])  # fmt: skip
    if "__array__" in x:
        return np.array(x["__array__"], dtype=x["dtype"])
    if "__tuple__" in x:
        return tuple(decode(v) for v in x["__tuple__"])
    return {k: decode(v) for k, v in x.items()}


def _compute(key: str, module: str, name: str, params: dict, options: dict) -> dict:
    """The record of ``module.name(**params, **options)`` (in a worker or this process)."""
    fn = getattr(importlib.import_module(module), name)
    result = fn(**params, **options)
    return {"key": key, "kind": f"{module}.{name}", "params": _jsonable(params),
            "result": encode(result), "provenance": provenance("page", (module,), None)}


def stored(fn: Callable[..., Any], store, params: dict, **options: Any) -> Any:
    """``fn(**params, **options)``, from ``<store>/pages`` where saved (module notes), else
    computed in this process and saved. ``options`` (a process count) change how it is
    computed, not what: they are not in the key."""
    module, name = fn.__module__, fn.__qualname__
    if getattr(importlib.import_module(module), name, None) is not fn:
        raise ValueError(f"stored needs a module-level function, got {module}.{name}")
    expected = {"kind": f"{module}.{name}", "params": _jsonable(params)}
    key = _sha256(expected)
    task = Task(key, expected, _compute, (key, module, name, params, options))
    try:
        (record,) = stored_or_computed([task], Path(store) / "pages", processes=1)
    except CalibrationError as e:
        raise PageStoreError(f"{expected['kind']} failed ({e.failures[0][1]}); the page's other records are "
                             f"saved in {Path(store) / 'pages'}") from None
    return decode(record["result"])
