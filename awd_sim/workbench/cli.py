"""Workbench commands of the ``awd-sim`` CLI (added by :func:`add_commands`; no ROS imports).

    awd-sim compare MEAS --vehicle PARAMS [--json OUT] [--report DIR] [--thresholds FILE] [--time-offset auto|none|S]
    awd-sim diagnose MEAS --vehicle PARAMS [--json OUT] [--report DIR] [--apply NEW_PARAMS [--rank N]] [--effects A,..]
    awd-sim fit MEAS --vehicle PARAMS --params PATH,... [--json OUT] [--apply NEW_PARAMS] [--max-nfev N]

``MEAS`` is a canonical CSV log (awd_sim.table), a rosbag2 bag directory (awd_sim.bag.bag_to_table), or with
``--channels MAP.yaml [--dbc DBC]`` a raw CAN log, an MDF 3/4 file or a CSV of other channel names
(awd_sim.workbench.formats; an MDF file written by ``awd-sim export --mf4`` needs no map). The log is
checked and resampled (awd_sim.workbench.residual.measurement), the model is driven open loop with the measured inputs
(awd_sim.workbench.replay.openloop) and compared with the measured outputs (awd_sim.workbench.residual.compare).

Exit codes (also in each command's ``--help``): see :data:`EXIT_CODES`.

``diagnose`` and ``fit`` run their simulations serially by default (``--processes 1``): a variant that diverges in
a worker process raises SimulationError, which does not unpickle, and would hang the process pool.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from awd_sim.executor import executor_of
from awd_sim.params import Vehicle, load_vehicle
from awd_sim.progress import Progress
from awd_sim.simulation import SimulationError
from awd_sim.workbench.cli_format import (
    _diagnosis_sections,
    _html,
    format_diagnosis,
    format_result,
)
from awd_sim.workbench.cli_io import (
    InputError,
    _err,
    _guarded,
    _parse_offset,
    _warn,
    _write_json,
    expand_logs,
    load_any_measurement,
    load_checked,
)
from awd_sim.workbench.commands import DIAGNOSE_DIVERGED, EXIT_CODES, _epilog, add_commands  # noqa: F401 (re-exported)
from awd_sim.workbench.replay.hierarchy import compare_subsystems, format_subsystems, subsystem_section
from awd_sim.workbench.residual.compare import CompareResult, clean_json, compare
from awd_sim.workbench.residual.measurement import (
    Measurement,
    MeasurementError,
)
from awd_sim.workbench.residual.sensors import sensors_for_log
from awd_sim.workbench.residual.thresholds import ThresholdsError

__all__ = ["add_commands", "compare_log", "LogComparison"]


def _open_loop(
    meas: Measurement, vehicle: Vehicle, longitudinal: str = "auto", initial_speed: str = "logged"
) -> pd.DataFrame:
    try:
        from awd_sim.workbench.replay.openloop import simulate_open_loop
    except ImportError as e:  # pragma: no cover - only while the module is missing
        raise InputError(f"open-loop simulation not available (awd_sim.workbench.replay.openloop: {e})") from e
    try:
        return simulate_open_loop(meas, vehicle, longitudinal=longitudinal, initial_speed=initial_speed)
    except KeyError as e:  # a missing input signal; the message names it
        raise MeasurementError(f"{meas.source}: {e.args[0]}") from e


@dataclass
class LogComparison:
    """A measured log, the vehicle, its open-loop simulation and the comparison; wall times [s] per stage."""

    measurement: Measurement
    vehicle: Vehicle
    simulated: pd.DataFrame
    result: CompareResult
    timings: dict[str, float] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    #: awd_sim.workbench.replay.hierarchy.SubsystemResult, hierarchy order
    subsystems: list = field(default_factory=list)


def compare_log(
    meas_path: str | Path,
    vehicle: str | Path | Vehicle,
    thresholds: str | Path | None = None,
    *,
    time_offset: float | str | None = "auto",
    longitudinal: str = "auto",
    initial_speed: str = "logged",
    progress: Callable[[str], None] | None = None,
    channels: str | Path | None = None,
    dbc: Sequence[str | Path] | None = (),
    conditions: str | Path | None = None,
    sensors: str | Path | None = None,
) -> LogComparison:
    """Load ``meas_path`` (through the channel map ``channels`` and ``dbc`` files for a raw log; corrected by the
    sensors file ``sensors`` or the campaign's, :func:`awd_sim.workbench.residual.sensors.sensors_for_log`), run
    ``vehicle`` open loop with its inputs, compare (the ``compare`` command's work); ``progress(stage)`` is told each
    stage."""
    step = progress or (lambda stage: None)
    step("loading the log")
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    from awd_sim.workbench.replay.conditions import apply_conditions, conditions_for_log

    veh = vehicle if isinstance(vehicle, Vehicle) else load_vehicle(vehicle)
    cond = conditions_for_log(meas_path, conditions)
    veh = apply_conditions(veh, cond)
    sens = sensors_for_log(meas_path, sensors)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        meas = load_any_measurement(meas_path, channels, dbc, veh, sens)
    msgs = [str(w.message) for w in caught]
    t1 = time.perf_counter()
    timings["load"] = t1 - t0
    step("simulating the model open loop")
    sim = _open_loop(meas, veh, longitudinal, initial_speed)
    first = [cond.describe()] if cond is not None and cond.describe() else []
    first += [sens.describe(tuple(meas.table.columns))] if sens is not None else []
    if first:
        sim.attrs["replay_notes"] = [*first, *sim.attrs.get("replay_notes", [])]
    msgs += sim.attrs.get("replay_notes", [])
    t2 = time.perf_counter()
    timings["simulate"] = t2 - t1
    step("comparing")
    try:
        res = compare(meas, sim, thresholds, time_offset=time_offset, label=Path(meas_path).name)
    except ThresholdsError:
        raise
    except ValueError as e:  # no overlap / no common output signal: a property of the log
        raise MeasurementError(f"{meas.source}: {e}") from e
    timings["compare"] = time.perf_counter() - t2
    step("replaying each subsystem on its measured boundary")
    t3 = time.perf_counter()
    parts = compare_subsystems(
        meas, veh, thresholds, time_offset=time_offset if isinstance(time_offset, float | int) else None,
        vehicle_run=sim,
    )  # fmt: skip
    timings["subsystems"] = time.perf_counter() - t3
    return LogComparison(meas, veh, sim, res, timings, msgs, parts)


def _measurement_section(lc: LogComparison):
    from awd_sim.workbench.reporting.report import ReportSection

    m = lc.measurement
    info = pd.DataFrame(
        {
            "signal": list(m.valid_fraction),
            "valid fraction": list(m.valid_fraction.values()),
            "implausible": [m.implausible.get(c, "") for c in m.valid_fraction],
        }
    )
    notes = "".join(f"<li>{_html(w)}</li>" for w in lc.warnings)
    html = f"<p>Log: {_html(m.source)}, resampled to {m.dt:g} s; vehicle: {_html(lc.vehicle.source)}.</p>"
    if notes:
        html += f"<p>Warnings while loading:</p><ul>{notes}</ul>"
    return ReportSection("Measurement", html=html, tables=[("Signals of the log", info)])


def _comparison_json(lc: LogComparison) -> str:
    """The comparison as JSON: the per-part table (``subsystems``) and the whole-vehicle result's keys."""
    doc = {"subsystems": [r.to_dict() for r in lc.subsystems], **lc.result.to_dict()}
    return json.dumps(clean_json(doc), indent=2, allow_nan=False) + "\n"


def _write_outputs(lc: LogComparison, json_out: str | None, report_dir: str | None, extra: list | None = None) -> None:
    if json_out:
        out = Path(json_out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(_comparison_json(lc))
        print(f"json: {out}")
    if report_dir:
        from awd_sim.workbench.reporting.report import write_report

        t = time.perf_counter()
        first = [subsystem_section(lc.subsystems, lc.measurement)] if lc.subsystems else []
        index = write_report(lc.result, report_dir, [_measurement_section(lc), *(extra or [])], first_sections=first)
        (Path(report_dir) / "result.json").write_text(_comparison_json(lc))  # the same document as --json
        lc.timings["report"] = time.perf_counter() - t
        print(f"report: {index}")


def _timing_line(lc: LogComparison) -> str:
    parts = ", ".join(f"{k} {v:.2f} s" for k, v in lc.timings.items())
    span = float(lc.measurement.table["t"].iloc[-1] - lc.measurement.table["t"].iloc[0])
    return f"wall time for a {span:.1f} s log: {parts}"


@_guarded
def cmd_compare(args: argparse.Namespace) -> int:
    bar = Progress("compare", args.quiet)
    try:
        lc = compare_log(
            args.meas, args.vehicle, args.thresholds, time_offset=_parse_offset(args.time_offset),
            longitudinal="follow_speed" if args.follow_speed else "auto", progress=bar,
            initial_speed="fit" if args.fit_initial_speed else "logged", channels=args.channels, dbc=args.dbc,
            conditions=args.conditions, sensors=args.sensors,
        )  # fmt: skip
    finally:
        bar.close()
    notes = lc.simulated.attrs.get("replay_notes", [])
    for w in lc.warnings:
        if w not in notes:
            _warn(w)
    print(f"{lc.vehicle.name} vs {lc.measurement.source}")
    for n in notes:
        print(f"note: {n}")
    print("where it fails, part by part (each replayed on its measured boundary signals):")
    print(format_subsystems(lc.subsystems))
    print("the whole vehicle, signal by signal:")
    print(format_result(lc.result))
    if args.report:
        bar("writing the report")
    _write_outputs(lc, args.json, args.report)
    bar.close()
    print(_timing_line(lc), file=sys.stderr)
    return 0 if lc.result.passed else 1


@functools.partial(_guarded, diverged=DIAGNOSE_DIVERGED)
def cmd_diagnose(args: argparse.Namespace) -> int:
    from awd_sim.workbench.diagnosis import apply, diagnose, write_diagnosis

    paths = expand_logs([args.meas, *(getattr(args, "more_meas", None) or [])])
    if len(paths) > 1:
        from awd_sim.workbench.campaign_cli import diagnose_campaign_cmd

        return diagnose_campaign_cmd(args, paths)
    if paths[0] != Path(args.meas):  # a folder holding one log; a log given as such stays exactly as given
        args.meas = str(paths[0])
    meas, veh = _load_inputs(args)
    if getattr(args, "by_part", False):
        return _diagnose_by_part(args, meas, veh)
    effects = [e.strip() for e in args.effects.split(",") if e.strip()] if args.effects else None
    if args.rank is not None and not args.apply:
        raise InputError("--rank: only with --apply NEW_PARAMS (it chooses the candidate to apply)")
    t0 = time.perf_counter()
    bar = Progress("diagnose", args.quiet)
    try:
        with _diagnosis_errors(meas, bar):
            diag = diagnose(meas, veh, effects=effects, processes=executor_of(args),
                            time_offset=_parse_offset(args.time_offset), progress=bar, floor=args.floor)  # fmt: skip
    except KeyError as e:  # unknown effect name
        raise InputError(f"--effects: {e.args[0]}") from e
    wall = time.perf_counter() - t0
    print(f"diagnosis of {veh.name} against {meas.source}")
    print(format_diagnosis(diag, args.top))
    if args.json:
        print(f"json: {write_diagnosis(diag, args.json)}")
    verdict = getattr(diag, "verdict", "") or ("unexplained" if diag.unexplained else "confident")
    status = 0 if verdict in ("consistent", "confident") else 1
    new = None
    if args.apply and verdict == "consistent" and args.rank is None:
        print(f"consistent: nothing to apply; nothing written to {args.apply}")
    elif args.apply:
        rank = 0 if args.rank is None else args.rank
        try:
            new = apply(diag, veh, rank=rank, force=args.rank is not None)
            _save_vehicle(new, args, args.apply)
        except ValueError as e:
            _err(f"{e}; nothing written to {args.apply} (use --rank N to apply candidate N anyway)")
            status = 1
        else:
            forced = " (forced by --rank although unexplained)" if diag.unexplained else ""
            print(f"applied {diag.effects[rank].name}{forced}: {args.apply}")
    if args.report:
        from awd_sim.workbench.replay.openloop import simulate_open_loop
        from awd_sim.workbench.reporting.report import write_report

        off = diag.time_offset
        before = compare(meas, simulate_open_loop(meas, veh), args.thresholds, time_offset=off, label="model")
        best_veh = new if new is not None else (diag.best.vehicle(veh) if diag.best and not diag.unexplained else None)
        after = None
        if best_veh is not None:
            after = compare(meas, simulate_open_loop(meas, best_veh), args.thresholds, time_offset=off)
        lc = LogComparison(meas, veh, pd.DataFrame(), before)
        index = write_report(
            before,
            args.report,
            [_measurement_section(lc)],
            title="awd_sim diagnosis report",
            first_sections=_diagnosis_sections(diag, before, after),
            overall="The starting model against the log",
            processes=args.processes,
        )
        print(f"report: {index}")
    print(f"wall time: diagnose {wall:.2f} s", file=sys.stderr)
    return status


@contextmanager
def _diagnosis_errors(meas: Measurement, bar: Progress) -> Iterator[None]:
    """A diagnosis' errors as the CLI's: no excited output signal (ValueError) -> MeasurementError naming the log, a
    starting vehicle that diverges on the measured inputs (RuntimeError) -> SimulationError; the bar closed."""
    try:
        yield
    except ValueError as e:
        raise MeasurementError(f"{meas.source}: {e}") from e
    except RuntimeError as e:
        raise SimulationError(str(e), pd.DataFrame()) from e
    finally:
        bar.close()


def _diagnose_by_part(args: argparse.Namespace, meas: Measurement, veh: Vehicle) -> int:
    """``diagnose --by-part``: the hierarchical diagnosis, its table and verdict; --apply writes every confident
    finding; exit codes as the whole-vehicle diagnosis'."""
    from awd_sim.workbench.diagnose_hierarchy import apply_hierarchical, diagnose_hierarchy, format_hierarchical

    for opt in ("effects", "rank", "report"):
        if getattr(args, opt, None) is not None:
            raise InputError(f"--{opt}: not with --by-part (the parts choose their own hypotheses)")
    bar = Progress("diagnose", args.quiet)
    with _diagnosis_errors(meas, bar):
        hd = diagnose_hierarchy(meas, veh, processes=executor_of(args), progress=bar, floor=args.floor,
                                time_offset=_parse_offset(args.time_offset))  # fmt: skip
    print(f"diagnosis of {veh.name} against {meas.source}, part by part")
    print(format_hierarchical(hd))
    if args.json:
        _write_json(hd.to_dict(), args.json)
    if args.apply and hd.findings:
        print(f"applied {len(hd.findings)} finding(s): {_save_vehicle(apply_hierarchical(hd), args, args.apply)}")
    elif args.apply:
        print(f"{hd.verdict}: nothing to apply; nothing written to {args.apply}")
    print(f"wall time: diagnose {hd.wall_time_s:.2f} s", file=sys.stderr)
    return 0 if hd.verdict in ("consistent", "confident") else 1


@_guarded
def cmd_loop(args: argparse.Namespace) -> int:
    """Repeated diagnose/apply until nothing more is explained: the error per signal versus iteration."""
    from awd_sim.workbench.diagnosis import apply, diagnose, write_diagnosis
    from awd_sim.workbench.replay.openloop import simulate_open_loop
    from awd_sim.workbench.reporting.report import ReportSection, plot_error_vs_iteration, write_report

    paths = expand_logs([args.meas, *(getattr(args, "more_meas", None) or [])])
    if len(paths) > 1:
        from awd_sim.workbench.campaign_cli import loop_campaign_cmd

        return loop_campaign_cmd(args, paths)
    if paths[0] != Path(args.meas):  # a folder holding one log; a log given as such stays exactly as given
        args.meas = str(paths[0])
    meas, veh = _load_inputs(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    offset = _parse_offset(args.time_offset)
    results, labels, history = [], ["model"], []
    bar = Progress("loop", args.quiet)
    for k in range(1, args.rounds + 1):
        try:
            diag = diagnose(
                meas,
                veh,
                processes=executor_of(args),
                time_offset=offset,
                progress=lambda stage, n, k=k: bar(f"round {k}/{args.rounds} {stage}", n),
                floor=args.floor,
            )
        finally:
            bar.close()
        write_diagnosis(diag, out / f"diagnosis_{k}.json")
        if not results:
            results.append(compare(meas, simulate_open_loop(meas, veh), args.thresholds, time_offset=diag.time_offset))
        print(f"round {k}:")
        print(format_diagnosis(diag, args.top))
        if diag.unexplained:
            why = {"consistent": "the model is within its model-form floor", "ambiguous": "ambiguous: "
                   + ", ".join(getattr(diag, "ambiguous", []))}.get(getattr(diag, "verdict", ""), "no hypothesis "
                   "explains the remaining residual")  # fmt: skip
            print(f"round {k}: {why}; stopping")
            break
        veh = apply(diag, veh)
        _save_vehicle(veh, args, out / f"vehicle_round_{k}.yaml")
        best = diag.best
        res = compare(meas, simulate_open_loop(meas, veh), args.thresholds, time_offset=diag.time_offset)
        results.append(res)
        labels.append(f"+ {best.name}")
        history.append(
            {
                "round": k,
                "effect": best.name,
                "parameters": {n: best.values[n] for n in best.fitted},
                "explained_fraction": best.explained_fraction,
                "nrmse": {n: m.metrics.nrmse for n, m in res.signals.items()},
                "passed": res.passed,
            }
        )
        print(f"round {k}: applied {best.name} -> {out / f'vehicle_round_{k}.yaml'}")
    nrmse0 = {n: m.metrics.nrmse for n, m in results[0].signals.items()}
    _write_json({"initial_nrmse": nrmse0, "rounds": history}, str(out / "loop.json"))
    fig = ("error_vs_iteration.png", lambda p: plot_error_vs_iteration(results, p, labels=labels))
    motion = ("vx", "ax", "ay", "yaw_rate")
    table = pd.DataFrame(
        [
            {"round": h["round"], "effect": h["effect"], **{f"nrmse {s}": h["nrmse"].get(s) for s in motion}}
            for h in history
        ]
    )
    section = ReportSection("Error versus iteration", html="", tables=[("Rounds", table)], figures=[fig])
    index = write_report(results[-1], out / "report", [section], title="awd_sim validation loop")
    print(f"loop: {len(history)} effect(s) applied; history {out / 'loop.json'}; report {index}")
    if not history:
        print("loop: nothing explained in round 1; no vehicle written (exit 1)")
        return 1
    return 0


def _load_inputs(args: argparse.Namespace) -> tuple[Measurement, Vehicle]:
    """The log, corrected by its sensor calibration (``--sensors`` or the campaign's ``sensors.yaml``), and the vehicle
    as driven on it (its test conditions applied; ``args.file_vehicle`` and ``args.log_conditions`` keep the file's
    vehicle and the conditions for writing a result, :func:`_save_vehicle`)."""
    from awd_sim.workbench.replay.conditions import apply_conditions, conditions_for_log

    veh = load_vehicle(args.vehicle)
    cond = conditions_for_log(args.meas, getattr(args, "conditions", None))
    args.file_vehicle, args.log_conditions = veh, cond
    if cond is not None and cond.describe():
        print(f"note: {cond.describe()}")
    log_veh = apply_conditions(veh, cond)
    sens = sensors_for_log(args.meas, getattr(args, "sensors", None))
    meas = load_checked(args.meas, log_veh, getattr(args, "channels", None), getattr(args, "dbc", None), sens)
    return meas, log_veh


def _save_vehicle(new: Vehicle, args: argparse.Namespace, path: str | Path) -> Path:
    """Write ``new`` (fitted on the log) as the car's file: the log's test conditions taken off again."""
    from awd_sim.params import save_vehicle
    from awd_sim.workbench.replay.conditions import remove_conditions

    cond = getattr(args, "log_conditions", None)
    return save_vehicle(remove_conditions(new, getattr(args, "file_vehicle", new), cond), path)


@_guarded
def cmd_fit(args: argparse.Namespace) -> int:
    from awd_sim.workbench.estimators.fit import fit
    from awd_sim.workbench.estimators.knobs import at_bounds, bound_message

    meas, veh = _load_inputs(args)
    names = [n.strip() for n in args.params.split(",") if n.strip()]
    if not names:
        raise InputError("--params: expected comma-separated parameter paths, e.g. tire.cornering_stiffness_front")
    t0 = time.perf_counter()
    bar = Progress("fit", args.quiet)
    bar(f"least squares of {', '.join(names)} (up to {args.max_nfev} iterations)")
    try:
        res = fit(meas, veh, names, max_nfev=args.max_nfev, processes=executor_of(args))
    except ValueError as e:  # unknown path, disabled effect, no excited signal: names what is wrong
        raise InputError(f"{args.vehicle}: {e}") from e
    except RuntimeError as e:  # the starting vehicle diverges on the measured inputs
        raise SimulationError(str(e), pd.DataFrame()) from e
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    print(f"fit of {veh.name} to {meas.source} ({len(res.signals)} signals, time offset {res.time_offset:+.3f} s)")
    print(f"{'parameter':44s} {'initial':>12s} {'fitted':>12s} {'1-sigma':>12s}  bounds")
    for k, v in res.params.items():
        lo, hi = res.bounds[k]
        print(f"{k:44s} {res.initial[k]:12.6g} {v:12.6g} {res.uncertainty[k]:12.3g}  [{lo:g}, {hi:g}]")
    print(
        f"cost {res.cost_before:.6g} -> {res.cost_after:.6g} (explained {100 * res.explained_fraction:.1f} %), "
        f"{res.n_simulations} simulations, {'converged' if res.success else 'not converged'}: {res.message}"
    )
    if args.json:
        _write_json(res.to_dict(), args.json)
    print(f"wall time: fit {wall:.2f} s", file=sys.stderr)
    hits = at_bounds(res.params, res.bounds)
    if hits:
        _err(bound_message(hits, res.params) + (f"; nothing written to {args.apply}" if args.apply else ""))
        return 1
    if args.apply:
        print(f"fitted vehicle: {_save_vehicle(res.vehicle, args, args.apply)}")
    return 0
