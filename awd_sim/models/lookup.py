"""Small interpolation tables used in the inner loop (scalar, clamped at the ends), as compiled kernels.

The kernels work on breakpoint arrays with an explicit length ``n`` (so tables can live in fixed-size fields of a
parameters record); :class:`Table1D` and :class:`Table2D` are the Python faces that hold exact-length arrays.
"""

from __future__ import annotations

import numpy as np

from awd_sim.models.compiled import kernel

__all__ = ["cell", "interp1", "interp2", "Table1D", "Table2D"]


@kernel
def cell(xs, n: int, x: float) -> tuple[int, float]:
    """Index i and weight w with x = (1-w) xs[i] + w xs[i+1], clamped to the first ``n`` breakpoints ``xs``.

    i is ``bisect_right(xs, x) - 1`` (the last breakpoint <= x); kept in [0, n-2] so a NaN cannot index past
    the table (its weight is NaN)."""
    if x <= xs[0]:
        return 0, 0.0
    if x >= xs[n - 1]:
        return n - 2, 1.0
    lo, hi = 0, n
    while lo < hi:  # bisect_right
        mid = (lo + hi) // 2
        if x < xs[mid]:
            hi = mid
        else:
            lo = mid + 1
    i = min(max(lo - 1, 0), n - 2)
    return i, (x - xs[i]) / (xs[i + 1] - xs[i])


@kernel
def interp1(xs, ys, n: int, x: float) -> float:
    """y(x) by linear interpolation on the first ``n`` points, constant beyond the ends (numpy.interp semantics)."""
    i, w = cell(xs, n, x)
    return ys[i] + w * (ys[i + 1] - ys[i])


@kernel
def interp2(xs, nx: int, ys, ny: int, zs, x: float, y: float) -> float:
    """z(x, y) by bilinear interpolation; ``zs[j, i]`` the value at (xs[i], ys[j]) (row j of ``ny``, ``nx`` used)."""
    i, wx = cell(xs, nx, x)
    j, wy = cell(ys, ny, y)
    z0 = zs[j, i] + wx * (zs[j, i + 1] - zs[j, i])
    z1 = zs[j + 1, i] + wx * (zs[j + 1, i + 1] - zs[j + 1, i])
    return z0 + wy * (z1 - z0)


class Table1D:
    """y(x) by linear interpolation, constant beyond the ends (numpy.interp semantics, scalar speed)."""

    def __init__(self, xs: list[float], ys: list[float]):
        if len(xs) != len(ys) or len(xs) < 2:
            raise ValueError("Table1D needs two or more breakpoints and as many values")
        self.xs, self.ys = np.array(xs, dtype=float), np.array(ys, dtype=float)
        self.n = len(self.xs)

    def __call__(self, x: float) -> float:
        return float(interp1(self.xs, self.ys, self.n, float(x)))


class Table2D:
    """z(x, y) by bilinear interpolation on a grid; ``zs`` row-major with len(ys) rows of len(xs)."""

    def __init__(self, xs: list[float], ys: list[float], zs: list[float]):
        nx, ny = len(xs), len(ys)
        if len(zs) != nx * ny or nx < 2 or ny < 2:
            raise ValueError("Table2D needs a grid of at least 2x2 with len(zs) == len(xs) * len(ys)")
        self.xs, self.ys = np.array(xs, dtype=float), np.array(ys, dtype=float)
        self.rows = np.array(zs, dtype=float).reshape(ny, nx)

    def __call__(self, x: float, y: float) -> float:
        return float(interp2(self.xs, len(self.xs), self.ys, len(self.ys), self.rows, float(x), float(y)))
