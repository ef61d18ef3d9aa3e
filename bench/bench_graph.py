"""Graph-mode speed and co-simulation coupling error for the ICE AWD slalom.

1. Runs params/ice_suv.yaml + params/scenarios/ice_slalom_4wd.yaml through the ROS 2 node graph
   (awd_sim.launcher.run: one process per node, lockstep over DDS) at the scenario's cosim_step and
   prints the real-time factor (stepping loop, and whole run incl. start-up/discovery/shutdown), the
   per-step latency, hops and messages per step, and checks that no step was lost (every keep_all
   topic has one message per step, the table equals in-process simulate() bit for bit except yaw,
   which travels as a quaternion).
2. Coupling error of the default cosim_step against a 1 ms co-simulation step (in-process runs):
   NRMSE (awd_sim.workbench.residual.metrics.nrmse) of vx, ax, ay, yaw_rate, (a) at the coarse run's own sample
   instants t_k against the 1 ms run sampled at the same t_k (the meaningful figure for sampled outputs),
   (b) on the 1 ms grid with the coarse run linearly interpolated (adds the interpolation error).

Target: graph RTF >= 5 at the default step with no step lost.
Run: .venv/bin/python bench/bench_graph.py [--domain-id N]
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from awd_sim.bag import bag_to_table, read_metadata  # noqa: E402
from awd_sim.conventions import TABLE_COLUMNS, conventions  # noqa: E402
from awd_sim.launcher import pick_domain_id, run  # noqa: E402
from awd_sim.nodes import graph  # noqa: E402
from awd_sim.params import load_scenario, load_vehicle  # noqa: E402
from awd_sim.simulation import simulate  # noqa: E402
from awd_sim.workbench.residual.metrics import nrmse  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
VEHICLE = ROOT / "params" / "ice_suv.yaml"
SCENARIO = ROOT / "params" / "scenarios" / "ice_slalom_4wd.yaml"
COMPARED = ("vx", "ax", "ay", "yaw_rate")
_STATS = re.compile(r"awd_sim (\w+): stats (.*)")
_RECORDER = re.compile(r"awd_sim recorder: wrote (\d+) messages .*cpu_s=([0-9.eE+-]+)")


def node_stats(log_dir: Path) -> dict[str, dict[str, float]]:
    out = {}
    for log in sorted(log_dir.glob("*.log")):
        for line in log.read_text().splitlines():
            if m := _STATS.match(line):
                out[m.group(1)] = {k: float(v) for k, v in (kv.split("=") for kv in m.group(2).split())}
            elif m := _RECORDER.match(line):
                out["recorder"] = {"messages": float(m.group(1)), "cpu_s": float(m.group(2))}
    return out


def graph_part(domain_id: int) -> bool:
    veh, sc = load_vehicle(VEHICLE), load_scenario(SCENARIO)
    ref = simulate(veh, sc)
    with tempfile.TemporaryDirectory() as tmp:
        info = run(VEHICLE, SCENARIO, Path(tmp) / "bag", domain_id=domain_id)
        stats = node_stats(info.log_dir)
        table = bag_to_table(info.bag_dir)
        counts = read_metadata(info.bag_dir).message_counts
    conv = conventions()
    n = len(ref.table)
    keep_all = [t for t, tp in conv.topics.items() if conv.qos[tp.qos]["history"] == "keep_all"]
    lost = {t: n - counts.get(t, 0) for t in keep_all if counts.get(t, 0) != n}
    exact = [c for c in TABLE_COLUMNS if c not in ("t", "yaw") and np.array_equal(table[c], ref.table[c])]
    ch = stats["chassis"]
    loop_rtf = sc.duration / ch["loop_s"]
    deliveries = sum(len(graph.expected_subscribers(t)) for t in conv.topics)
    print(f"graph: {veh.name} / {sc.name}, {sc.duration:g} s at cosim_step {sc.cosim_step * 1e3:g} ms = {n} steps")
    print(f"  real-time factor, stepping loop (chassis, after discovery): {loop_rtf:.2f}x  (target >= 5x)")
    print(f"  real-time factor, whole run incl. start-up + discovery + shutdown: {sc.duration / info.wall_time:.2f}x")
    inproc = ref.wall_time / n * 1e3
    print(f"  per-step latency: {ch['loop_s'] / n * 1e3:.3f} ms wall (in-process simulate: {inproc:.3f} ms)")
    print(
        f"  per step: 3 hops on the critical path (chassis -> driver -> powertrain -> chassis), "
        f"{len(conv.topics)} messages published, {deliveries} deliveries (recorder included)"
    )
    print("  where the time goes (per step, wall ms: waiting for inputs | busy; CPU ms incl. DDS threads):")
    for name in graph.SIM_NODES:
        s = stats[name]
        busy = s["loop_s"] - s["wait_s"]
        wait, cpu = s["wait_s"] / n * 1e3, s["cpu_s"] / n * 1e3
        print(f"    {name:15s} wait {wait:6.3f} | busy {busy / n * 1e3:6.3f} | cpu {cpu:6.3f}")
    if "recorder" in stats:
        print(f"    {'recorder':15s} cpu {stats['recorder']['cpu_s'] / n * 1e3:6.3f} (whole run, niceness +5)")
    print(f"  discovery wait (max over nodes): {max(s.get('discovery_s', 0.0) for s in stats.values()):.2f} s")
    print(f"  steps lost: {sum(lost.values())} {lost if lost else ''}")
    print(f"  signals bitwise equal to in-process: {len(exact)} of {len(TABLE_COLUMNS) - 2} (t, yaw checked in tests)")
    return not lost and loop_rtf >= 5.0


def coupling_part() -> None:
    veh, sc = load_vehicle(VEHICLE), load_scenario(SCENARIO)
    fine_step = 0.001
    fine = simulate(veh, dataclasses.replace(sc, cosim_step=fine_step, internal_step=fine_step)).table
    cases = {
        f"default (cosim {sc.cosim_step * 1e3:g} ms, internal {sc.internal_step * 1e3:g} ms)": sc,
        f"cosim {sc.cosim_step * 1e3:g} ms, internal 1 ms (coupling only)": dataclasses.replace(
            sc, internal_step=fine_step
        ),
    }
    tables = {label: simulate(veh, case).table for label, case in cases.items()}
    print("coupling error vs cosim 1 ms / internal 1 ms (in-process), NRMSE [-]:")
    print("  (a) at the coarse run's own sample instants t_k (the 1 ms run sampled at the same t_k):")
    for label, t in tables.items():
        idx = np.rint(t["t"].to_numpy() / fine_step).astype(int)
        ft = fine["t"].to_numpy()[idx]
        assert np.all(np.abs(ft - t["t"].to_numpy()) < 1e-9), "coarse instants are not on the 1 ms grid"
        row = [f"{n} {nrmse(fine[n].to_numpy()[idx], t[n].to_numpy()):.2e}" for n in COMPARED]
        print(f"    {label}: " + ", ".join(row))
    print("  (b) on the 1 ms grid, coarse run linearly interpolated (includes the sample-and-hold/interp error):")
    for label, t in tables.items():
        row = [f"{n} {nrmse(fine[n].to_numpy(), np.interp(fine['t'], t['t'], t[n])):.2e}" for n in COMPARED]
        print(f"    {label}: " + ", ".join(row))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--domain-id", type=int, default=None)
    args = ap.parse_args()
    ok = graph_part(args.domain_id if args.domain_id is not None else pick_domain_id(23))
    coupling_part()
    print("PASS" if ok else "below target (see figures above)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
