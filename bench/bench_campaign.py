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
timing, its workers set up as the README advises (the profiler off: awd_sim.executor.DASK_WORKER_CONFIG) and
warmed by one campaign of two logs: a cluster that is up, as a user's real one is; it runs
only for its own row, since even idle it takes ~6 % of a core that the other rows' two processes would share).
Prints per back end the wall time, this process' CPU time (the workers' is not in it), the speed-up over serial,
the load average, and whether the campaign's JSON equals the serial one exactly (every number but the wall
time). ``--where``: then where the local back end's time goes: one more run with every call of the hosts timed
on its worker (each worker's busy time, the calls' waits for the slower worker, the command's own time: the wall
time less the slower worker's time per call), and the CPU share of an idle LocalCluster of 2 workers (the reason
the shared cluster is up only for its own row). ``--repeat R``: every back end R times in turn, the fastest kept
(the least disturbed by other loads of a shared machine; the speed-up is of the fastest runs). Asserts nothing;
the machine should be quiet (load below 0.5 before), or every figure is the share of two cores that other work
left.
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


#: (the log file, resident's own _call_resident and _make_resident) while --where times the hosts' calls
_TIMING: dict = {}


def _note(method: str, t0: float) -> None:
    with _TIMING["log"].open("a") as f:
        f.write(f"{os.getpid()} {method} {t0:.6f} {time.perf_counter():.6f}\n")


def _timed_call(token, method, items):
    """resident._call_resident, its time on the worker noted (module level: the pools pickle it by name)."""
    t0 = time.perf_counter()
    try:
        return _TIMING["call"](token, method, items)
    finally:
        _note(method, t0)


def _timed_make(token, items):
    """resident._make_resident, timed as _timed_call."""
    t0 = time.perf_counter()
    try:
        return _TIMING["make"](token, items)
    finally:
        _note("make", t0)


def where_time_goes(logs: list[Path], veh: Path, out: Path) -> None:
    """The local back end's time, split (module doc, --where): the timing wrappers are installed before the
    workers are forked, so they run there."""
    import awd_sim.resident as R

    log = out / "host_calls.txt"
    log.unlink(missing_ok=True)
    _TIMING.update(log=log, call=R._call_resident, make=R._make_resident)
    R._call_resident, R._make_resident = _timed_call, _timed_make
    try:
        wall, _, _ = run("where", logs, veh, ["--processes", "2"], out)
    finally:
        R._call_resident, R._make_resident = _TIMING["call"], _TIMING["make"]
    rows = sorted((float(t0), float(t1), pid) for pid, _, t0, t1 in (ln.split() for ln in log.read_text().splitlines()))
    busy: dict[str, float] = {}
    for t0, t1, pid in rows:
        busy[pid] = busy.get(pid, 0.0) + t1 - t0
    calls: list[list[tuple[float, float, str]]] = []  # one call of the hosts: its tasks start before any ends
    for row in rows:  # (perf_counter is the system's monotonic clock: one time base for every process)
        if calls and row[0] < max(t1 for _, t1, _ in calls[-1]):
            calls[-1].append(row)
        else:
            calls.append([row])
    # a call's time is its busier worker's (the tasks a worker ran in it summed: a submitted call and the calls
    # queued behind it overlap, Hosted.submit); a worker asked nothing in a call waited for the whole of it
    per_worker = [[sum(t1 - t0 for t0, t1, p in c if p == pid) for pid in busy] for c in calls]
    slowest = sum(max(w) for w in per_worker)
    waits = sum(len(busy) * max(w) - sum(w) for w in per_worker)
    print(f"where the local back end's time goes ({len(calls)} calls of the hosts): wall {wall:.2f} s; workers busy "
          f"{', '.join(f'{b:.2f}' for b in busy.values())} s; the slower worker per call {slowest:.2f} s, of it "
          f"{waits:.2f} s a worker waited for the other; the command's own {wall - slowest:.2f} s")  # fmt: skip
    import psutil
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None):
        time.sleep(3.0)
        me = psutil.Process()
        procs = [me, *me.children(recursive=True)]

        def cpu() -> float:
            return sum(sum(p.cpu_times()[:2]) for p in procs)

        c0, t0 = cpu(), time.perf_counter()
        time.sleep(10.0)
        share = (cpu() - c0) / (time.perf_counter() - t0)
    print(f"an idle LocalCluster of 2 workers (and this process, idle) takes {100 * share:.1f} % of a core")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--logs", type=int, default=20, help="logs in the campaign (default 20)")
    ap.add_argument("--duration", type=float, default=6.0, help="seconds per log (default 6)")
    ap.add_argument("--repeat", type=int, default=1, help="runs per back end, the fastest kept (default 1)")
    ap.add_argument("--out", help="folder for the logs and results (default: a temporary one)")
    ap.add_argument("--where", action="store_true", help="then where the local back end's time goes (module doc)")
    args = ap.parse_args()
    out = Path(args.out or tempfile.mkdtemp(prefix="bench_campaign_"))
    logs, veh = campaign_logs(out, args.logs, args.duration)
    from dask.distributed import LocalCluster

    from awd_sim.executor import local_cluster

    def up() -> LocalCluster:
        """The shared cluster, its workers set up as the README advises for a real cluster (executor.local_cluster:
        DASK_WORKER_CONFIG, the workers' profiler off) and warmed by a campaign of two logs (a cluster that is up)."""
        c = local_cluster(2)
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
    if args.where:
        where_time_goes(logs, veh, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
