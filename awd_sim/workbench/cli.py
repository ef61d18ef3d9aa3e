"""Workbench commands of the ``awd-sim`` CLI (added by :func:`add_commands`; no ROS imports).

    awd-sim compare MEAS --vehicle PARAMS [--json OUT] [--report DIR] [--thresholds FILE] [--time-offset auto|none|S]
    awd-sim diagnose MEAS --vehicle PARAMS [--json OUT] [--report DIR] [--apply NEW_PARAMS [--rank N]] [--effects A,..]
    awd-sim fit MEAS --vehicle PARAMS --params PATH,... [--json OUT] [--apply NEW_PARAMS] [--max-nfev N]

``MEAS`` is a canonical CSV log (awd_sim.table), a rosbag2 bag directory (awd_sim.bag.bag_to_table), or with
``--channels MAP.yaml [--dbc DBC]`` a raw CAN log, an MDF 3/4 file or a CSV of other channel names
(awd_sim.workbench.formats; an MDF file written by ``awd-sim export --mf4`` needs no map). The log is
checked and resampled (awd_sim.workbench.measurement), the model is driven open loop with the measured inputs
(awd_sim.workbench.openloop) and compared with the measured outputs (awd_sim.workbench.compare).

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

import numpy as np
import pandas as pd

from awd_sim.bag.errors import BagError
from awd_sim.conventions import INPUT_SIGNALS
from awd_sim.executor import executor_of
from awd_sim.params import ParamsError, Vehicle, load_vehicle
from awd_sim.progress import Progress
from awd_sim.simulation import SimulationError
from awd_sim.table import TableError, read_csv_text
from awd_sim.workbench.commands import DIAGNOSE_DIVERGED, EXIT_CODES, _epilog, add_commands  # noqa: F401 (re-exported)
from awd_sim.workbench.compare import CompareResult, clean_json, compare, verdict_word
from awd_sim.workbench.hierarchy import compare_subsystems, format_subsystems, subsystem_section
from awd_sim.workbench.measurement import (
    Measurement,
    MeasurementError,
    check_consistency,
    load_measurement,
    measurement_from_table,
)
from awd_sim.workbench.sensors import Sensors, apply_sensors, sensors_for_log
from awd_sim.workbench.thresholds import ThresholdsError

__all__ = ["add_commands", "load_any_measurement", "compare_log", "format_result", "LogComparison"]

#: inputs a log must carry; the open loop takes a missing ``awd_pressure_cmd`` as 0 Pa (awd_sim.workbench.openloop)
REQUIRED_INPUTS: tuple[str, ...] = tuple(c for c in INPUT_SIGNALS if c != "awd_pressure_cmd")
#: what the log loader insists on; a log without throttle or brake is replayed following its vx (openloop)
LOADER_REQUIRED_INPUTS: tuple[str, ...] = ("steer",)

_BAD_INPUT = (MeasurementError, ParamsError, BagError, ThresholdsError, TableError)


class InputError(ValueError):
    """Bad command-line input that is none of the library's own error types (exit code 2)."""


def _err(text: str) -> None:
    print(f"error: {text}", file=sys.stderr)


def _warn(text: str) -> None:
    print(f"warning: {text}", file=sys.stderr)


def load_any_measurement(
    path: str | Path,
    channels: str | Path | None = None,
    dbc: Sequence[str | Path] | None = (),
    vehicle: Vehicle | None = None,
    sensors: Sensors | None = None,
) -> Measurement:
    """Load a measured log: a bag directory (has ``metadata.yaml``), a canonical CSV file, or, read through the
    channel map ``channels`` (awd_sim.workbench.formats), a raw CAN log (with its ``dbc`` files), an MDF 3/4 file or
    a CSV with other channel names. An MDF file written by ``awd-sim export --mf4`` needs no map. ``sensors`` (the
    logger setup's calibration, :func:`awd_sim.workbench.sensors.sensors_for_log`) corrects the measured signals
    (:func:`awd_sim.workbench.sensors.apply_sensors`). With ``vehicle``, the signals are then checked against each
    other (units, signs: :func:`awd_sim.workbench.measurement.check_consistency`) before any simulation. Every
    workbench command loads its logs here.

    Raises MeasurementError (CSV/table/map problems, naming the file and signal) or BagError (bag problems)."""
    p = Path(path)
    from awd_sim.workbench.formats import is_raw_log

    if channels is not None or is_raw_log(p):
        if p.is_dir():
            raise MeasurementError(f"{p}: a bag directory is read without a channel map; drop --channels")
        from awd_sim.workbench.formats import load_log_table

        table = load_log_table(p, channels, dbc or ())
        return apply_sensors(measurement_from_table(table, str(p), required_inputs=LOADER_REQUIRED_INPUTS), sensors)
    if dbc:
        raise MeasurementError(f"{p}: --dbc is for a raw CAN log read with --channels MAP.yaml")
    if p.is_dir():
        from awd_sim.bag.importer import bag_to_table

        meas = measurement_from_table(bag_to_table(p), str(p), required_inputs=LOADER_REQUIRED_INPUTS)
    elif not p.exists():
        raise MeasurementError(f"{p}: no such file or bag directory; expected a canonical CSV log or a rosbag2 bag")
    else:
        read_csv_text(p)  # binary / non-UTF-8 file -> TableError naming the file and what was expected
        meas = load_measurement(p, required_inputs=LOADER_REQUIRED_INPUTS)
    meas = apply_sensors(meas, sensors)
    if vehicle is not None:
        check_consistency(meas, vehicle)
    return meas


def _open_loop(
    meas: Measurement, vehicle: Vehicle, longitudinal: str = "auto", initial_speed: str = "logged"
) -> pd.DataFrame:
    try:
        from awd_sim.workbench.openloop import simulate_open_loop
    except ImportError as e:  # pragma: no cover - only while the module is missing
        raise InputError(f"open-loop simulation not available (awd_sim.workbench.openloop: {e})") from e
    try:
        return simulate_open_loop(meas, vehicle, longitudinal=longitudinal, initial_speed=initial_speed)
    except KeyError as e:  # a missing input signal; the message names it
        raise MeasurementError(f"{meas.source}: {e.args[0]}") from e


def _parse_offset(text: str) -> float | str | None:
    if text == "auto":
        return "auto"
    if text == "none":
        return None
    try:
        return float(text)
    except ValueError:
        raise InputError(f"--time-offset: expected 'auto', 'none' or a number of seconds, got {text!r}") from None


@dataclass
class LogComparison:
    """A measured log, the vehicle, its open-loop simulation and the comparison; wall times [s] per stage."""

    measurement: Measurement
    vehicle: Vehicle
    simulated: pd.DataFrame
    result: CompareResult
    timings: dict[str, float] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    subsystems: list = field(default_factory=list)  # awd_sim.workbench.hierarchy.SubsystemResult, hierarchy order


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
    sensors file ``sensors`` or the campaign's, :func:`awd_sim.workbench.sensors.sensors_for_log`), run ``vehicle``
    open loop with its inputs, compare (the ``compare`` command's work); ``progress(stage)`` is told each stage."""
    step = progress or (lambda stage: None)
    step("loading the log")
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    from awd_sim.workbench.conditions import apply_conditions, conditions_for_log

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


def _num(v: float, fmt: str) -> str:
    return "n/a" if v is None or not np.isfinite(v) else format(v, fmt)


def _verdict_text(s) -> str:
    """PASS/FAIL with why: the noise regime (error in multiples of the noise floor) or the failed checks."""
    if s.status in ("flat", "checks"):
        failed = [k for k, c in s.checks.items() if not c["pass"]]
        flat = " (flat)" if s.status == "flat" else ""
        return f"PASS{flat}" if s.passed else f"FAIL{flat} (" + ", ".join(failed) + ")"
    ratio = f"{s.error_to_noise:.1f}x noise"
    return f"{verdict_word(s.passed)} ({s.status}: {ratio})"


def format_result(result: CompareResult) -> str:
    """Per-signal text table (r, NRMSE, fit %, ISO 18571 total, noise floor, verdict), the time offset, the verdict.

    A flat (constant) measured signal shows ``flat`` instead of the undefined normalised metrics; a signal without
    data shows ``no data`` and its reason; r, fit and ISO of a signal that is not excited beyond its noise show
    ``-`` (not judged)."""
    lines = [f"{'signal':18s} {'r':>8s} {'nrmse':>8s} {'fit%':>8s} {'iso':>6s} {'noise':>9s}  verdict"]
    for name, s in result.signals.items():
        m = s.metrics
        noise = f"{s.noise.sigma:9.3g}" if s.noise.measurable else f"{'-':>9s}"
        if s.status == "flat":
            cols = f"{'flat':>8s} {'flat':>8s} {'flat':>8s} {'flat':>6s}"
        elif s.excited is False:
            cols = f"{'-':>8s} {'-':>8s} {'-':>8s} {'-':>6s}"
        else:
            cols = (
                f"{_num(m.r, '8.4f')} {_num(m.nrmse, '8.4f')} {_num(m.fit_percent, '8.1f')} "
                f"{_num(m.iso18571.total, '6.3f')}"
            )
        lines.append(f"{name:18s} {cols} {noise}  {_verdict_text(s)}")
    for name, why in result.skipped.items():
        req = "  FAIL (required signal)" if name in result.missing_required else ""
        lines.append(f"{name:18s} no data ({why}){req}")
    off = "not estimated" if result.time_offset is None else f"{result.time_offset:+.3f} s"
    lines.append(f"time offset: {off}  (measured(t) = simulated(t - offset))")
    n_fail = sum(not s.passed for s in result.signals.values())
    if result.passed:
        verdict = "PASS"
    else:
        parts = [f"{n_fail} of {len(result.signals)} compared signals fail"] if n_fail else []
        if result.missing_required:
            parts.append(f"required signal(s) without data: {', '.join(result.missing_required)}")
        verdict = f"FAIL ({'; '.join(parts)})"
    lines.append(f"overall: {verdict}")
    return "\n".join(lines)


def _measurement_section(lc: LogComparison):
    from awd_sim.workbench.report import ReportSection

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


def _html(text: str) -> str:
    import html

    return html.escape(str(text))


def _guarded(fn: Callable[[argparse.Namespace], int], diverged: int = 1) -> Callable[[argparse.Namespace], int]:
    """Bad input -> message on stderr, exit 2; a diverged model run -> exit ``diverged``."""

    @functools.wraps(fn)
    def run(args: argparse.Namespace) -> int:
        try:
            return fn(args)
        except (*_BAD_INPUT, InputError) as e:
            _err(str(e))
            return 2
        except SimulationError as e:
            _err(f"the model run failed: {e}")
            return diverged
        except OSError as e:  # an output path that cannot be written (a directory, no permission, ...)
            _err(f"{e.filename or ''}: cannot write or read ({e.strerror or e})")
            return 2

    return run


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
        from awd_sim.workbench.report import write_report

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


def _param_text(values: dict[str, float], sigma: dict[str, float], units: dict[str, str]) -> str:
    parts = []
    for k, v in values.items():
        s = sigma.get(k)
        pm = f" +- {s:.2g}" if s is not None and np.isfinite(s) else ""
        parts.append(f"{k}={v:.4g}{pm} {units.get(k, '')}".rstrip())
    return ", ".join(parts) or "(no parameter)"


def _candidate_params(c, units: dict[str, str]) -> str:
    """Fitted values +- 1 sigma; an effect whose parameters were not fitted shows its values as 'not fitted'."""
    if c.fitted:
        return _param_text({k: c.values[k] for k in c.fitted}, c.uncertainty, units)
    if not c.params:
        return "(no parameter)"
    return "not fitted (no influence on the residual): " + _param_text({k: c.values[k] for k in c.params}, {}, units)


def format_diagnosis(diag, top: int = 5) -> str:
    """Ranking of the candidate effects (explained fraction, BIC, fitted values +- 1 sigma) and the verdict."""
    lines = [f"{'rank':>4s} {'effect':26s} {'explained':>9s} {'BIC':>11s}  fitted parameters (+- 1 sigma)"]
    for i, c in enumerate(diag.effects[:top]):
        units = {p.name: p.unit for p in c.effect.params}
        state = "" if c.was_enabled else "switch on; "
        lines.append(
            f"{i:4d} {c.name:26s} {100 * c.explained_fraction:8.1f}% {c.bic:11.1f}  "
            f"{state}{_candidate_params(c, units)}"
        )
    lines.append(f"time offset: {diag.time_offset:+.3f} s; {diag.n_simulations} simulations")
    best = diag.best
    if getattr(diag, "verdict", ""):  # hypotheses + verdict (awd_sim.workbench.verdict)
        lines.extend(diag.verdict_lines())
    if best is None:
        lines.append("verdict: no candidate effect applies to this vehicle")
    elif diag.unexplained and getattr(diag, "verdict", "unexplained") in ("unexplained", "consistent"):
        if not getattr(diag, "verdict", ""):
            lines.append(
                f"verdict: UNEXPLAINED - the best candidate ({best.name}) explains "
                f"{100 * best.explained_fraction:.0f} % < {100 * diag.threshold:.0f} % of the residual; "
                "no effect is forced"
            )
        sig = diag.residual_signature
        for s in sig.get("strongest", [])[:3]:
            lines.append(f"  residual of {s['signal']} correlates with {s['regressor']}: r = {s['r']:+.2f}")
        delayed = sig.get("delayed_signals", {})
        for name, lag in delayed.items():
            gain = sig.get("lag_residual_gain", {}).get(name, float("nan"))
            lines.append(
                f"  {name} lags the model by {lag:+.3f} s (the shift removes {100 * gain:.0f} % of its residual)"
            )
        if not delayed:
            lines.append(
                "  per-signal time offset: no significant offset (every lag is below two samples or removes less "
                "than 10 % of the residual)"
            )
    elif not diag.unexplained and not getattr(diag, "verdict", ""):
        conf = diag.confirmed.get("explained_fraction")
        extra = f" (re-simulated: {100 * conf:.1f} %)" if conf is not None else ""
        lines.append(f"verdict: {best.name} explains {100 * best.explained_fraction:.1f} % of the residual{extra}")
    return "\n".join(lines)


def _diagnosis_sections(diag, before: CompareResult, after: CompareResult | None) -> list:
    """The diagnosis in the HTML report: the verdict first, the candidates, every 95 % interval, the residual
    signature of the starting model (correlations and lags), the error before/after."""
    from awd_sim.workbench.report import ReportSection, plot_error_vs_iteration

    rows = [
        {
            "rank": i,
            "effect": c.name,
            "explained %": 100 * c.explained_fraction,
            "BIC": c.bic,
            "was enabled": c.was_enabled,
            "fitted": _candidate_params(c, {}),
            "equation": c.effect.equation,
        }
        for i, c in enumerate(diag.effects)
    ]
    word = (diag.verdict or ("unexplained" if diag.unexplained else "confident")).upper()
    lines = format_diagnosis(diag, top=0).splitlines()[1:]  # after the ranking's header: offset, verdict, signature
    text = "".join(f"<li>{_html(line.strip())}</li>" for line in lines)
    figures = []
    if after is not None:
        results = [before, after]
        labels = ["model", f"+ {diag.best.name}"]
        figures = [("diagnosis_nrmse.png", lambda p: plot_error_vs_iteration(results, p, labels=labels))]
    intervals = pd.DataFrame(_interval_rows(diag))
    tables = [("Candidate effects", pd.DataFrame(rows))]
    if len(intervals):
        tables.append(("95 % intervals (every candidate with a fitted parameter; an applied pair's)", intervals))
    tables += _signature_tables(diag.residual_signature)
    note = "" if len(intervals) else "<p>No candidate has a 95 % interval (nothing was fitted).</p>"
    html = f"<p class='verdict'>Verdict: <b>{_html(word)}</b></p><ul>{text}</ul>{note}"
    return [ReportSection("Diagnosis", html=html, tables=tables, figures=figures)]


def _param_units(c) -> dict[str, str]:
    """Unit per parameter name of a candidate (a hypothesis' short names, or the catalogue effect's)."""
    h = getattr(c, "hypothesis", None)
    params = h.params if h is not None else c.effect.params
    return {getattr(p, "short", None) or p.name: p.unit for p in params}


def _interval_rows(diag) -> list[dict]:
    """One row per (candidate, parameter with a 95 % interval): value, unit, bounds; then an applied pair's."""
    rows = []
    for i, c in enumerate(diag.effects):
        units = _param_units(c)
        for k, (lo, hi) in getattr(c, "interval", {}).items():
            rows.append({"rank": i, "effect": c.name, "parameter": k, "unit": units.get(k, ""),
                         "value": c.values.get(k, float("nan")), "95 % low": lo, "95 % high": hi})  # fmt: skip
    pair = diag.pair or {}
    for path, (lo, hi) in (pair.get("intervals") or {}).items():  # {dotted path: (lo, hi)}
        rows.append({"rank": "pair", "effect": " + ".join(pair.get("names", [])), "parameter": path, "unit": "",
                     "value": (pair.get("values") or {}).get(path, float("nan")), "95 % low": lo,
                     "95 % high": hi})  # fmt: skip
    return rows


def _signature_tables(sig: dict) -> list[tuple[str, pd.DataFrame]]:
    """The residual signature of the starting model as tables: correlation per signal and regressor, lags."""
    if not sig:
        return []
    corr = pd.DataFrame.from_dict(sig.get("correlation", {}), orient="index")
    corr.insert(0, "signal", corr.index)
    lag = sig.get("lag_s", {})
    lags = pd.DataFrame(
        {
            "signal": list(lag),
            "lag [s]": list(lag.values()),
            "residual removed by the shift": [sig.get("lag_residual_gain", {}).get(c, float("nan")) for c in lag],
            "delayed": ["yes" if c in sig.get("delayed_signals", {}) else "no" for c in lag],
        }
    )
    return [
        ("Residual signature: correlation of measured - simulated with each regressor (starting model)", corr),
        ("Residual signature: lag of each signal behind the model (starting model)", lags),
    ]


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
        from awd_sim.workbench.openloop import simulate_open_loop
        from awd_sim.workbench.report import write_report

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
    from awd_sim.workbench.openloop import simulate_open_loop
    from awd_sim.workbench.report import ReportSection, plot_error_vs_iteration, write_report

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


def _json_safe(x: object) -> object:
    """Plain JSON values: non-finite floats -> None (e.g. the uncertainty of an unidentifiable parameter)."""
    if isinstance(x, dict):
        return {str(k): _json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_json_safe(v) for v in x]
    if isinstance(x, float | np.floating):
        return float(x) if np.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def _write_json(obj: object, out: str) -> None:
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_json_safe(obj), indent=2, allow_nan=False) + "\n")
    print(f"json: {path}")


def _load_inputs(args: argparse.Namespace) -> tuple[Measurement, Vehicle]:
    """The log, corrected by its sensor calibration (``--sensors`` or the campaign's ``sensors.yaml``), and the vehicle
    as driven on it (its test conditions applied; ``args.file_vehicle`` and ``args.log_conditions`` keep the file's
    vehicle and the conditions for writing a result, :func:`_save_vehicle`)."""
    from awd_sim.workbench.conditions import apply_conditions, conditions_for_log

    veh = load_vehicle(args.vehicle)
    cond = conditions_for_log(args.meas, getattr(args, "conditions", None))
    args.file_vehicle, args.log_conditions = veh, cond
    if cond is not None and cond.describe():
        print(f"note: {cond.describe()}")
    log_veh = apply_conditions(veh, cond)
    sens = sensors_for_log(args.meas, getattr(args, "sensors", None))
    meas = load_checked(args.meas, log_veh, getattr(args, "channels", None), getattr(args, "dbc", None), sens)
    return meas, log_veh


#: file endings of the logs a folder expands to (bag directories: a subfolder with metadata.yaml)
LOG_SUFFIXES = (".csv", ".mf4", ".mdf", ".log", ".asc", ".blf", ".trc")


def expand_logs(paths: Sequence[str | Path]) -> list[Path]:
    """The logs of a campaign: every path as given, a folder that is not a bag expanded to its logs (files ending in
    :data:`LOG_SUFFIXES` and bag subfolders, sorted by name). InputError for a folder without any."""
    out: list[Path] = []
    for p in map(Path, paths):
        if not p.is_dir() or (p / "metadata.yaml").is_file():
            out.append(p)
            continue
        found = sorted(c for c in p.iterdir() if (c.is_file() and c.suffix.lower() in LOG_SUFFIXES)
                       or (c.is_dir() and (c / "metadata.yaml").is_file()))  # fmt: skip
        if not found:
            raise InputError(f"{p}: a folder without logs (expected {', '.join(LOG_SUFFIXES)} files or bag folders)")
        out.extend(found)
    return out


def refuse_conditions(paths: Sequence[str | Path], command: str) -> None:
    """InputError if a log of ``paths`` has a conditions sidecar that ``command`` cannot apply yet (never ignored)."""
    from awd_sim.workbench.conditions import sidecar_for

    for p in paths:
        if sidecar_for(p).is_file():
            raise InputError(f"{sidecar_for(p)}: {command} does not apply a log's test conditions yet; calibrate on "
                             "logs without a conditions sidecar (or move it aside)")  # fmt: skip


def _save_vehicle(new: Vehicle, args: argparse.Namespace, path: str | Path) -> Path:
    """Write ``new`` (fitted on the log) as the car's file: the log's test conditions taken off again."""
    from awd_sim.params import save_vehicle
    from awd_sim.workbench.conditions import remove_conditions

    cond = getattr(args, "log_conditions", None)
    return save_vehicle(remove_conditions(new, getattr(args, "file_vehicle", new), cond), path)


def load_checked(
    path: str | Path,
    vehicle: Vehicle,
    channels: str | Path | None = None,
    dbc: Sequence[str | Path] | None = (),
    sensors: Sensors | None = None,
) -> Measurement:
    """:func:`load_any_measurement` (corrected by ``sensors``, announced as a ``note:`` line) checked against
    ``vehicle``, its warnings printed as one ``warning:`` line each (a damaged bag's TruncatedBagWarning included,
    not Python's warning format)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        meas = load_any_measurement(path, channels, dbc, vehicle, sensors)
    for w in caught:
        _warn(str(w.message))
    if sensors is not None:
        print(f"note: {sensors.describe(tuple(meas.table.columns))}")
    return meas


@_guarded
def cmd_fit(args: argparse.Namespace) -> int:
    from awd_sim.workbench.fit import at_bounds, bound_message, fit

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
