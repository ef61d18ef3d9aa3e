"""Signals of different rasters onto one common time base, gaps kept as gaps.

A :class:`Series` is one channel as logged: its own sample times ``t`` [s] (increasing) and values (NaN where a
sample is invalid). :func:`common_grid` builds the uniform grid ``t0 + k dt`` [s]:

* ``dt = 1 / rate_hz``, or for ``rate_hz = "fastest"`` the median sample spacing of the fastest series (its rate
  rounded to 9 significant digits);
* ``span = "overlap"`` (default): from the latest first sample to the earliest last sample of all series
  (every signal has data at both ends), ``"union"``: from the earliest first to the latest last sample;
* ``k = 0, 1, ...`` while ``t0 + k dt <= t1`` (within 1e-9 dt: a regular raster keeps its last sample; the same
  grid as comma2k19's to_canonical.py, ``numpy.arange(t0, t1, dt)``, unless t1 falls on the grid).

:func:`to_grid` fills a grid point from the two samples around it, only if they are at most ``max_gap_s`` apart
(or the point coincides with a sample): ``linear`` interpolates between them (``numpy.interp``, no anti-aliasing
filter, so a grid coarser than the raster picks values off the line between two neighbouring samples),
``previous`` holds the earlier one (flags, gear numbers). Across a longer gap and outside the series a point stays
NaN: a gap is never bridged.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Series", "common_grid", "to_grid", "INTERPOLATIONS", "SPANS"]

INTERPOLATIONS = ("linear", "previous")
SPANS = ("overlap", "union")


@dataclass(frozen=True)
class Series:
    """One logged channel: sample times ``t`` [s], increasing, and ``values`` (NaN = no valid sample)."""

    name: str
    t: np.ndarray
    values: np.ndarray

    def finite(self) -> Series:
        ok = np.isfinite(self.values) & np.isfinite(self.t)
        return Series(self.name, self.t[ok], self.values[ok])


def common_grid(series: Sequence[Series], rate_hz: float | str, span: str = "overlap") -> tuple[float, float, int]:
    """The uniform time grid of ``series`` (rules: module doc) as ``(t0 [s], dt [s], n)``: ``t0 + dt * arange(n)``.
    ValueError if they do not overlap."""
    live = [f for f in (s.finite() for s in series) if f.t.size]  # a channel's span is that of its valid samples
    if not live:
        raise ValueError("no channel has a sample")
    if rate_hz == "fastest":
        spacing = [float(np.median(np.diff(s.t))) for s in live if s.t.size > 1]
        if not spacing:
            raise ValueError("rate 'fastest': no channel has two samples")
        dt = 1.0 / float(f"{1.0 / min(spacing):.9g}")  # 9 digits: arange(0, 10, 0.01) is 100 Hz, not 100.0000001
    else:
        dt = 1.0 / float(rate_hz)
    firsts, lasts = [float(s.t[0]) for s in live], [float(s.t[-1]) for s in live]
    t0, t1 = (max(firsts), min(lasts)) if span == "overlap" else (min(firsts), max(lasts))
    if not t1 > t0:
        late = live[int(np.argmax(firsts))].name
        raise ValueError(f"the channels do not overlap in time ({late!r} starts at {t0:g} s, after another ends)")
    return t0, dt, int(np.floor((t1 - t0) / dt + 1e-9)) + 1


def to_grid(s: Series, grid: np.ndarray, max_gap_s: float, interpolation: str = "linear") -> np.ndarray:
    """Values of ``s`` on ``grid`` [s]: bridged only between samples at most ``max_gap_s`` [s] apart (module doc)."""
    s = s.finite()
    out = np.full(grid.shape, np.nan)
    if s.t.size == 0 or grid.size == 0:
        return out
    tol = 1e-9 * max(1.0, float(np.max(np.abs(grid))))
    left = np.searchsorted(s.t, grid + tol, side="right") - 1
    li = np.clip(left, 0, s.t.size - 1)
    ri = np.clip(li + 1, 0, s.t.size - 1)
    exact = (left >= 0) & (np.abs(grid - s.t[li]) <= tol)
    between = (left >= 0) & (li + 1 < s.t.size) & (s.t[ri] - s.t[li] <= max_gap_s + tol)
    fill = exact | between
    if interpolation == "previous":
        out[fill] = s.values[li[fill]]
    else:
        out[fill] = np.interp(grid[fill], s.t, s.values)
    return out
