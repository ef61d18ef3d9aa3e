"""The canonical time-series table: a pandas DataFrame whose columns are canonical signal
names (``t`` first, seconds; see ``msg_conventions/signals.yaml`` for every unit).

CSV round trip is lossless: floats are written with the shortest repr that reads back to the
same double, and pandas >= 3 parses them back exactly (tests/test_table.py checks it).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pandas as pd

from awd_sim.conventions import TABLE_COLUMNS
from awd_sim.params import read_text_file

__all__ = ["TableError", "empty_table", "save_csv", "load_csv", "read_csv_text", "to_table"]

_EXPECTED_CSV = "a CSV table (UTF-8 text, header with a 't' [s] column, one row per sample)"


class TableError(ValueError):
    """A CSV table cannot be read; the message names the file and what was expected."""


def to_table(columns: dict[str, np.ndarray | list[float]]) -> pd.DataFrame:
    """Build a table from ``{signal: values}``; columns are ordered as in the conventions."""
    unknown = [c for c in columns if c not in TABLE_COLUMNS]
    if unknown:
        raise KeyError(f"not canonical signal names: {unknown}; expected names from msg_conventions/signals.yaml")
    ordered = {c: np.asarray(columns[c], dtype=float) for c in TABLE_COLUMNS if c in columns}
    return pd.DataFrame(ordered)


def empty_table() -> pd.DataFrame:
    return pd.DataFrame({c: np.zeros(0) for c in TABLE_COLUMNS})


def save_csv(table: pd.DataFrame, path: str | Path) -> Path:
    """Write ``table`` as CSV (lossless for float64); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(path, index=False, float_format=None)
    return path


def read_csv_text(path: str | Path) -> str:
    """The text of a CSV file; a missing file, a directory, a binary or non-UTF-8 file raises :class:`TableError`
    naming the file and what was expected."""
    return read_text_file(path, _EXPECTED_CSV, TableError)


def load_csv(path: str | Path) -> pd.DataFrame:
    """Read a CSV written by :func:`save_csv` (or any CSV with a ``t`` column) as float64.

    Raises :class:`TableError` (naming the file, and the column for a non-numeric value)."""
    text = read_csv_text(path)
    try:
        raw = pd.read_csv(io.StringIO(text))
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as e:
        raise TableError(f"{path}: not a readable CSV ({e}); expected {_EXPECTED_CSV}") from None
    if "t" not in raw.columns:
        raise TableError(f"{path}: no time column 't' [s]; columns are {list(raw.columns)}")
    for c in raw.columns:
        try:
            raw[c] = raw[c].astype(float)
        except (ValueError, TypeError):
            raise TableError(f"{path}: column {c!r} has a non-numeric value; expected numbers in SI units") from None
    return raw.astype(float)
