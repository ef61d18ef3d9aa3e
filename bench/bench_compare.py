"""Wall time of compare() for a 60 s, 100 Hz measurement with every table signal (target < 5 s), and of the
whole ``awd-sim compare`` pipeline (load CSV, open-loop simulation, compare) against log length.

Prints figures; no pass/fail.
Run: .venv/bin/python bench/bench_compare.py [--lengths 100,1000] [--big-rows 5000000]

* ``--lengths``: log lengths [s] (100 Hz CSV logs of the ICE SUV's inputs and outputs) for the pipeline timing
  (target: 1000 s in <= 10 s, time linear in the length);
* ``--big-rows N``: also write an N-row CSV (1 kHz, the 13 columns of a real CAN log) and report the wall time
  and peak RSS [MB] of the compare pipeline in a child process (target <= 2 GB RSS or a clear error before
  the log is loaded). 5e6 rows is a ~0.5 GB file and takes about a minute to write.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # run from a source checkout

from awd_sim.conventions import OUTPUT_SIGNALS, TABLE_COLUMNS  # noqa: E402
from awd_sim.workbench.reporting.report import write_report  # noqa: E402
from awd_sim.workbench.reporting.where import regime_breakdown  # noqa: E402
from awd_sim.workbench.residual.compare import compare  # noqa: E402


def synthetic_pair(duration_s: float = 60.0, rate_hz: float = 100.0) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Measured table (noise, bias, a dropout, a 40 ms delay) and a 'simulated' table with every column."""
    rng = np.random.default_rng(0)
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    sim = {"t": t}
    for i, c in enumerate(TABLE_COLUMNS[1:]):
        sim[c] = np.sin((0.2 + 0.03 * i) * t + i) + 0.4 * np.sin((0.9 + 0.05 * i) * t)
    sim = pd.DataFrame(sim)
    sim["vx"] = 20 + 8 * np.sin(0.1 * t)
    sim["gear"] = np.clip(np.floor(sim["vx"] / 7), 1, 6)
    sim["awd_pressure"] = np.where(np.sin(0.3 * t) > 0, 3e5, 0.0)
    meas = sim.copy()
    for c in OUTPUT_SIGNALS:
        if c == "gear":
            continue
        meas[c] = np.interp(t - 0.04, t, sim[c]) * 1.01 + 0.01 + 0.02 * rng.standard_normal(t.size)
    meas.loc[3000:3100, "ay"] = np.nan
    return meas, sim


def _time(fn, repeat: int = 3) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def synthetic_log(duration_s: float, rate_hz: float = 100.0) -> pd.DataFrame:
    """A drive-like canonical log: throttle/steer inputs, vx, ax, ay, yaw_rate, engine speed and wheel speeds."""
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    vx = 20.0 + 5.0 * np.sin(2 * np.pi * t / 120.0)
    steer = 0.01 * np.sin(2 * np.pi * t / 7.0)
    d = {
        "t": t,
        "throttle": np.clip(0.2 + 0.1 * np.sin(2 * np.pi * t / 120.0 + 1.0), 0, 1),
        "brake": np.zeros_like(t),
        "steer": steer,
        "vx": vx,
        "ax": np.gradient(vx, t),
        "ay": vx**2 * steer / 2.7,
        "yaw_rate": vx * steer / 2.7,
        "engine_speed": 200.0 + 3.0 * vx,
    }
    for w in ("fl", "fr", "rl", "rr"):
        d[f"wheel_speed_{w}"] = vx / 0.36
    return pd.DataFrame(d)


def _pipeline(path: Path, vehicle: str) -> dict[str, float]:
    from awd_sim.workbench.cli import compare_log

    t0 = time.perf_counter()
    lc = compare_log(path, vehicle)
    out = dict(lc.timings)
    out["total"] = time.perf_counter() - t0
    return out


def bench_lengths(lengths: list[float], vehicle: str) -> None:
    print("\ncompare pipeline (load + open-loop simulation + compare) vs log length, 100 Hz CSV, ICE SUV:")
    with tempfile.TemporaryDirectory() as tmp:
        for length in lengths:
            p = Path(tmp) / f"log_{length:g}.csv"
            synthetic_log(length).to_csv(p, index=False, float_format="%.6g")
            tm = _pipeline(p, vehicle)
            parts = ", ".join(f"{k} {v:.2f} s" for k, v in tm.items())
            print(f"  {length:7.0f} s log ({int(length * 100)} rows): {parts}")


def bench_big(rows: int, vehicle: str) -> None:
    """Peak RSS of the compare pipeline on an ``rows``-row, 1 kHz CSV, measured in a child process."""
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "big.csv"
        t0 = time.perf_counter()
        chunk = 500_000
        with open(p, "w") as f:
            for i, start in enumerate(range(0, rows, chunk)):
                n = min(chunk, rows - start)
                df = synthetic_log(n / 1000.0, rate_hz=1000.0).iloc[:n].copy()
                df["t"] = (start + np.arange(len(df))) / 1000.0  # exact grid: no duplicate at chunk edges
                df.to_csv(f, index=False, header=(i == 0), float_format="%.10g")
        size = p.stat().st_size / 1e6
        print(
            f"\nbig log: {rows} rows, {rows / 1000.0:.0f} s at 1 kHz, {size:.0f} MB (written in "
            f"{time.perf_counter() - t0:.1f} s)"
        )
        code = (
            "import resource, sys, time\n"
            "from awd_sim.workbench.cli import compare_log\n"
            "t0 = time.perf_counter()\n"
            "try:\n"
            f"    lc = compare_log({str(p)!r}, {vehicle!r}); print('result: compared', lc.timings)\n"
            "except Exception as e:\n"
            "    print('result:', type(e).__name__, e)\n"
            "print(f'wall {time.perf_counter() - t0:.1f} s, peak RSS '\n"
            "      f'{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB')\n"
        )
        root = Path(__file__).resolve().parent.parent
        out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True)
        print("  " + (out.stdout.strip() or out.stderr.strip()[-2000:]).replace("\n", "\n  "))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--lengths", default="100,1000", help="comma-separated log lengths [s] for the pipeline timing")
    ap.add_argument("--big-rows", type=int, default=0, help="also measure RSS on a CSV with this many rows")
    ap.add_argument("--vehicle", default="params/ice_suv.yaml")
    args = ap.parse_args()
    meas, sim = synthetic_pair()
    n_out = sum(c in meas for c in OUTPUT_SIGNALS)
    print(f"measurement: {len(meas)} rows x {meas.shape[1]} columns ({n_out} output signals), 60 s at 100 Hz")
    t_plain = _time(lambda: compare(meas, sim))
    t_auto = _time(lambda: compare(meas, sim, time_offset="auto"))
    res = compare(meas, sim, time_offset="auto")
    t_regime = _time(lambda: regime_breakdown(res.measured, res.simulated))
    print(f"compare (no offset estimation):   {t_plain:.3f} s  (target < 5 s)")
    est_ms = res.time_offset * 1e3
    print(f"compare (time_offset='auto'):     {t_auto:.3f} s  (estimated offset {est_ms:.2f} ms, true 40 ms)")
    print(f"regime_breakdown:                 {t_regime:.3f} s")
    with tempfile.TemporaryDirectory() as tmp:
        t_report = _time(lambda: write_report(res, tmp), repeat=1)
    print(f"write_report (plots + HTML):      {t_report:.3f} s  (not part of the compare target)")
    print(f"signals passing: {sum(s.passed for s in res.signals.values())}/{len(res.signals)}")
    lengths = [float(x) for x in args.lengths.split(",") if x.strip()]
    if lengths:
        bench_lengths(lengths, args.vehicle)
    if args.big_rows:
        bench_big(args.big_rows, args.vehicle)


if __name__ == "__main__":
    main()
