"""Raw CAN logs (candump ``.log``, Vector ``.asc`` / ``.blf``, ``.trc``, python-can ``.csv``) decoded with DBC files.

Frames are read by python-can (``can.LogReader``), the channels ``MESSAGE.SIGNAL`` decoded by cantools (physical
values: the DBC's factor and offset applied, choices not substituted). A frame shorter than its message decodes the
signals it holds; the others are NaN for that frame (a gap, not a zero). Error and remote frames are skipped; with
the map's ``can: {channel: ...}`` only that bus interface's frames are used.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from awd_sim.workbench.formats.align import Series
from awd_sim.workbench.formats.channel_map import ChannelMap
from awd_sim.workbench.formats.errors import FormatError
from awd_sim.workbench.formats.tabulate import owner_of

__all__ = ["CAN_SUFFIXES", "load_dbc", "read_can_channels"]

CAN_SUFFIXES = (".log", ".asc", ".blf", ".trc")


def load_dbc(paths: Sequence[Path]) -> list[Any]:
    """The cantools databases of ``paths`` (FormatError names an unreadable DBC file)."""
    import cantools

    dbs = []
    for p in paths:
        try:
            dbs.append(cantools.database.load_file(str(p), database_format="dbc", strict=False))
        except FileNotFoundError:
            raise FormatError(f"{p}: no such DBC file") from None
        except Exception as e:  # cantools raises its ParseError, UnsupportedDatabaseFormatError, UnicodeError...
            first = str(e).splitlines()[0] if str(e) else type(e).__name__
            raise FormatError(f"{p}: not a readable DBC file ({first})") from None
    return dbs


def _resolve(cmap: ChannelMap, dbs: list[Any], dbc_names: list[str]) -> dict[str, tuple[Any, str]]:
    """channel ``MESSAGE.SIGNAL`` -> (cantools message, signal name)."""
    out = {}
    for ch in cmap.channels():
        msg_name, _, sig_name = ch.partition(".")
        where = f"{cmap.source}: {owner_of(cmap, ch)}: channel {ch!r}"
        if not sig_name:
            raise FormatError(f"{where}: expected MESSAGE.SIGNAL of the DBC files {dbc_names}")
        msg = next((m for db in dbs for m in db.messages if m.name == msg_name), None)
        if msg is None:
            raise FormatError(f"{where}: no message {msg_name!r} in the DBC files {dbc_names}")
        if sig_name not in [s.name for s in msg.signals]:
            raise FormatError(f"{where}: message {msg_name} has no signal {sig_name!r}; it has {msg.signal_tree}")
        out[ch] = (msg, sig_name)
    return out


def _frames(log: Path, ids: set[int], channel: str | None) -> dict[int, tuple[list[float], list[bytes]]]:
    import can

    frames: dict[int, tuple[list[float], list[bytes]]] = {i: ([], []) for i in ids}
    try:
        for m in can.LogReader(str(log)):
            if m.is_error_frame or m.is_remote_frame or m.arbitration_id not in frames:
                continue
            if channel is not None and str(m.channel) != channel:
                continue
            ts, data = frames[m.arbitration_id]
            ts.append(float(m.timestamp))
            data.append(bytes(m.data))
    except (ValueError, OSError, EOFError) as e:
        raise FormatError(f"{log}: not a readable CAN log ({e}); expected candump -l, .asc, .blf or .trc") from None
    return frames


def _decode(msg: Any, names: list[str], data: list[bytes]) -> dict[str, np.ndarray]:
    cols = {n: np.full(len(data), np.nan) for n in names}
    for i, d in enumerate(data):
        values = msg.decode(d, decode_choices=False, allow_truncated=True, allow_excess=True)
        for n in names:
            v = values.get(n)
            if v is not None:
                cols[n][i] = float(v)
    return cols


def read_can_channels(
    log: str | Path, cmap: ChannelMap, dbc: Sequence[str | Path] = ()
) -> tuple[dict[str, Series], dict[str, str | None]]:
    """The map's channels decoded from the CAN log ``log`` with the ``dbc`` files and the map's own ``dbc:``;
    returns (channel -> Series, channel -> the DBC signal's unit)."""
    log = Path(log)
    if not log.is_file():
        raise FormatError(f"{log}: no such CAN log file")
    paths = [Path(p) for p in dbc] + list(cmap.dbc)
    if not paths:
        raise FormatError(f"{log}: a CAN log needs a DBC file (--dbc DBC, or 'dbc:' in {cmap.source})")
    dbs = load_dbc(paths)
    resolved = _resolve(cmap, dbs, [p.name for p in paths])
    by_msg: dict[int, tuple[Any, list[str]]] = {}
    for msg, sig in resolved.values():
        by_msg.setdefault(msg.frame_id, (msg, []))[1].append(sig)
    frames = _frames(log, set(by_msg), cmap.can_channel)
    series: dict[str, Series] = {}
    units: dict[str, str | None] = {}
    for fid, (msg, sigs) in by_msg.items():
        ts, data = frames[fid]
        if not ts:
            ch = f"{msg.name}.{sigs[0]}"
            bus = f" on {cmap.can_channel}" if cmap.can_channel else ""
            raise FormatError(
                f"{log}: channel {ch!r} ({owner_of(cmap, ch)} in {cmap.source}): no frame of message {msg.name} "
                f"(0x{fid:X}){bus} in the log"
            )
        order = np.argsort(np.asarray(ts), kind="stable")
        t = np.asarray(ts)[order]
        decoded = _decode(msg, sigs, [data[i] for i in order])
        for sig in sigs:
            name = f"{msg.name}.{sig}"
            series[name] = Series(name, t, decoded[sig])
            units[name] = msg.get_signal_by_name(sig).unit or None
    return series, units
