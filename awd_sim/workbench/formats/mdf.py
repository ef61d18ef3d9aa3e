"""ASAM MDF 3/4 files (``.mf4``, ``.mdf``, ``.dat``) through asammdf: read channels for a map, write our runs.

Reading: each channel by name (its first occurrence when several groups hold it), physical values (the file's
conversion applied), its own time stamps [s] and the unit the file declares. Writing (:func:`table_to_mdf`): one
channel group per set of signals sampled together (the same finite rows of the table), so a multi-rate table
keeps its rasters and NaN gaps are left out, not written; each channel carries its SI unit and its description
from msg_conventions/signals.yaml.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from awd_sim.conventions import conventions
from awd_sim.workbench.formats.align import Series
from awd_sim.workbench.formats.channel_map import ChannelMap
from awd_sim.workbench.formats.errors import FormatError
from awd_sim.workbench.formats.tabulate import owner_of

__all__ = ["MDF_SUFFIXES", "open_mdf", "mdf_channel_names", "read_mdf_channels", "table_to_mdf"]

MDF_SUFFIXES = (".mf4", ".mdf", ".dat")


def open_mdf(path: str | Path):
    """The asammdf.MDF of ``path`` (FormatError if it is missing or not an MDF file)."""
    from asammdf import MDF

    p = Path(path)
    if not p.is_file():
        raise FormatError(f"{p}: no such MDF file")
    try:
        return MDF(str(p))
    except Exception as e:  # asammdf raises MdfException, struct.error, ValueError... on a damaged file
        raise FormatError(f"{p}: not a readable MDF 3/4 file ({type(e).__name__}: {e})") from None


def mdf_channel_names(path: str | Path) -> list[str]:
    """Names of the channels in the file (time channels excluded)."""
    with open_mdf(path) as mdf:
        masters = {mdf.masters_db.get(g) for g in range(len(mdf.groups))}
        return [n for n in mdf.channels_db if n not in masters and n not in ("t", "time")]


def read_mdf_channels(path: str | Path, cmap: ChannelMap) -> tuple[dict[str, Series], dict[str, str | None]]:
    """The map's channels from the MDF file: (channel -> Series, channel -> declared unit or None)."""
    series: dict[str, Series] = {}
    units: dict[str, str | None] = {}
    with open_mdf(path) as mdf:
        for ch in cmap.channels():
            where = mdf.whereis(ch)
            if not where:
                raise FormatError(f"{path}: channel {ch!r} ({owner_of(cmap, ch)} in {cmap.source}) is not in the file")
            group, index = where[0]
            sig = mdf.get(ch, group=group, index=index)
            try:
                values = np.asarray(sig.samples, dtype=np.float64)
            except (TypeError, ValueError):
                raise FormatError(
                    f"{path}: channel {ch!r} holds {sig.samples.dtype} values; expected numbers"
                ) from None
            series[ch] = Series(ch, np.asarray(sig.timestamps, dtype=np.float64), values)
            units[ch] = sig.unit or None
    return series, units


def table_to_mdf(table: pd.DataFrame, out: str | Path) -> Path:
    """Write a canonical table (``t`` [s] and canonical columns, NaN = no sample) as an MDF 4 file ``out``."""
    from asammdf import MDF, Signal

    sigs = conventions().signals
    t = table["t"].to_numpy(dtype=np.float64)
    groups: dict[bytes, list[str]] = {}
    for c in table.columns:
        if c == "t":
            continue
        mask = np.isfinite(table[c].to_numpy(dtype=np.float64))
        if mask.any():
            groups.setdefault(np.packbits(mask).tobytes(), []).append(c)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with MDF(version="4.10") as mdf:
        for names in groups.values():
            mask = np.isfinite(table[names[0]].to_numpy(dtype=np.float64))
            group = [
                Signal(
                    samples=table[n].to_numpy(dtype=np.float64)[mask],
                    timestamps=t[mask],
                    name=n,
                    unit=sigs[n].unit,
                    comment=sigs[n].description,
                )
                for n in names
            ]
            mdf.append(group, comment="awd_sim canonical signals (msg_conventions/signals.yaml)")
        mdf.save(str(out), overwrite=True)
    return out
