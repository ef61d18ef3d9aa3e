"""The ``awd-sim`` command line.

    awd-sim simulate --vehicle PARAMS --scenario PARAMS --out DIR     in-process run: table CSV + summary
    awd-sim reference [--out DIR] [--in-process]                       the reference scenarios (main job)
    awd-sim run --vehicle PARAMS --scenario PARAMS --out BAG_DIR       through the ROS 2 node graph
    awd-sim replay BAG [--rate R]                                      publish a bag with /clock
    awd-sim compare MEAS --vehicle PARAMS [--json OUT] [--report DIR]
    awd-sim diagnose MEAS --vehicle PARAMS [--json OUT] [--report DIR] [--apply NEW_PARAMS]
    awd-sim fit MEAS --vehicle PARAMS --params NAME,...

Exit codes: 0 ok, 1 the run failed (partial results are still written), 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from awd_sim.conventions import conventions, data_dir
from awd_sim.params import ParamsError, load_scenario, load_vehicle
from awd_sim.reference import REFERENCE_RUNS, SEED_001_SPLIT_SCENARIO, seed_001_crossval, seed_001_table2_report
from awd_sim.simulation import SimulationError, simulate, summary
from awd_sim.table import save_csv


def _progress(frac: float) -> None:
    print(f"\r  {100 * frac:5.1f} %", end="", file=sys.stderr, flush=True)


def _fmt(summary_: dict) -> str:
    return ", ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}" for k, v in summary_.items())


def cmd_simulate(args: argparse.Namespace) -> int:
    veh, sc = load_vehicle(args.vehicle), load_scenario(args.scenario)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    csv = out / f"{sc.name}.csv"
    try:
        res = simulate(veh, sc, progress=None if args.quiet else _progress)
    except SimulationError as e:
        save_csv(e.partial, csv)
        print(f"\nerror: {e}; the {len(e.partial)} rows computed until then are in {csv}", file=sys.stderr)
        return 1
    if not args.quiet:
        print("", file=sys.stderr)
    save_csv(res.table, csv)
    sm = summary(res.table, sc)
    (out / f"{sc.name}.summary.json").write_text(json.dumps(sm, indent=2))
    print(f"{veh.name} / {sc.name}: {_fmt(sm)}  -> {csv}  ({sc.duration / res.wall_time:.0f}x real time)")
    return 0


def cmd_reference(args: argparse.Namespace) -> int:
    """Run every reference scenario (through the node graph unless --in-process) and write a report."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    pdir = data_dir("params")
    rows = []
    tables: dict[str, object] = {}
    status = 0
    for vfile, sfile in REFERENCE_RUNS:
        veh, sc = load_vehicle(pdir / vfile), load_scenario(pdir / sfile)
        if args.in_process:
            res = simulate(veh, sc)
            table = res.table
            where = save_csv(table, out / f"{sc.name}.csv")
        else:
            from awd_sim.bag.importer import bag_to_table
            from awd_sim.launcher import run_graph

            try:
                bag = run_graph(pdir / vfile, pdir / sfile, out / sc.name)
            except Exception as e:  # a node died: the launcher names it; keep going with the others
                print(f"{sc.name}: FAILED: {e}", file=sys.stderr)
                status = 1
                continue
            table = bag_to_table(bag)
            save_csv(table, out / f"{sc.name}.csv")
            where = bag
        sm = summary(table, sc)
        tables[sc.name] = table
        rows.append({"vehicle": veh.name, "scenario": sc.name, "output": str(where), **sm})
        print(f"{veh.name:8s} {sc.name:22s} {_fmt(sm)}")
    (out / "report.json").write_text(json.dumps(rows, indent=2))
    figures = _plot_reference(tables, out)
    _write_reference_report(rows, out / "report.md", figures)
    print(f"report: {out / 'report.md'}")
    return status


def _plot_reference(tables: dict, out: Path) -> list[str]:
    """One PNG per group of reference runs (acceleration, slalom, VF8 splits); returns the file names."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = {
        "acceleration.png": (("ice_acceleration_2wd", "ice_acceleration_4wd"), ("vx", "ax", "drive_torque_rear")),
        "slalom.png": (("ice_slalom_2wd", "ice_slalom_4wd"), ("ay", "yaw_rate", "drive_torque_rear")),
        "vf8_splits.png": (tuple(SEED_001_SPLIT_SCENARIO.values()), ("vx", "ax", "x")),
    }
    written = []
    for fname, (names, signals) in groups.items():
        present = [n for n in names if n in tables]
        if not present:
            continue
        fig, axes = plt.subplots(len(signals), 1, figsize=(8, 2.4 * len(signals)), sharex=True)
        for ax_, sig in zip(axes, signals, strict=True):
            for n in present:
                ax_.plot(tables[n]["t"], tables[n][sig], label=n)
            ax_.set_ylabel(f"{sig} [{conventions().signals[sig].unit}]")
            ax_.grid(True, alpha=0.3)
        axes[0].legend(fontsize=8)
        axes[-1].set_xlabel("t [s]")
        fig.tight_layout()
        fig.savefig(out / fname, dpi=110)
        plt.close(fig)
        written.append(fname)
    return written


def _write_reference_report(rows: list[dict], path: Path, figures: list[str] = ()) -> None:
    lines = ["# awd_sim reference scenarios", "", "| vehicle | scenario | figures | output |", "|---|---|---|---|"]
    for r in rows:
        figs = {k: v for k, v in r.items() if k not in ("vehicle", "scenario", "output")}
        lines.append(f"| {r['vehicle']} | {r['scenario']} | {_fmt(figs)} | {r['output']} |")
    lines += ["", *seed_001_table2_report(rows)]
    cv = seed_001_crossval()
    if cv is not None:  # the committed Table 2 cross-validation, beside report.json
        path.with_name("table2_crossval.json").write_text(json.dumps(cv, indent=1) + "\n")
    lines += ["", *(f"![{f}]({f})" for f in figures)]
    path.write_text("\n".join(lines) + "\n")


def cmd_run(args: argparse.Namespace) -> int:
    from awd_sim.launcher import run_graph

    bag = run_graph(
        Path(args.vehicle),
        Path(args.scenario),
        Path(args.out),
        exclude=tuple(args.exclude or ()),
        domain_id=args.domain_id,
    )
    print(f"bag: {bag}")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    from awd_sim.launcher import replay_bag

    replay_bag(Path(args.bag), rate=args.rate)
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="awd-sim", description="AWD vehicle simulation and validation workbench")
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("simulate", help="in-process run of one scenario")
    p.add_argument("--vehicle", required=True)
    p.add_argument("--scenario", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_simulate)
    p = sub.add_parser("reference", help="run the reference scenarios and write a report")
    p.add_argument("--out", default="out/reference")
    p.add_argument("--in-process", action="store_true", help="skip the ROS 2 node graph")
    p.set_defaults(func=cmd_reference)
    p = sub.add_parser("run", help="run one scenario through the ROS 2 node graph, recording a bag")
    p.add_argument("--vehicle", required=True)
    p.add_argument("--scenario", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--exclude", action="append", help="leave this node out (your own node replaces it)")
    p.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else own)")
    p.set_defaults(func=cmd_run)
    p = sub.add_parser("replay", help="publish a bag's topics with /clock at the recorded timing")
    p.add_argument("bag")
    p.add_argument("--rate", type=float, default=1.0)
    p.set_defaults(func=cmd_replay)
    from awd_sim.workbench import cli as wb_cli

    wb_cli.add_commands(sub)
    args = ap.parse_args(argv)
    try:
        return args.func(args)
    except ParamsError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
