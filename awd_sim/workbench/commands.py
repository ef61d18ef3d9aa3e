"""The workbench's subcommands of the ``awd-sim`` CLI as an argument parser (:func:`add_commands`), light to import.

Building the parser imports no numpy, pandas, scipy, numba or ROS module, so ``awd-sim --help`` and
``awd-sim <cmd> --help`` start at once (bench/bench_startup.py). Each command's function is imported when it runs
(:func:`_deferred`): compare, diagnose, loop, fit from awd_sim.workbench.cli, calibrate from
awd_sim.workbench.calibrate_cmd, import/export from awd_sim.workbench.formats.commands.
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Callable

__all__ = ["add_commands", "EXIT_CODES", "DIAGNOSE_DIVERGED"]

EXIT_CODES = {
    "compare": "0 every compared signal passes and every required signal has data; 1 a signal fails or a required "
    "signal (thresholds 'required:') has no data",
    "diagnose": "0 consistent (the model is within its model-form floor; nothing to apply) or confident (one "
    "hypothesis explains the residual; applied with --apply); 1 unexplained or ambiguous: nothing written unless "
    "--rank N forces candidate N; 3 the model run diverged on the log's inputs",
    "loop": "0 at least one effect applied; 1 nothing explained in the first round, nothing applied",
    "fit": "0 fitted (--apply writes the vehicle)",
    "calibrate": "0 calibrated (--apply / --out writes the vehicle; the lateral calibration's --apply NEW also "
    "its sensors file NEW.sensors.yaml)",
}
DIAGNOSE_DIVERGED = 3  # exit code of ``diagnose`` when the model run diverges (compare, fit, loop: 1)
_EXIT_COMMON = (
    "2 bad input: unreadable (binary, not UTF-8, a directory, not a regular file), incomplete or inconsistent log "
    "(signals that disagree by a unit factor), params or thresholds file, bad bag, unknown effect or parameter, "
    "unwritable output path; the message names the file and the signal or key."
)


def _epilog(cmd: str) -> str:
    diverged = "" if cmd == "diagnose" else " 1 also: the model run diverged."
    bound = " 1 also: a fitted value at its bound (printed, nothing written)." if cmd in ("fit", "calibrate") else ""
    return f"exit codes: {EXIT_CODES[cmd]}.{diverged}{bound} {_EXIT_COMMON}"


def _deferred(target: str, guard: bool = False) -> Callable[[argparse.Namespace], int]:
    """The command ``module:function``, imported when it runs; with ``guard`` run inside the workbench's error
    wrapper (awd_sim.workbench.cli_io._guarded: bad input -> one line, exit 2)."""
    module, name = target.split(":")

    def run(args: argparse.Namespace) -> int:
        fn = getattr(importlib.import_module(module), name)
        if guard:
            from awd_sim.workbench.cli_io import _guarded

            fn = _guarded(fn)
        try:
            return fn(args)
        finally:
            from awd_sim.executor import close_executor_of

            close_executor_of(args)  # a Dask client that awd_sim.executor.executor_of made

    run.__name__ = run.__qualname__ = name
    return run


_FORMATS_EPILOG = "exit codes: 0 written. 2 bad input: unreadable log, map or DBC, missing channel, unwritable output."


def _executor_options(p: argparse.ArgumentParser) -> None:
    """``--processes N`` and the Dask back ends of a command that runs batches (awd_sim.executor)."""
    from awd_sim.executor import add_executor_options

    add_executor_options(p)


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "meas", metavar="MEAS",
        help="measured log: canonical CSV file, rosbag2 bag directory, or with --channels a raw CAN log "
        "(.log candump, .asc, .blf, .trc), an MDF 3/4 file (.mf4, .mdf) or a CSV with its own channel names",
    )  # fmt: skip
    p.add_argument(
        "--channels", metavar="MAP.yaml",
        help="channel map: canonical signal <- channel or expression, unit, scale, offset, time base "
        "(docs/REAL_LOG.md)",
    )  # fmt: skip
    p.add_argument("--dbc", action="append", metavar="DBC", help="DBC file to decode a CAN log with (repeatable)")
    p.add_argument(
        "--conditions", metavar="FILE",
        help="test conditions of the log (road friction, grade, payload, air density; default: the sidecar "
        "<log stem>.conditions.yaml if it exists; awd_sim.workbench.replay.conditions)",
    )  # fmt: skip
    p.add_argument(
        "--sensors", metavar="FILE",
        help="sensor calibration of the logger setup: per-signal scale and bias, steer scale (default: sensors.yaml "
        "in the log's folder if it exists; written by calibrate --apply; awd_sim.workbench.residual.sensors)",
    )  # fmt: skip
    p.add_argument("--vehicle", required=True, help="vehicle params file (e.g. params/ice_suv.yaml)")
    p.add_argument("--thresholds", help="pass/fail thresholds YAML (default params/compare_thresholds.yaml)")
    p.add_argument(
        "--time-offset",
        default="auto",
        help="'auto' (estimate by cross-correlation, default), 'none', or seconds: measured(t) = sim(t - offset)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress line on stderr (it is off anyway when not a TTY)")


_FLOOR_HELP = (
    "residual floor: model-form (default: noise + the model's own discretisation and form error, "
    "awd_sim.workbench.nuisance) or noise (self-consistency checks only: a log made by this model at its own steps)"
)


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Add ``compare``, ``diagnose``, ``loop`` and ``fit`` to the ``awd-sim`` subcommands."""
    p = sub.add_parser(
        "compare", help="compare the model, driven by a log's inputs, with the log's outputs", epilog=_epilog("compare")
    )
    _common(p)
    p.add_argument("--json", metavar="OUT", help="write the comparison result as JSON to OUT")
    p.add_argument("--report", metavar="DIR", help="write the HTML report (plots, failing windows) into DIR")
    p.add_argument(
        "--follow-speed", action="store_true",
        help="drive the model along the measured vx (speed-following driver) instead of replaying throttle/brake; "
        "default: automatic when the log's longitudinal inputs are missing or do not explain its speed",
    )  # fmt: skip
    p.add_argument(
        "--fit-initial-speed", action="store_true",
        help="start a rolling log's replay from the speed its speed signals agree on (vx, wheel and engine speeds: "
        "each sensor votes) instead of its first vx sample, which carries the vx sensor's scale error and bias; "
        "the diagnosis always does",
    )  # fmt: skip
    p.set_defaults(func=_deferred("awd_sim.workbench.cli:cmd_compare"))
    p = sub.add_parser(
        "diagnose", help="rank the effects that would explain the model-log differences", epilog=_epilog("diagnose")
    )
    _common(p)
    p.add_argument(
        "more_meas", nargs="*", metavar="MEAS",
        help="further logs (or a folder of logs): a campaign, one diagnosis of every log together, each with its "
        "conditions sidecar (awd_sim.workbench.campaign)",
    )  # fmt: skip
    p.add_argument("--json", metavar="OUT", help="write the diagnosis as JSON to OUT")
    p.add_argument("--report", metavar="DIR", help="write the HTML report into DIR")
    p.add_argument("--apply", metavar="NEW_PARAMS", help="write the vehicle with the best candidate applied")
    p.add_argument(
        "--rank",
        type=int,
        help="with --apply: apply candidate RANK (0 = best) even if the diagnosis is unexplained",
    )
    p.add_argument("--effects", help="comma-separated catalogue effects to consider (default: all applicable)")
    p.add_argument("--top", type=int, default=5, help="print the TOP best candidates")
    _executor_options(p)
    p.add_argument("--floor", choices=("model-form", "noise"), default="model-form", help=_FLOOR_HELP)
    p.add_argument(
        "--by-part", action="store_true",
        help="hierarchical: each failing part (hydraulics, clutch pack, powertrain, lateral) diagnosed on its "
        "measured boundary first, then the whole vehicle without the outputs of parts left unexplained "
        "(awd_sim.workbench.diagnose_hierarchy)",
    )  # fmt: skip
    p.set_defaults(func=_deferred("awd_sim.workbench.cli:cmd_diagnose"))
    p = sub.add_parser(
        "loop", help="diagnose, apply, repeat: find missing effects one after another", epilog=_epilog("loop")
    )
    _common(p)
    p.add_argument("more_meas", nargs="*", metavar="MEAS", help="further logs (or a folder of logs): a campaign")
    p.add_argument("--out", required=True, metavar="DIR", help="vehicle per round, JSON history, report")
    p.add_argument("--rounds", type=int, default=3, help="at most this many diagnose/apply rounds")
    p.add_argument("--top", type=int, default=3, help="print the TOP best candidates per round")
    _executor_options(p)
    p.add_argument("--floor", choices=("model-form", "noise"), default="model-form", help=_FLOOR_HELP)
    p.set_defaults(func=_deferred("awd_sim.workbench.cli:cmd_loop"))
    p = sub.add_parser("fit", help="fit named vehicle/effect parameters to a log", epilog=_epilog("fit"))
    _common(p)
    p.add_argument(
        "--params",
        required=True,
        help="comma-separated dotted parameter paths, e.g. tire.cornering_stiffness_front,effects.<effect>.<param>",
    )
    p.add_argument("--json", metavar="OUT", help="write the fit result as JSON to OUT")
    p.add_argument("--apply", metavar="NEW_PARAMS", help="write the vehicle with the fitted values to NEW_PARAMS")
    p.add_argument("--max-nfev", type=int, default=15, help="at most this many least-squares iterations")
    _executor_options(p)
    p.set_defaults(func=_deferred("awd_sim.workbench.cli:cmd_fit"))
    _add_calibrate_command(sub)
    _add_format_commands(sub)


def _add_calibrate_command(sub: argparse._SubParsersAction) -> None:
    """``awd-sim calibrate MEAS --vehicle P [--apply NEW] [--json OUT] [--steer-ratio R] [--max-nfev N]``."""
    p = sub.add_parser(
        "calibrate",
        help="lateral calibration on a road log: steer gain, C_f, C_r, I_z, biases",
        epilog=_epilog("calibrate"),
    )
    _common(p)
    p.add_argument("--apply", metavar="NEW_PARAMS", help="write the calibrated vehicle file to NEW_PARAMS (both modes)")
    p.add_argument("--json", metavar="OUT", help="write the calibration result as JSON to OUT")
    p.add_argument("--steer-ratio", type=float, help="steering ratio the log's steer used (default: <log>.meta.json)")
    p.add_argument("--max-nfev", type=int, default=8, help="at most this many least-squares iterations")
    _executor_options(p)
    # step 0 of the validation loop (awd_sim.workbench.estimators.calibration): named parameters on several reference
    # logs
    p.add_argument("more_meas", nargs="*", metavar="MEAS", help="with --params: further reference logs")
    p.add_argument(
        "--params", nargs="+", metavar="P",
        help="calibrate these parameters (dotted paths, e.g. body.mass effects.aero_drag.drag_coefficient) on all "
        "the logs together instead of the lateral calibration (awd_sim.workbench.estimators.calibration)",
    )  # fmt: skip
    p.add_argument("--out", metavar="NEW_PARAMS", help="deprecated alias of --apply (warns; use --apply)")
    p.set_defaults(func=_deferred("awd_sim.workbench.calibrate_cmd:_cmd_calibrate", guard=True))


def _add_format_commands(sub: argparse._SubParsersAction) -> None:
    """Add ``import`` and ``export`` (awd_sim.workbench.formats.commands) to the ``awd-sim`` subcommands."""
    p = sub.add_parser(
        "import",
        help="raw log (CAN + DBC, MDF, CSV) -> canonical CSV or bag, through a channel map",
        epilog=_FORMATS_EPILOG,
    )
    p.add_argument("log", metavar="LOG", help="CAN log (.log candump, .asc, .blf, .trc), MDF 3/4 (.mf4, .mdf) or CSV")
    p.add_argument("--channels", required=True, metavar="MAP.yaml", help="channel map (docs/REAL_LOG.md)")
    p.add_argument("--dbc", action="append", metavar="DBC", help="DBC file to decode a CAN log with (repeatable)")
    p.add_argument("--out", required=True, metavar="OUT.csv|BAG_DIR", help="canonical CSV, or a new bag directory")
    p.set_defaults(func=_deferred("awd_sim.workbench.formats.commands:cmd_import", guard=True))
    p = sub.add_parser("export", help="a run (bag or canonical CSV) -> MDF 4 file", epilog=_FORMATS_EPILOG)
    p.add_argument("run", metavar="BAG|CSV", help="bag directory or canonical CSV table")
    p.add_argument("--mf4", required=True, metavar="OUT.mf4", help="MDF 4 file to write (units in channel metadata)")
    p.set_defaults(func=_deferred("awd_sim.workbench.formats.commands:cmd_export", guard=True))
