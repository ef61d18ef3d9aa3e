"""Measured logs as they come from the proving ground: raw CAN with DBC, ASAM MDF 3/4, CSV with its own channel
names, turned into the canonical table by a channel map (``--channels MAP.yaml``, docs/REAL_LOG.md).

    channel_map  the map file: canonical signal <- channel or expression, unit, scale, offset, interpolation
    expr         the restricted expression of channels (ast whitelist, no eval)
    units        pint conversion to the SI unit of msg_conventions/signals.yaml
    align        the common time base; gaps kept as NaN, never bridged beyond max_gap_s
    can_log      python-can reading + cantools decoding; mdf: asammdf reading and writing
    tabulate     channels + map -> canonical table

This module imports nothing heavy: asammdf, cantools, python-can and pint load only when a log needs them.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pandas as pd

__all__ = ["RAW_SUFFIXES", "is_raw_log", "load_log_table"]

#: file name endings read through a channel map (CAN logs and MDF files); ``.csv`` only with ``--channels``
RAW_SUFFIXES = (".log", ".asc", ".blf", ".trc", ".mf4", ".mdf", ".dat")


def is_raw_log(path: str | Path) -> bool:
    """A CAN log or MDF file (by its name's ending), which needs this package to be read."""
    return Path(path).suffix.lower() in RAW_SUFFIXES


def _csv_channels(path: Path, cmap) -> tuple[dict, dict]:
    from awd_sim.workbench.formats.align import Series
    from awd_sim.workbench.formats.errors import FormatError

    try:
        raw = pd.read_csv(path)
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as e:
        raise FormatError(f"{path}: not a readable CSV ({e})") from None
    if "t" not in raw.columns:
        raise FormatError(f"{path}: no time column 't' [s]; columns are {list(raw.columns)}")
    t = pd.to_numeric(raw["t"], errors="coerce").to_numpy(dtype=float)
    series = {
        str(c): Series(str(c), t, pd.to_numeric(raw[c], errors="coerce").to_numpy(dtype=float))
        for c in raw.columns
        if c != "t"
    }
    return series, {}


def load_log_table(
    path: str | Path, channels: str | Path | None = None, dbc: Sequence[str | Path] = ()
) -> pd.DataFrame:
    """The canonical table of a CAN log, an MDF file or a CSV with other channel names, read through the channel
    map ``channels`` (an MDF file written by ``awd-sim export --mf4`` needs none: its channels are canonical).

    Raises FormatError (a MeasurementError) naming the file and the channel, key or signal."""
    from awd_sim.workbench.formats.channel_map import identity_map, load_channel_map
    from awd_sim.workbench.formats.errors import FormatError
    from awd_sim.workbench.formats.tabulate import build_table

    p = Path(path)
    suffix = p.suffix.lower()
    if p.is_dir():
        raise FormatError(f"{p}: a directory; expected a CAN log, MDF or CSV file (a bag needs no channel map)")
    if not p.is_file():
        raise FormatError(f"{p}: no such log file")
    if suffix in (".mf4", ".mdf", ".dat"):
        from awd_sim.workbench.formats.mdf import mdf_channel_names, read_mdf_channels

        cmap = load_channel_map(channels) if channels else identity_map(mdf_channel_names(p), str(p))
        series, units = read_mdf_channels(p, cmap)
    elif channels is None:
        raise FormatError(f"{p}: a raw log needs a channel map (--channels MAP.yaml, docs/REAL_LOG.md)")
    elif suffix == ".csv":
        cmap = load_channel_map(channels)
        series, units = _csv_channels(p, cmap)
    elif suffix in (".log", ".asc", ".blf", ".trc"):
        from awd_sim.workbench.formats.can_log import read_can_channels

        cmap = load_channel_map(channels)
        series, units = read_can_channels(p, cmap, dbc)
    else:
        raise FormatError(f"{p}: unknown log format {suffix!r}; expected one of {list(RAW_SUFFIXES) + ['.csv']}")
    return build_table(cmap, series, units, str(p))
