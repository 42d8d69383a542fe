"""The C training kernel of the HNN (``hnn_kernel.c``): build at first use, call with numpy.

:func:`train` runs every epoch of every crack of a population in one call: the same loss
and Adam step as the torch kernel (:func:`holocrack.hnn_torch.epoch`, the path for CUDA,
complex64 and CPUs without a C compiler), with the gradient by a hand-written reverse pass
(the torch kernel's is autograd's; the tests hold both against autograd of the complex
formulation) and each block of four boundary points carried through the whole forward
and reverse pass inside the L1 cache, with glibc's vector ``exp``, ``sin``, ``cos``. It is
what makes a fresh 200-epoch evaluation cost a fraction of a second on one core
(``make bench``).

The shared library is compiled with the C compiler (``$CC``, default ``gcc``,
``-O3 -march=native``) into ``$HOLOCRACK_CACHE`` (default ``~/.cache/holocrack``), once per
source, width, depth and machine, and written atomically, so concurrent processes may race
to build it safely.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import platform
import subprocess
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["KernelUnavailable", "LANES", "load", "train"]

SOURCE = Path(__file__).with_name("hnn_kernel.c")
FLAGS = ("-O3", "-march=native", "-fno-math-errno", "-fPIC", "-shared")
LIBS = ("-lmvec", "-lm") if platform.machine() == "x86_64" else ("-lm",)
LANES = 4  # points per SIMD block (LANES in hnn_kernel.c); N_sigma is a multiple of 4
_DP = ctypes.POINTER(ctypes.c_double)


class KernelUnavailable(RuntimeError):
    """The C kernel could not be built here (no compiler, or it failed)."""


def _cache_dir() -> Path:
    return Path(os.environ.get("HOLOCRACK_CACHE") or Path.home() / ".cache" / "holocrack")


def _cpu_id() -> str:
    """The CPU's feature flags (``-march=native`` compiles for them)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(("flags", "Features")):
                return line
    except OSError:
        pass
    return platform.processor()


@functools.cache
def load(width: int, depth: int) -> ctypes.CDLL:
    """The compiled kernel for ``depth`` hidden layers of ``width`` units (built if needed)."""
    cc = os.environ.get("CC", "gcc")
    defs = (f"-DWIDTH={int(width)}", f"-DDEPTH={int(depth)}")
    src = SOURCE.read_bytes()
    key = hashlib.sha256(
        b"\0".join([src, " ".join((cc,) + FLAGS + LIBS + defs).encode(), _cpu_id().encode()])
    ).hexdigest()[:16]
    lib_path = _cache_dir() / f"hnn_kernel_w{width}_d{depth}_{key}.so"
    if not lib_path.exists():
        try:
            lib_path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(suffix=".so", dir=lib_path.parent)
        except OSError as e:
            raise KernelUnavailable(
                f"cannot write the kernel cache {lib_path.parent} ({e}); set HOLOCRACK_CACHE"
            ) from None
        os.close(fd)
        cmd = [cc, *FLAGS, *defs, str(SOURCE), "-o", tmp, *LIBS]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True)
        except OSError as e:
            os.unlink(tmp)
            raise KernelUnavailable(f"cannot run the C compiler {cc!r}: {e}") from None
        if proc.returncode != 0:
            os.unlink(tmp)
            raise KernelUnavailable(
                f"building {SOURCE.name} failed ({' '.join(cmd)}):\n{proc.stderr.strip()}"
            )
        os.replace(tmp, lib_path)
    try:
        lib = ctypes.CDLL(str(lib_path))
    except OSError as e:
        raise KernelUnavailable(f"cannot load {lib_path}: {e}") from None
    lib.hnn_train.restype = ctypes.c_int
    lib.hnn_train.argtypes = [ctypes.c_int] * 3 + [ctypes.c_double] * 4 + [_DP] * 7
    lib.hnn_n_params.restype = ctypes.c_int
    return lib


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(_DP)


def train(
    width: int,
    depth: int,
    params: np.ndarray,
    m: np.ndarray,
    v: np.ndarray,
    step0: np.ndarray,
    consts: np.ndarray,
    bnd: np.ndarray,
    epochs: int,
    lr: float,
    betas: tuple[float, float],
    eps: float,
) -> np.ndarray:
    """Adam on ``params`` for ``epochs`` epochs, in place (``params, m, v``).

    Parameters
    ----------
    params, m, v : (N, n_params) float64, C-contiguous, the torch kernel's
        ``[Wr, Wi, br, bi]`` per layer flattened per crack; Adam's moments alike.
    step0 : (N,) Adam step counts before the call.
    consts : (N, 12, P) float64, the crack-frame constants of
        :func:`holocrack.hnn_torch.real_consts` (``x, R, R', R'', A, B``, real and imaginary
        parts), ``P`` a multiple of :data:`LANES`.
    bnd : (4, P) float64, the points' outward normals ``nx, ny`` and tractions ``tx, ty``.

    Returns the per-crack loss of the last epoch (before its step), (N,).
    """
    lib = load(width, depth)
    N, n_params = params.shape
    P = consts.shape[-1]
    arrays = (params, m, v)
    if n_params != lib.hnn_n_params() or any(a.shape != (N, n_params) for a in arrays):
        raise ValueError(f"parameter arrays must be ({N}, {lib.hnn_n_params()})")
    if consts.shape != (N, 12, P) or bnd.shape != (4, P) or step0.shape != (N,) or P % LANES:
        raise ValueError("consts, bnd or step0 have the wrong shape")
    for a in (*arrays, step0, consts, bnd):
        if a.dtype != np.float64 or not a.flags.c_contiguous:
            raise ValueError("kernel arrays must be C-contiguous float64")
    loss = np.zeros(N)
    rc = lib.hnn_train(
        N, P, int(epochs), lr, betas[0], betas[1], eps,
        *(_ptr(a) for a in (params, m, v, step0, consts, bnd, loss)),
    )  # fmt: skip
    if rc == 2:
        raise MemoryError("hnn_train could not allocate its gradient")
    if rc != 0:
        raise ValueError("hnn_train refused its arguments")
    return loss
