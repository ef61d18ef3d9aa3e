"""Logged channels + a channel map -> the canonical table (awd_sim.table) on the map's time base.

Per canonical signal: the channels of its expression, when they share one raster (e.g. the signals of one CAN
message), are combined at their own sample times and the result put on the grid; channels of different rasters
are each put on the grid first and combined there (awd_sim.workbench.formats.align: gaps stay NaN). Then the unit
conversion (awd_sim.workbench.formats.units) gives SI. The unit a log declares for a channel must agree with the
map's ``unit:`` (same unit up to spelling), or the map is wrong.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from awd_sim.table import to_table
from awd_sim.workbench.formats.align import Series, common_grid, to_grid
from awd_sim.workbench.formats.channel_map import ChannelMap, SignalMap
from awd_sim.workbench.formats.errors import FormatError
from awd_sim.workbench.formats.units import UnitProblem, linear_conversion, quantity

__all__ = ["build_table", "owner_of"]


def owner_of(cmap: ChannelMap, channel: str) -> str:
    """``signals.<name>`` of the first signal that reads ``channel`` (for error messages)."""
    return next((f"signals.{s.name}" for s in cmap.signals.values() if channel in s.expr.names), "signals")


def _declared_unit(sig: SignalMap, units: Mapping[str, str | None], cmap: ChannelMap, log: str) -> str | None:
    """The unit the log declares for the signal's channels (None if it declares none); a contradiction of the
    map's unit or between the channels is a FormatError."""
    declared = [(c, units.get(c)) for c in sig.expr.names if units.get(c)]
    found: str | None = None
    for ch, u in declared:
        ref = sig.unit if sig.unit is not None else found
        if ref is None:
            found = u
            continue
        try:
            quantity(u, ch)
            a, b = linear_conversion(u, quantity(1.0, ch), quantity(0.0, ch), ref, ch)
        except UnitProblem:
            continue  # a unit text pint does not know (DBC comments, vendor spellings): the map's unit rules
        if not (np.isclose(a, 1.0, rtol=1e-12) and b == 0.0):
            raise FormatError(
                f"{cmap.source}: signals.{sig.name}: unit {ref!r} but {log} declares channel {ch!r} in {u!r}; "
                "expected the unit the channel is logged in"
            )
    return sig.unit if sig.unit is not None else found


def _on_grid(sig: SignalMap, series: Mapping[str, Series], grid: np.ndarray, max_gap_s: float) -> np.ndarray:
    chans = [series[c] for c in sig.expr.names]
    first = chans[0]
    if all(c.t is first.t or np.array_equal(c.t, first.t) for c in chans[1:]):
        native = sig.expr.evaluate({c.name: c.values for c in chans})
        return to_grid(Series(sig.name, first.t, native), grid, max_gap_s, sig.interpolation)
    gridded = {c.name: to_grid(c, grid, max_gap_s, sig.interpolation) for c in chans}
    return sig.expr.evaluate(gridded)


def build_table(
    cmap: ChannelMap, series: Mapping[str, Series], units: Mapping[str, str | None], log: str
) -> pd.DataFrame:
    """The canonical table of ``series`` (channel -> samples, ``units`` channel -> declared unit) under ``cmap``."""
    missing = [c for c in cmap.channels() if c not in series]
    if missing:
        raise FormatError(
            f"{log}: channel {missing[0]!r} ({owner_of(cmap, missing[0])} in {cmap.source}) is not in the log"
        )
    try:
        t0, dt, n = common_grid([series[c] for c in cmap.channels()], cmap.rate_hz, cmap.span)
    except ValueError as e:
        raise FormatError(f"{log}: {e} (channels of {cmap.source})") from None
    grid = t0 + dt * np.arange(n)
    cols: dict[str, np.ndarray] = {"t": dt * np.arange(n) if cmap.t0 == "first" else grid}
    for name, sig in cmap.signals.items():
        a, b = sig.conversion(_declared_unit(sig, units, cmap, log), cmap.source)
        cols[name] = a * _on_grid(sig, series, grid, cmap.max_gap_s) + b
    table = to_table(cols)
    table.attrs["source"] = log
    table.attrs["channel_map"] = cmap.source
    return table
