# One BLAS / torch thread while training: the matrices are small and the cores are shared.
"""Thread limits for identification runs.

Training works on matrices of a few thousand rows by a few hundred columns.
Multithreaded OpenBLAS gains nothing there and, on a busy two-core machine,
made a 3000 x 20 least-squares solve fourteen times slower than one thread.
:func:`limit_threads` sets the OpenBLAS copies bundled with numpy and SciPy
(and torch, when it is loaded) to ``n`` threads.
"""

from __future__ import annotations

import ctypes
import glob
import os
import sys

_SETTERS = ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
            "openblas_set_num_threads64_", "openblas_set_num_threads")


def _openblas_libraries() -> list[str]:
    paths = []
    for pkg in ("numpy", "scipy"):
        mod = sys.modules.get(pkg)
        if mod is None:
            continue
        libs = os.path.join(os.path.dirname(os.path.dirname(mod.__file__)), f"{pkg}.libs")
        paths += sorted(glob.glob(os.path.join(libs, "*openblas*.so*")))
    return paths


def limit_threads(n: int = 1) -> list[str]:
    """Limit OpenBLAS (numpy's and SciPy's) and torch to ``n`` threads; returns what was limited."""
    done = []
    for path in _openblas_libraries():
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in _SETTERS:
            fn = getattr(lib, name, None)
            if fn is not None:
                fn(ctypes.c_int(int(n)))
                done.append(os.path.basename(path))
                break
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(int(n))
        done.append("torch")
    return done
