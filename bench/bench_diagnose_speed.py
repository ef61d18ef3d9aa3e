"""Wall time of one diagnosis per log (issue 9 target: a 20-25 s log diagnosed in <= 5 s on 2 cores).

    .venv/bin/python bench/bench_diagnose_speed.py [--cases NAME,...] [--processes N] [--json OUT]
        [--converter-points N]

Logs: every case of the diagnosis test set at full length (awd_sim.workbench.testset.cases) and the side-wind
slalom of tests/test_diagnose_plugin.py (the plug-in examples/effects/side_wind.py, 300 N at 0.8 m, seed 300,
20 s; the model has the plug-in listed but off at the catalogue defaults). Per log: one diagnose() of the case's
model (the logs are generated first and not timed; a warm-up diagnosis of a short log compiles the core), its wall
time, the number of simulations, the verdict and the best hypothesis. Summary: the max over the logs against the
target, with the load average before and after (the machine is shared: a load above the core count slows every
figure). ``--converter-points N``: the model and the truth get an N-point converter table (K and TR interpolated
linearly from the file's; issue 18's user had 41 points), which sets the cost of the co-simulation stability
check (awd_sim.models.powertrain_ice.check_cosim_stability). Per log the row also gives the check's cache misses
(distinct parameter sets it computed) and the time they took, and the cores used (CPU time of this process, its
threads included, over the wall time). Prints figures; asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml

from awd_sim.conventions import data_dir
from awd_sim.effects import CATALOGUE
from awd_sim.models import powertrain_ice
from awd_sim.params import Vehicle, load_scenario, load_vehicle
from awd_sim.workbench.diagnosis import diagnose
from awd_sim.workbench.testset import Case, Expected, MadeCase, cases, make_case

TARGET_S = 5.0
SIDE_WIND = Path(__file__).resolve().parents[1] / "examples" / "effects" / "side_wind.py"


def side_wind_case(tmp: Path) -> Case:
    """The side-wind slalom of tests/test_diagnose_plugin.py (truth ON at 300 N / 0.8 m, model OFF at defaults)."""
    params = data_dir("params")
    data = yaml.safe_load((params / "ice_suv.yaml").read_text())
    files = []
    for on in (True, False):
        entry: dict = {"plugin": str(SIDE_WIND), "enabled": on}
        if on:
            entry.update(force=300.0, lever_arm=0.8)
        data["/**"]["ros__parameters"]["effects"]["side_wind"] = entry
        f = tmp / f"ice_suv_side_wind_{'on' if on else 'off'}.yaml"
        f.write_text(yaml.safe_dump(data, sort_keys=False))
        files.append(f)
    truth, model = (load_vehicle(f) for f in files)
    sc = replace(load_scenario(params / "scenarios" / "ice_slalom_4wd.yaml"), duration=20.0)
    exp = (Expected("side_wind", "effects.side_wind.force", 300.0),)
    return Case("side_wind/slalom", "missing", "side wind 300 N at 0.8 m", model, truth, sc, 300, exp)


def fine_converter(v: Vehicle, points: int) -> Vehicle:
    """``v`` with an ``points``-point converter table (K(SR), TR(SR) interpolated linearly on a uniform SR grid)."""
    tc = v.ice.torque_converter
    sr = np.linspace(0.0, 1.0, points)
    k, tr = (np.interp(sr, tc.speed_ratio, y).tolist() for y in (tc.capacity_factor, tc.torque_ratio))
    new = replace(tc, speed_ratio=sr.tolist(), capacity_factor=k, torque_ratio=tr)
    return replace(v, ice=replace(v.ice, torque_converter=new))


def with_converter(c: Case, points: int | None) -> Case:
    if not points or c.model.ice is None:
        return c
    return replace(c, model=fine_converter(c.model, points), truth=fine_converter(c.truth, points))


class CheckTimer:
    """Counts the stability check's cache misses and their wall time (wraps the function that computes one)."""

    def __init__(self) -> None:
        self.misses, self.seconds = 0, 0.0
        self._inner = powertrain_ice._worst_exchange_growth

    def __call__(self, vehicle: Vehicle, cosim_step: float, internal_step: float) -> tuple[float, str]:
        n = len(powertrain_ice._GROWTH)
        t0 = time.perf_counter()
        out = self._inner(vehicle, cosim_step, internal_step)
        if len(powertrain_ice._GROWTH) > n:
            self.misses += 1
            self.seconds += time.perf_counter() - t0
        return out


def load() -> str:
    """The 1/5/15 min load average."""
    return "/".join(f"{x:.2f}" for x in os.getloadavg())


def run(m: MadeCase, processes: int) -> dict:
    """One timed diagnosis of ``m``'s model on its log; its table row printed, returned as a dict."""
    powertrain_ice._GROWTH.clear()
    timer = powertrain_ice._worst_exchange_growth = CheckTimer()
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        d = diagnose(m.measurement, m.case.model, processes=processes)
    finally:
        powertrain_ice._worst_exchange_growth = timer._inner
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    t = m.measurement.table["t"].to_numpy()
    best = d.best.name if d.best is not None else "-"
    cells = [m.case.name, f"{t[-1] - t[0]:.0f}", f"{wall:.2f}", f"{cpu / wall:.2f}", d.n_simulations, timer.misses,
             f"{timer.seconds:.2f}", d.verdict, best]  # fmt: skip
    print("| " + " | ".join(map(str, cells)) + " |", flush=True)
    return {"case": m.case.name, "log_s": float(t[-1] - t[0]), "wall_s": wall, "n_sims": d.n_simulations,
            "cores_used": cpu / wall, "check_misses": timer.misses, "check_s": timer.seconds, "verdict": d.verdict,
            "best": best}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", help="comma-separated case names (default: all, and side_wind/slalom)")
    ap.add_argument("--processes", type=int, default=2, help="diagnose(processes=) (default 2)")
    ap.add_argument("--json", help="write the rows as JSON")
    ap.add_argument("--converter-points", type=int, help="N-point converter table in model and truth (default: file's)")
    args = ap.parse_args(argv)
    want = set(args.cases.split(",")) if args.cases else None
    warnings.simplefilter("ignore")
    names = [c.name for c in cases()] + ["side_wind/slalom"]
    if want is not None and not want & set(names):
        print(f"no case selected; names: {names}", file=sys.stderr)
        return 2
    warm = cases(short=True)[0]  # compiles the core and fills the caches outside the timed runs
    diagnose(make_case(replace(warm, scenario=replace(warm.scenario, duration=3.0))).measurement, warm.model)
    print(f"cores: {os.cpu_count()}, processes: {args.processes}, load average before: {load()}")
    print("| case | log s | wall s | cores used | simulations | check misses | check s | verdict | best |")
    print("|---|---|---|---|---|---|---|---|---|")
    pts = args.converter_points
    made = [make_case(with_converter(c, pts)) for c in cases(short=False) if want is None or c.name in want]
    rows = [run(m, args.processes) for m in made]
    if want is None or "side_wind/slalom" in want:
        before = dict(CATALOGUE)  # the plug-in registers in the catalogue: only for this log
        try:
            with tempfile.TemporaryDirectory() as tmp:
                rows.append(run(make_case(with_converter(side_wind_case(Path(tmp)), pts)), args.processes))
        finally:
            CATALOGUE.clear()
            CATALOGUE.update(before)
    worst = max(rows, key=lambda r: r["wall_s"])
    walls = sorted(r["wall_s"] for r in rows)
    print(
        f"max {worst['wall_s']:.2f} s ({worst['case']}), median {walls[len(walls) // 2]:.2f} s, total "
        f"{sum(walls):.0f} s over {len(rows)} logs; target <= {TARGET_S:.0f} s: "
        f"{'met' if worst['wall_s'] <= TARGET_S else 'NOT met'} ({sum(w > TARGET_S for w in walls)} above)"
    )
    print(f"load average after: {load()} (1/5/15 min, {os.cpu_count()} cores)")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
