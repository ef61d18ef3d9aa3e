"""The ``awd-sim`` command line.

    awd-sim simulate --vehicle PARAMS --scenario PARAMS --out DIR     in-process run: table CSV + summary
    awd-sim reference [--out DIR] [--in-process]                       the reference scenarios (main job)
    awd-sim sweep --vehicle PARAMS --scenario PARAMS --grid PATH=LO:HI:N,... --out OUT.parquet|OUT.csv
        [--processes N | --scheduler tcp://HOST:8786 | --dask-local N]  full-factorial grid, one row per point
    awd-sim run --vehicle PARAMS --scenario PARAMS --out DIR           through the ROS 2 node graph; bag in
        [--exclude NODE] [--domain-id N] [--overwrite] [--wait-for NODE|TOPIC[:count]]  DIR/<vehicle>__<scenario>
    awd-sim replay BAG [--rate R] [--domain-id N]                      publish a bag with /clock
    awd-sim bag info BAG                                               topics, counts, rates, QoS, time span
    awd-sim bag repair BAG                                             close a bag whose recorder was killed
    awd-sim topic echo|hz TOPIC [--domain-id N]                        watch a running graph
    awd-sim compare MEAS --vehicle PARAMS [--json OUT] [--report DIR]
    awd-sim diagnose MEAS --vehicle PARAMS [--json OUT] [--report DIR] [--apply NEW_PARAMS]
    awd-sim fit MEAS --vehicle PARAMS --params NAME,...
    awd-sim import LOG --channels MAP.yaml [--dbc DBC] --out OUT.csv|BAG_DIR  raw CAN / MDF / CSV -> canonical
    awd-sim export BAG|CSV --mf4 OUT.mf4                               a run as MDF 4
    (every workbench command takes a raw log with --channels MAP.yaml [--dbc DBC])

Exit codes: 0 ok, 1 the run failed (partial results are still written), 2 bad input (including another
run on the same ROS domain), 130 interrupted; ``run``: 143 SIGTERM, 129 SIGHUP (handled like Ctrl-C).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path

# the modules a command needs are imported in the command (numpy, pandas, numba, the models, rclpy), so that
# `awd-sim --help` and `awd-sim <cmd> --help` start at once (bench/bench_startup.py)


def _fmt(summary_: dict) -> str:
    return ", ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}" for k, v in summary_.items())


def cmd_simulate(args: argparse.Namespace) -> int:
    from awd_sim.params import load_scenario, load_vehicle
    from awd_sim.progress import Progress
    from awd_sim.simulation import SimulationError, simulate, summary
    from awd_sim.table import save_csv

    veh, sc = load_vehicle(args.vehicle), load_scenario(args.scenario)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    csv = out / f"{sc.name}.csv"
    bar = Progress(sc.name, args.quiet)
    try:
        res = simulate(veh, sc, progress=bar if bar.enabled else None)
    except SimulationError as e:
        bar.close()
        save_csv(e.partial, csv)
        print(f"error: {e}; the {len(e.partial)} rows computed until then are in {csv}", file=sys.stderr)
        return 1
    finally:
        bar.close()
    save_csv(res.table, csv)
    sm = summary(res.table, sc)
    (out / f"{sc.name}.summary.json").write_text(json.dumps(sm, indent=2))
    print(f"{veh.name} / {sc.name}: {_fmt(sm)}  -> {csv}  ({sc.duration / res.wall_time:.0f}x real time)")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """Full-factorial grid over vehicle, effect and scenario parameters (awd_sim.sweep): one row per point in OUT."""
    from tqdm import tqdm

    from awd_sim.executor import close_executor_of, executor_of
    from awd_sim.params import load_scenario, load_vehicle
    from awd_sim.sweep import GridError, parse_grid, sweep, write_table

    veh, sc = load_vehicle(args.vehicle), load_scenario(args.scenario)
    try:
        axes = parse_grid(args.grid, veh, sc)
        if Path(args.out).suffix not in (".parquet", ".csv"):
            raise GridError(f"{args.out}: expected an output file ending in .parquet or .csv")
    except GridError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    n = 1
    for ax in axes:
        n *= len(ax.values)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)  # before the runs: an unwritable path fails now
    ex = executor_of(args)
    bar = tqdm(total=n, desc="sweep", unit="point", file=sys.stderr, disable=args.quiet or not sys.stderr.isatty())
    try:
        table = sweep(veh, sc, axes, ex, progress=bar.update)
    except GridError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    finally:
        bar.close()
        close_executor_of(args)
    out = write_table(table, args.out)
    failed = int((table["error"] != "").sum())
    print(f"{veh.name} / {sc.name}: {len(table)} points ({failed} failed) -> {out}")
    return 0


def cmd_reference(args: argparse.Namespace) -> int:
    """Run every reference scenario (through the node graph unless --in-process) and write a report."""
    from awd_sim.conventions import data_dir
    from awd_sim.params import load_scenario, load_vehicle
    from awd_sim.progress import Progress
    from awd_sim.reference import REFERENCE_RUNS
    from awd_sim.simulation import simulate, summary
    from awd_sim.table import save_csv

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    pdir = data_dir("params")
    rows = []
    tables: dict[str, object] = {}
    status = 0
    for vfile, sfile in REFERENCE_RUNS:
        veh, sc = load_vehicle(pdir / vfile), load_scenario(pdir / sfile)
        bar = Progress(sc.name, args.quiet)
        if args.in_process:
            try:
                res = simulate(veh, sc, progress=bar if bar.enabled else None)
            finally:
                bar.close()
            table = res.table
            where = save_csv(table, out / f"{sc.name}.csv")
        else:
            from awd_sim.bag.importer import bag_to_table
            from awd_sim.launcher import DomainCollisionError, GraphRunError, run_graph

            try:  # the reference bags are regenerated (overwritten) like the report
                bag = run_graph(
                    pdir / vfile, pdir / sfile, out / sc.name, domain_id=args.domain_id, overwrite=True, progress=bar
                )
            except DomainCollisionError:
                raise  # the others would collide too
            except GraphRunError as e:  # a node died: the launcher names it; keep going with the others
                bar.close()
                print(f"{sc.name}: FAILED: {e}", file=sys.stderr)
                status = 1
                continue
            finally:
                bar.close()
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

    from awd_sim.conventions import conventions
    from awd_sim.reference import SEED_001_SPLIT_SCENARIO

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
    from awd_sim.reference import seed_001_crossval, seed_001_table2_report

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


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP to ``awd-sim run``: handled like Ctrl-C (the nodes are stopped, the bag closed)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _on_terminate(signum: int, frame: object) -> None:
    for s in (signal.SIGTERM, signal.SIGHUP):  # a second signal must not cut the shutdown short
        signal.signal(s, signal.SIG_IGN)
    raise Terminated(signum)


def cmd_run(args: argparse.Namespace) -> int:
    from awd_sim.launcher import bag_path, graph_env, run
    from awd_sim.progress import Progress

    for s in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, _on_terminate)
    bag = bag_path(args.vehicle, args.scenario, args.out)
    domain = int(graph_env(args.domain_id)["ROS_DOMAIN_ID"])  # checked, or a free one

    def started(domain_id: int) -> None:  # every input checked: say where the run goes
        if not args.quiet:
            print(f"awd-sim run: ROS domain {domain_id}, bag {bag}", file=sys.stderr)

    bar = Progress("run", args.quiet)
    try:
        info = run(
            Path(args.vehicle),
            Path(args.scenario),
            bag,
            exclude=tuple(args.exclude or ()),
            domain_id=domain,
            overwrite=args.overwrite,
            wait_for=tuple(args.wait_for or ()),
            step_timeout=args.step_timeout,
            discovery_timeout=args.discovery_timeout,
            progress=bar,
            foxglove_port=args.foxglove,
            foxglove_wait=args.foxglove_wait,
            on_start=started,
        )
    except KeyboardInterrupt as e:
        bar.close()
        what = (
            f"the bag recorded so far is closed and readable: {bag}"
            if (bag / "metadata.yaml").is_file()
            else ("interrupted before the recorder opened a bag")
        )
        if isinstance(e, Terminated):
            name = signal.Signals(e.signum).name
            print(f"awd-sim run: terminated by {name}; the nodes are stopped; {what}", file=sys.stderr)
            return 128 + e.signum
        print(f"awd-sim run: interrupted; {what}", file=sys.stderr)
        return 130
    finally:
        bar.close()
    print(f"bag: {info.bag_dir}  (ROS domain {info.domain_id}, {info.wall_time:.1f} s wall)")
    if args.foxglove is not None:
        print(info.live_view or "live_view: no summary (see its log in the run's .logs directory)")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    import time
    import warnings

    from awd_sim.bag import TruncatedBagWarning, read_metadata
    from awd_sim.launcher import replay_bag
    from awd_sim.progress import Progress

    info = read_metadata(args.bag)  # a missing or broken bag fails here, before any ROS start-up
    view = _replay_view(args, info.topics)
    bar = Progress("replay", args.quiet)
    t0 = time.monotonic()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            n = replay_bag(Path(args.bag), rate=args.rate, domain_id=args.domain_id, progress=bar, view=view)
    except KeyboardInterrupt:
        bar.close()
        print("awd-sim replay: interrupted", file=sys.stderr)
        return 130
    finally:
        bar.close()
        if view is not None:
            print(view.close().line(view.url).removeprefix("awd_sim "))
    partial = [w for w in caught if issubclass(w.category, TruncatedBagWarning)]
    total = sum(info.message_counts.values())
    wall = time.monotonic() - t0
    print(f"replayed {n} of {total} messages on {len(info.topics)} topics of {info.path} in {wall:.1f} s wall "
          f"(rate {args.rate:g})")  # fmt: skip
    for w in partial:
        print(f"error: bag read only in part: {w.message}", file=sys.stderr)
    return 2 if partial else 0


def _replay_view(args: argparse.Namespace, topics: list[str]):
    """The Foxglove server of ``replay --foxglove`` (None without it), after its client if ``--foxglove-wait``."""
    if args.foxglove is None:
        return None
    from awd_sim.conventions import conventions
    from awd_sim.nodes.live_view import FoxgloveView, LiveViewError

    view = FoxgloveView([t for t in topics if t in conventions().topics], port=args.foxglove)
    print(f"awd-sim replay: Foxglove WebSocket at {view.url}", file=sys.stderr)
    if args.foxglove_wait and not view.wait_client(30.0):
        view.close(0.0)
        raise LiveViewError(f"no Foxglove client subscribed at {view.url} within 30 s")
    return view


def cmd_bag_info(args: argparse.Namespace) -> int:
    from awd_sim.bag.info import bag_info, format_bag_info

    print(format_bag_info(bag_info(args.bag)))
    return 0


def cmd_bag_repair(args: argparse.Namespace) -> int:
    from awd_sim.bag.repair import close_bag

    done = close_bag(args.bag)
    if not done.repaired:
        print(f"{done.path}: complete already (MCAP with footer); nothing done")
        return 0
    topics = ", ".join(f"{t} {n}" for t, n in sorted(done.per_topic.items())) or "none"
    print(
        f"{done.path}: closed: {done.messages} messages of the complete chunks kept (per topic: {topics}); "
        f"{done.dropped_bytes} bytes of an incomplete chunk dropped; footer, summary and metadata.yaml written"
    )
    return 0


def cmd_topic(args: argparse.Namespace) -> int:
    from awd_sim.nodes import tools

    domain = None if args.domain_id is None else _check_domain(args.domain_id)
    try:
        if args.topic_cmd == "echo":
            n = tools.echo(args.topic, count=args.count, domain_id=domain, timeout=args.timeout)
        else:
            n = tools.hz(args.topic, window=args.window, duration=args.duration, domain_id=domain)
    except KeyboardInterrupt:
        return 130
    return 0 if n > 0 or (args.topic_cmd == "echo" and args.count is None) else 1


def _check_domain(value: object) -> int:
    from awd_sim.launcher import check_domain_id

    return check_domain_id(value, "--domain-id")


def _domain_arg(text: str) -> int:
    from awd_sim.launcher import RunInputError

    try:
        return _check_domain(text)
    except RunInputError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not v > 0 or v != v or v == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r}: expected a finite number > 0")
    return v


def _port(text: str) -> int:
    if not text.isdigit() or not 0 <= int(text) <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a TCP port 0..65535")
    return int(text)


def _foxglove_args(p: argparse.ArgumentParser, whose: str) -> None:
    from awd_sim.nodes.live_view import DEFAULT_PORT

    p.add_argument(
        "--foxglove",
        nargs="?",
        type=_port,
        const=DEFAULT_PORT,
        default=None,
        metavar="PORT",
        help=f"serve {whose} topics live over the Foxglove WebSocket protocol on ws://127.0.0.1:PORT (default "
        f"{DEFAULT_PORT}); layout: launch/foxglove_layout.json; messages the viewer cannot take are dropped in the "
        "view only and counted",
    )
    p.add_argument(
        "--foxglove-wait",
        action="store_true",
        help="with --foxglove: start only once a Foxglove client has subscribed (within --discovery-timeout for "
        "run, 30 s for replay)",
    )


def _count(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer >= 1")
    return int(text)


EXIT_CODES = """exit codes:
  0    ok
  1    the run failed (a node crashed, hung or timed out; partial results, e.g. the bag so far, are written)
  2    bad input: unreadable or invalid params file, missing or damaged bag, existing bag without --overwrite,
       unknown --exclude node, bad --rate / --domain-id, another run on the same ROS domain
  130  interrupted (Ctrl-C); a bag being recorded is closed and stays readable
  143  (run) terminated by SIGTERM, 129 by SIGHUP: handled like Ctrl-C (nodes stopped, bag closed, a message);
       the nodes also end when the launcher is killed (SIGKILL): parent-death signal + a watchdog on its pid"""

DOMAIN_HELP = (
    "ROS_DOMAIN_ID 0..232 (232 is the largest Fast DDS can map to UDP ports on Linux); default: $ROS_DOMAIN_ID, "
    "else the first domain with no DDS participant on this host (probed)"
)


def _parser() -> tuple[argparse.ArgumentParser, argparse._SubParsersAction]:
    from awd_sim.executor import add_executor_options

    fmt = argparse.RawDescriptionHelpFormatter
    ap = argparse.ArgumentParser(
        prog="awd-sim",
        description="AWD vehicle simulation and validation workbench",
        epilog=EXIT_CODES,
        formatter_class=fmt,
    )
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser(
        "simulate",
        help="in-process run of one scenario",
        epilog=EXIT_CODES,
        formatter_class=fmt,
        description="Run one scenario in-process (no ROS): DIR/<scenario>.csv and .summary.json.",
    )
    p.add_argument("--vehicle", required=True, metavar="PARAMS", help="vehicle params file (ROS 2 params YAML)")
    p.add_argument("--scenario", required=True, metavar="PARAMS", help="scenario params file (ROS 2 params YAML)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (created if needed)")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=cmd_simulate)
    p = sub.add_parser(
        "sweep",
        help="full-factorial grid over vehicle, effect and scenario parameters, one row of figures per point",
        epilog=EXIT_CODES,
        formatter_class=fmt,
        description="Simulate every combination of the grid (in-process, on the chosen back end) and write one row "
        "per point: the parameter values, the scenario's summary figures, and 'error' (empty if the run succeeded).",
    )
    p.add_argument("--vehicle", required=True, metavar="PARAMS", help="vehicle params file (ROS 2 params YAML)")
    p.add_argument("--scenario", required=True, metavar="PARAMS", help="scenario params file (ROS 2 params YAML)")
    p.add_argument(
        "--grid", required=True, metavar="SPEC",
        help="PATH=LOW:HIGH:N[,PATH=...]: N values from LOW to HIGH per dotted parameter path (vehicle, "
        "effects.<effect>.<param> or scenario.<field>), e.g. 'scenario.torque_split_front=0.3:0.7:5,"
        "tire.peak_friction=0.4:1.0:4,scenario.target_speed=10:25:4' (PATH=VALUE: one value)",
    )  # fmt: skip
    p.add_argument("--out", required=True, metavar="OUT.parquet|OUT.csv", help="table to write (Parquet or CSV)")
    add_executor_options(p, processes_default=None, what="the points")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)
    p = sub.add_parser(
        "reference",
        help="run the reference scenarios and write a report",
        epilog=EXIT_CODES,
        formatter_class=fmt,
        description="Run every reference scenario through the node graph (bags at "
        "OUT/<scenario>/<vehicle>__<scenario>/, regenerated on every call) and write OUT/report.md.",
    )
    p.add_argument("--out", default="out/reference", metavar="DIR", help="output directory (default out/reference)")
    p.add_argument("--in-process", action="store_true", help="skip the ROS 2 node graph (CSV only, no bags)")
    p.add_argument("--domain-id", type=_domain_arg, default=None, metavar="N", help=DOMAIN_HELP)
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=cmd_reference)
    p = sub.add_parser(
        "run",
        help="run one scenario through the ROS 2 node graph, recording a bag",
        epilog=EXIT_CODES,
        formatter_class=fmt,
        description="Start the node graph as processes and record OUT/<vehicle>__<scenario>/ (rosbag2 MCAP); "
        "node logs in OUT/<vehicle>__<scenario>.logs/<run id>/; a second run on the same folder exits 2.",
    )
    p.add_argument("--vehicle", required=True, metavar="PARAMS", help="vehicle params file (ROS 2 params YAML)")
    p.add_argument("--scenario", required=True, metavar="PARAMS", help="scenario params file (ROS 2 params YAML)")
    p.add_argument("--out", required=True, metavar="DIR", help="directory for the bag (created if needed)")
    p.add_argument(
        "--exclude",
        action="append",
        metavar="NODE",
        help="leave this node out, your own node replaces it (repeatable; recorder not allowed)",
    )
    p.add_argument("--domain-id", type=_domain_arg, default=None, metavar="N", help=DOMAIN_HELP)
    p.add_argument("--overwrite", action="store_true", help="replace an existing bag of the same vehicle and scenario")
    p.add_argument(
        "--wait-for",
        action="append",
        metavar="NODE|TOPIC[:count]",
        help="start barrier (repeatable): step 0 waits until NODE is in the graph, or TOPIC has count "
        "(default 1) subscriptions from outside the run; within --discovery-timeout",
    )
    p.add_argument(
        "--step-timeout",
        type=_positive,
        default=10.0,
        metavar="S",
        help="longest wait for one input of one step [s wall] (default 10)",
    )
    p.add_argument(
        "--discovery-timeout",
        type=_positive,
        default=30.0,
        metavar="S",
        help="longest wait for DDS discovery and the --wait-for barrier before step 0 [s wall] (default 30)",
    )
    _foxglove_args(p, "the run's")
    p.add_argument("--quiet", action="store_true", help="no progress display and no start-up line")
    p.set_defaults(func=cmd_run)
    p = sub.add_parser(
        "replay",
        help="publish a bag's topics with /clock at the recorded timing",
        epilog=EXIT_CODES,
        formatter_class=fmt,
        description="Publish every convention topic of BAG (and /clock) at its "
        "recorded timing; prints a summary at the end.",
    )
    p.add_argument("bag", metavar="BAG", help="bag directory (metadata.yaml + MCAP)")
    p.add_argument("--rate", type=_positive, default=1.0, help="speed factor > 0 (2 = twice as fast; default 1)")
    p.add_argument(
        "--domain-id",
        type=_domain_arg,
        default=None,
        help="ROS_DOMAIN_ID 0..232 to publish on (default: $ROS_DOMAIN_ID, else 0)",
    )
    _foxglove_args(p, "the bag's")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=cmd_replay)
    p = sub.add_parser(
        "bag", help="inspect or repair a bag (like ros2 bag info)", epilog=EXIT_CODES, formatter_class=fmt
    )
    bsub = p.add_subparsers(dest="bag_cmd", required=True)
    q = bsub.add_parser("info", help="topics, types, counts, rates, QoS, time span and storage of a bag")
    q.add_argument("bag", metavar="BAG", help="bag directory (metadata.yaml + MCAP)")
    q.set_defaults(func=cmd_bag_info)
    q = bsub.add_parser(
        "repair",
        help="close a bag whose recorder was killed: keep every complete chunk, write footer, summary and "
        "metadata.yaml (counts and QoS as in the MCAP) so that rosbag2 and rosbags open it",
    )
    q.add_argument("bag", metavar="BAG", help="bag directory (metadata.yaml + MCAP)")
    q.set_defaults(func=cmd_bag_repair)
    p = sub.add_parser(
        "topic",
        help="echo or measure a topic of a running graph (like ros2 topic)",
        epilog=EXIT_CODES,
        formatter_class=fmt,
    )
    tsub = p.add_subparsers(dest="topic_cmd", required=True)
    for name, helptext in (("echo", "print the signals of each message"), ("hz", "print the receive rate")):
        q = tsub.add_parser(name, help=helptext)
        q.add_argument(
            "topic", metavar="TOPIC", help="a convention topic (msg_conventions/signals.yaml), e.g. /vehicle/twist"
        )
        q.add_argument(
            "--domain-id",
            type=_domain_arg,
            default=None,
            help="ROS_DOMAIN_ID 0..232 of the graph (default: $ROS_DOMAIN_ID, else 0)",
        )
        if name == "echo":
            q.add_argument("--count", type=_count, default=None, metavar="N", help="exit after N messages")
            q.add_argument("--timeout", type=_positive, default=None, metavar="S", help="give up after S [s wall]")
        else:
            q.add_argument("--window", type=_count, default=1000, metavar="N", help="messages in the rate window")
            q.add_argument("--duration", type=_positive, default=None, metavar="S", help="exit after S [s wall]")
        q.set_defaults(func=cmd_topic)
    return ap, sub


def _domain_error(e: BaseException) -> bool:
    """An error of awd_sim's own (params, table, bag, graph input) or of the files given: exit 2."""
    return isinstance(e, OSError | UnicodeDecodeError) or type(e).__module__.split(".")[0] == "awd_sim"


def _exit_code(e: Exception) -> int | None:
    """The exit code of a command's error ``e`` (message on stderr), None for a bug (re-raised with its traceback)."""
    from awd_sim.launcher import GraphRunError
    from awd_sim.params import ParamsError

    if isinstance(e, GraphRunError):
        print(f"error: {e}", file=sys.stderr)
        return e.exit_code
    if isinstance(e, ParamsError) or _domain_error(e):
        print(f"error: {e}", file=sys.stderr)
        return 2
    return None


def main(argv: list[str] | None = None) -> int:
    try:  # the parser imports little, but Ctrl-C at start-up must be one line too
        from awd_sim.workbench.commands import add_commands

        ap, sub = _parser()
        add_commands(sub)
    except KeyboardInterrupt:
        print("\nawd-sim: interrupted", file=sys.stderr)
        return 130
    args = ap.parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("\nawd-sim: interrupted", file=sys.stderr)
        return 130
    except Exception as e:
        code = _exit_code(e)
        if code is None:
            raise
        return code


if __name__ == "__main__":
    raise SystemExit(main())
