"""Campaign scaling: a 20-log campaign diagnosis on the serial, local and Dask back ends (issue 18).

    .venv/bin/python bench/bench_campaign.py [--logs N] [--duration S] [--repeat R] [--out DIR]

The logs: one car, the ICE SUV of params/ice_suv.yaml as the proving ground ran it (the truth: the file's car with
the test set's truth-model variant), measured by the test set's imperfect sensors, a seed per log; the model under
diagnosis lacks its aero drag: :func:`awd_sim.workbench.testset.campaign_logs`, N logs (default 20) of S seconds
(default 6) cycling through tip-in at 8 m/s, step steer at 20 m/s, coast-down from 30 m/s, tip-in at 14 m/s, each
sidecar stating the surveyed flat track (grade_angle 0: the grade held, the road friction fitted per log).

``awd-sim diagnose LOG ... --vehicle V --json`` runs with ``--processes 1`` (serial), ``--processes 2`` (the local
back end: each log resident on one of 2 forked worker processes, awd_sim.resident), ``--dask-local 2`` (a
LocalCluster of 2 worker processes started by the command: its start-up, the workers' imports and their first
kernel loads are in the wall time) and ``--scheduler ADDR`` (a LocalCluster started by this script before the
timing, its workers warmed by one campaign of two logs: a cluster that is up, as a user's real one is; it runs
only for its own row, since even idle it takes ~6 % of a core that the other rows' two processes would share).
Prints per back end the wall time, this process' CPU time (the workers' is not in it), the speed-up over serial,
the load average, and whether the campaign's JSON equals the serial one exactly (every number but the wall
time). ``--repeat R``: every back end R times in turn, the fastest kept (the least disturbed by other loads of a
shared machine; the speed-up is of the fastest runs). Asserts nothing; the machine should be quiet (load below
0.5 before), or every figure is the share of two cores that other work left.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from awd_sim.workbench.testset import campaign_logs  # noqa: E402


def load() -> str:
    return "/".join(f"{x:.2f}" for x in os.getloadavg())


def run(name: str, logs: list[Path], veh: Path, backend: list[str], out: Path) -> tuple[float, float, dict]:
    """(wall s, CPU s of this process, the campaign's JSON without its wall time) of one back end."""
    from awd_sim.cli import main

    js = out / f"{name}.json"
    args = ["diagnose", *map(str, logs), "--vehicle", str(veh), "--quiet", *backend, "--json", str(js)]
    w0, c0 = time.perf_counter(), time.process_time()
    with contextlib.redirect_stdout(io.StringIO()):  # the campaign's table: in the JSON
        main(args)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    doc = json.loads(js.read_text())
    doc.pop("wall_time_s")
    return wall, cpu, doc


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--logs", type=int, default=20, help="logs in the campaign (default 20)")
    ap.add_argument("--duration", type=float, default=6.0, help="seconds per log (default 6)")
    ap.add_argument("--repeat", type=int, default=1, help="runs per back end, the fastest kept (default 1)")
    ap.add_argument("--out", help="folder for the logs and results (default: a temporary one)")
    args = ap.parse_args()
    out = Path(args.out or tempfile.mkdtemp(prefix="bench_campaign_"))
    logs, veh = campaign_logs(out, args.logs, args.duration)
    from dask.distributed import LocalCluster

    def up() -> LocalCluster:
        """The shared cluster, its workers warmed by a campaign of two logs (a cluster that is up)."""
        c = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
        run("warm-up", logs[:2], veh, ["--scheduler", c.scheduler_address], out)
        return c

    main_cli = [("serial", ["--processes", "1"], 1), ("local", ["--processes", "2"], 2),
                ("dask LocalCluster, started by the command", ["--dask-local", "2"], 2),
                ("dask scheduler, cluster up", None, 2)]  # fmt: skip
    run("warm-up", logs[:1], veh, ["--processes", "1"], out)  # the kernels compiled or loaded before timing
    print(f"{args.logs} logs of {args.duration:g} s, one car ({veh.name}); load average before {load()} on "
          f"{os.cpu_count()} cores; {out}")  # fmt: skip
    print("| back end | workers | wall s | CPU s (this process) | speed-up | load after | identical to serial |")
    print("|---|---|---|---|---|---|---|")
    ref = None
    best: dict[str, tuple[float, float, dict]] = {}
    for _ in range(args.repeat):  # the back ends in turn, so a disturbance spreads over all of them
        for name, backend, _w in main_cli:
            # the shared cluster is up only for its own row: idle, its scheduler, nannies and workers still take
            # ~6 % of a core, which the other rows' two busy processes would share
            cluster = up() if backend is None else None
            got = run("_".join(name.split()[:2]).strip(","), logs, veh, backend or
                      ["--scheduler", cluster.scheduler_address], out)  # fmt: skip
            if cluster is not None:
                cluster.close()
            if name not in best or got[0] < best[name][0]:
                best[name] = got
    for name, _b, workers in main_cli:
        wall, cpu, doc = best[name]
        ref = ref or (wall, doc)
        same = "yes" if doc == ref[1] else "NO"
        print(f"| {name} | {workers} | {wall:.1f} | {cpu:.1f} | {ref[0] / wall:.2f}x | {load()} | {same} |",
              flush=True)  # fmt: skip
    d = ref[1]
    print(f"verdict {d['verdict']}, best {d['results'][0]['name'] if d['results'] else '-'}, "
          f"{d['n_simulations']} simulations")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
