"""How the physics core is compiled: one decorator, named-record states, and nothing else.

Every model's per-step arithmetic is a numba ``@kernel`` (``numba.njit(cache=True)``): compiled on first use,
cached on disk next to the source (or in numba's user-wide cache when that is read-only), so a later
process starts from the cache. There is exactly one implementation: with ``NUMBA_DISABLE_JIT=1`` the same
functions run as plain Python (for debugging and coverage).

States, parameters and inputs are *named records* (numpy structured scalars), never positional vectors:
``record(DTYPE)`` returns a one-element array (what kernels take) and ``fields_of(arr)`` a view of its element
with attribute access (``st.vx``, ``st.wheel_speed[2]``) that writes through to the array, so Python code and
tests read and set states by name while the kernels work on the same memory.
"""

from __future__ import annotations

import warnings

import numba
import numpy as np

__all__ = ["kernel", "record", "fields_of", "make_dtype"]

# tuples of compiled plug-in functions are numba's first-class functions; they work, the warning is noise
warnings.filterwarnings("ignore", category=numba.NumbaExperimentalFeatureWarning)

#: the decorator of every compiled physics function (no fastmath: results are IEEE-exact and reproducible)
kernel = numba.njit(cache=True)


def make_dtype(fields: list[tuple]) -> np.dtype:
    """An aligned structured dtype from (name, 'f8' | 'i8' | 'b1' [, shape]) tuples."""
    return np.dtype(fields, align=True)


def record(dtype: np.dtype, **values) -> np.ndarray:
    """A zeroed one-element record array of ``dtype`` with the named fields set from ``values``."""
    arr = np.zeros(1, dtype=dtype)
    for name, value in values.items():
        arr[0][name] = value
    return arr


def fields_of(arr: np.ndarray) -> np.record:
    """Attribute view (``rec.name``) of a one-element record array's element; assignments write through."""
    return arr.view(np.recarray)[0]
