"""Thread limits for one-core-per-process runs (torch intra-op threads and numpy's OpenBLAS).

Multi-threaded BLAS on a small, shared machine is slower than one thread, and numpy's bundled
OpenBLAS starts one thread per core for matrix-vector products as small as the controller's.
OpenBLAS is reached through ctypes (the library numpy loaded; no extra dependency); when it
cannot be found the functions do nothing for it.
"""

from __future__ import annotations

import ctypes
from functools import lru_cache

import numpy as np  # noqa: F401  (make sure numpy's OpenBLAS is loaded)

_SETTERS = ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads", "openblas_set_num_threads64_",
            "openblas_set_num_threads")
_GETTERS = ("scipy_openblas_get_num_threads64_", "scipy_openblas_get_num_threads", "openblas_get_num_threads64_",
            "openblas_get_num_threads")


@lru_cache(maxsize=1)
def _openblas_libs() -> tuple[ctypes.CDLL, ...]:
    libs = []
    try:
        with open("/proc/self/maps") as f:
            paths = sorted({line.split()[-1] for line in f if "openblas" in line.lower() and ".so" in line})
    except OSError:
        return ()
    for p in paths:
        try:
            libs.append(ctypes.CDLL(p))
        except OSError:
            pass
    return tuple(libs)


def _call(names: tuple[str, ...], *args: int) -> list[int]:
    out = []
    for lib in _openblas_libs():
        for name in names:
            fn = getattr(lib, name, None)
            if fn is not None:
                out.append(int(fn(*args) or 0) if not args else (fn(*args), 0)[1])
                break
    return out


def blas_threads() -> int | None:
    """Threads numpy's OpenBLAS may use (None if it was not found)."""
    vals = _call(_GETTERS)
    return max(vals) if vals else None


def limit_blas_threads(n: int = 1) -> None:
    """Use at most ``n`` threads in numpy's OpenBLAS (no torch import)."""
    _call(_SETTERS, n)


def limit_threads(n: int = 1) -> None:
    """Use at most ``n`` threads in torch (intra-op) and in numpy's OpenBLAS."""
    import torch

    torch.set_num_threads(n)
    limit_blas_threads(n)
