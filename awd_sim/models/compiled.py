"""How the physics core is compiled: one decorator, named-record states, and nothing else.

Every model's per-step arithmetic is a numba ``@kernel`` (``numba.njit(cache=True)``): compiled on first use,
cached on disk, so a later process starts from the cache. There is exactly one implementation: with
``NUMBA_DISABLE_JIT=1`` the same functions run as plain Python (for debugging and coverage).

The cache lives in :data:`CACHE_DIR`, a directory named after a hash of the compiled sources (this package's
``models/*.py``), unless ``NUMBA_CACHE_DIR`` is set: numba checks only the time stamp of the file that defines a
function, not of the files it calls, so an edited tyre model would otherwise leave stale chassis code cached.

States, parameters and inputs are *named records* (numpy structured scalars), never positional vectors:
``record(DTYPE)`` returns a one-element array (what kernels take) and ``fields_of(arr)`` a view of its element
with attribute access (``st.vx``, ``st.wheel_speed[2]``) that writes through to the array, so Python code and
tests read and set states by name while the kernels work on the same memory.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numba
import numpy as np
from numba.extending import overload

__all__ = [
    "kernel",
    "array_kernel",
    "record",
    "records",
    "fields_of",
    "copy_fields",
    "make_dtype",
    "CACHE_DIR",
    "source_hash",
]


def source_hash(paths) -> str:
    """Short SHA-256 of the contents of ``paths`` (sorted), for cache keys."""
    digest = hashlib.sha256()
    for path in sorted(Path(p) for p in paths):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _cache_dir() -> Path:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    if not os.access(root if root.exists() else root.parent, os.W_OK):
        root = Path(tempfile.gettempdir())
    return root / "awd_sim" / f"kernels-{source_hash(Path(__file__).parent.glob('*.py'))}"


#: where compiled kernels (and generated effect shims, awd_sim.models.effect_shim) are cached
CACHE_DIR = _cache_dir()
numba.config.CACHE_DIR = str(CACHE_DIR)

#: the decorator of every compiled physics function (no fastmath: results are IEEE-exact and reproducible);
#: nogil: a compiled call releases the GIL, so simulate_batch's threads run their loops on all cores at once;
#: no NRT (numba's reference-counted arrays): kernels only read and write the arrays they are given, never
#: allocate or return new ones, and without NRT a call does not incref/decref (atomically) every array argument,
#: which cost about a third of the loop (4.45 -> 2.95 ms for the ICE AWD slalom). Effect plug-ins are compiled
#: with it too, so a plug-in's wrench or filter may use arithmetic, math and its records, not new arrays.
#: error_model="numpy": a float division by zero gives inf/NaN (IEEE) instead of raising ZeroDivisionError,
#: which removes a test and branch from every division (results are bitwise those of the "python" model
#: otherwise; 2.73 -> 2.63 ms CPU for the ICE AWD slalom loop); a non-finite state still ends the run through
#: chassis_kernels.state_status.
kernel = numba.njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
#: the decorator of compiled helpers outside the physics loop that allocate their results (the workbench's
#: zero-phase filter and the ISO 18571 DTW): numba's reference counting on, otherwise as ``kernel``
array_kernel = numba.njit(cache=True, nogil=True)


def make_dtype(fields: list[tuple]) -> np.dtype:
    """An aligned structured dtype from (name, 'f8' | 'i8' | 'b1' [, shape]) tuples."""
    return np.dtype(fields, align=True)


def records(n: int, dtype: np.dtype, fill: float = 0.0) -> np.ndarray:
    """``n`` records of ``dtype`` filled with ``fill``: a plain structured array, which numba takes fastest, or
    a ``np.recarray`` under NUMBA_DISABLE_JIT, where the kernels run as Python and need attribute access."""
    if fill != 0.0 and dtype.itemsize == 8 * len(dtype.names) and all(dtype[k] == np.float64 for k in dtype.names):
        arr = np.full((n, len(dtype.names)), fill).view(dtype).reshape(n)  # plain f8 fields, no padding: one pass
    else:
        arr = np.zeros(n, dtype=dtype)  # zeroed, padding included (records compare and copy as bytes)
        if fill != 0.0:
            for name in dtype.names:
                arr[name] = fill
    return arr.view(np.recarray) if numba.config.DISABLE_JIT else arr


def record(dtype: np.dtype, **values) -> np.ndarray:
    """A zeroed one-element record array (``records``) of ``dtype`` with the named fields set from ``values``."""
    arr = records(1, dtype)
    if values:
        if unknown := values.keys() - set(dtype.names):
            raise ValueError(f"no field of name {sorted(unknown)[0]}")
        arr[0] = tuple(values.get(name, 0) for name in dtype.names)  # one assignment: 3x faster than per field
    return arr


def fields_of(arr: np.ndarray) -> np.record:
    """Attribute view (``rec.name``) of a one-element record array's element; assignments write through."""
    return arr.view(np.recarray)[0]


def copy_fields(dst, src) -> None:
    """Copy every field of record ``src`` that record ``dst`` also has (by name); compiled code binds the field
    list at compile time (one assignment per shared field)."""
    for name in src.dtype.names:
        if name in dst.dtype.names:
            dst[name] = src[name]


@overload(copy_fields)
def _copy_fields_compiled(dst, src):
    shared = [name for name in src.fields if name in dst.fields]
    lines = ["def impl(dst, src):", *(f"    dst.{name} = src.{name}" for name in shared), "    return None"]
    scope = {"__name__": __name__}  # the generated impl belongs to this module (numba's cache re-imports it)
    exec("\n".join(lines), scope)
    return scope["impl"]
