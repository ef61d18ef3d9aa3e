"""``awd-sim import`` and ``awd-sim export`` (added to the CLI by awd_sim.workbench.commands).

    awd-sim import LOG --channels MAP.yaml [--dbc DBC ...] --out OUT.csv|BAG_DIR
    awd-sim export BAG|CSV --mf4 OUT.mf4

``import`` turns a raw log (CAN + DBC, MDF 3/4, CSV with other channel names) into the canonical table through
the channel map and writes it as CSV (``OUT`` ending in ``.csv``) or as a rosbag2 bag (``OUT`` a new directory).
``export`` writes a run (bag directory or canonical CSV) as an MDF 4 file, units and descriptions in the channel
metadata. Exit codes: 0 written; 2 bad input (the message names the file and the channel, key or signal).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["cmd_import", "cmd_export"]


def _summary(table: pd.DataFrame) -> str:
    t = table["t"].to_numpy()
    dt = float(np.median(np.diff(t))) if t.size > 1 else float("nan")
    valid = ", ".join(f"{c} {100 * np.isfinite(table[c].to_numpy()).mean():.0f}%" for c in table.columns if c != "t")
    return f"{len(table)} rows, {t[-1] - t[0]:.2f} s at {1 / dt:.4g} Hz; valid samples: {valid}"


def cmd_import(args: argparse.Namespace) -> int:
    from awd_sim.table import save_csv
    from awd_sim.workbench.formats import load_log_table

    t0 = time.perf_counter()
    table = load_log_table(args.log, args.channels, args.dbc or ())
    wall = time.perf_counter() - t0
    out = Path(args.out)
    if out.suffix.lower() == ".csv":
        save_csv(table, out)
    else:
        from awd_sim.bag.exporter import table_to_bag

        if out.exists():
            raise FileExistsError(17, "the bag directory exists already; expected a new directory", str(out))
        table_to_bag(table, out)
    print(f"{args.log} -> {out}: {_summary(table)}")
    print(f"wall time: import {wall:.2f} s", file=sys.stderr)
    return 0


def _read_run(path: Path) -> pd.DataFrame:
    if path.is_dir():
        from awd_sim.bag.importer import bag_to_table

        return bag_to_table(path)
    from awd_sim.table import load_csv

    return load_csv(path)


def cmd_export(args: argparse.Namespace) -> int:
    from awd_sim.workbench.formats.mdf import table_to_mdf

    src = Path(args.run)
    table = _read_run(src)
    out = table_to_mdf(table, args.mf4)
    print(f"{src} -> {out}: {_summary(table)}")
    return 0
