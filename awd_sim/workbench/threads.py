"""One BLAS thread for the workbench's small linear algebra (:func:`single_blas_thread`).

The diagnosis multiplies vectors of some 10^4-10^5 samples and solves systems of a few dozen unknowns, thousands
of times, while its simulations already occupy the cores (``processes``). OpenBLAS splits every such product over
all cores and synchronises its threads for it; on a shared, loaded machine that synchronisation dominates (a dot
product of 26 000 samples, measured on the 2-core bench machine at load 3-5: 15 ms with the default 2 threads,
4 us with one). :func:`single_blas_thread` sets the OpenBLAS libraries of numpy and scipy to one thread for the
duration of a call and restores their previous setting after it. Libraries other than the OpenBLAS builds that the
numpy/scipy wheels bundle are left alone (then it does nothing).
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import ParamSpec, TypeVar

__all__ = ["single_blas_thread", "one_blas_thread"]

P = ParamSpec("P")
R = TypeVar("R")

#: (setter, getter) symbol pairs of the OpenBLAS builds bundled by the numpy (64-bit ints) and scipy wheels
_SYMBOLS = (
    ("scipy_openblas_set_num_threads64_", "scipy_openblas_get_num_threads64_"),
    ("scipy_openblas_set_num_threads", "scipy_openblas_get_num_threads"),
    ("openblas_set_num_threads64_", "openblas_get_num_threads64_"),
    ("openblas_set_num_threads", "openblas_get_num_threads"),
)
_LOCK = threading.Lock()
_depth = 0
_saved: list[tuple[Callable[[int], None], int]] = []


@functools.cache
def _controls() -> tuple[tuple[Callable[[int], None], Callable[[], int]], ...]:
    """(set, get) of every bundled OpenBLAS found next to numpy and scipy (loaded by importing them)."""
    import numpy
    import scipy

    out = []
    for pkg in (numpy, scipy):
        root = os.path.dirname(os.path.dirname(pkg.__file__ or ""))
        for path in sorted(glob.glob(os.path.join(root, f"{pkg.__name__}.libs", "*openblas*"))):
            try:
                lib = ctypes.CDLL(path)
            except OSError:
                continue
            for set_name, get_name in _SYMBOLS:
                if hasattr(lib, set_name) and hasattr(lib, get_name):
                    setter, getter = getattr(lib, set_name), getattr(lib, get_name)
                    setter.argtypes, setter.restype = [ctypes.c_int], None
                    getter.argtypes, getter.restype = [], ctypes.c_int
                    out.append((setter, getter))
                    break
    return tuple(out)


@contextmanager
def single_blas_thread() -> Iterator[None]:
    """Run the block with one OpenBLAS thread (module doc); nested uses keep the outermost setting."""
    global _depth
    with _LOCK:
        if _depth == 0:
            _saved[:] = [(s, int(g())) for s, g in _controls()]
            for s, _ in _saved:
                s(1)
        _depth += 1
    try:
        yield
    finally:
        with _LOCK:
            _depth -= 1
            if _depth == 0:
                for s, n in _saved:
                    s(n)
                _saved.clear()


def one_blas_thread(func: Callable[P, R]) -> Callable[P, R]:
    """Decorator: ``func`` runs inside :func:`single_blas_thread`."""

    @functools.wraps(func)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        with single_blas_thread():
            return func(*args, **kwargs)

    return wrapper
