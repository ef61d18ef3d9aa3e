"""The ``awd-sim calibrate`` command: the lateral calibration (:mod:`awd_sim.workbench.estimators.lateral`), or with
``--params`` the calibration of chosen parameters (:mod:`awd_sim.workbench.estimators.calibration`)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from awd_sim.executor import executor_of
from awd_sim.workbench.estimators.knobs import at_bounds, bound_message
from awd_sim.workbench.estimators.lateral import (
    BOUNDS,
    calibrate_lateral,
    format_lateral,
    log_steer_ratio,
    write_calibrated_sensors,
    write_calibrated_vehicle,
)


def _output_option(args: Any) -> None:
    """``--apply`` is calibrate's one output option (as in diagnose and fit); ``--out`` is its deprecated alias:
    a warning, then ``args.apply`` set from it (both given and different: bad input)."""
    from awd_sim.workbench.cli_io import InputError

    if not getattr(args, "out", None):
        return
    if args.apply and args.apply != args.out:
        raise InputError(f"calibrate: --out {args.out} and --apply {args.apply} name two files; give --apply only")
    print("warning: calibrate --out is deprecated; use --apply NEW_PARAMS (the same option in every calibrate "
          "mode, in diagnose and in fit)", file=sys.stderr)  # fmt: skip
    args.apply, args.out = args.out, None


def _cmd_calibrate(args: Any) -> int:
    _output_option(args)
    if getattr(args, "params", None):
        from awd_sim.workbench.estimators.calibration import cmd_calibrate_params

        return cmd_calibrate_params(args)
    from awd_sim.params import load_vehicle
    from awd_sim.workbench.cli_io import load_checked, refuse_conditions
    from awd_sim.workbench.residual.measurement import MeasurementError
    from awd_sim.workbench.residual.sensors import sensors_for_log, sensors_path_for

    refuse_conditions([args.meas], "calibrate")
    channels = getattr(args, "channels", None)
    veh = load_vehicle(args.vehicle)
    start = sensors_for_log(args.meas, getattr(args, "sensors", None))
    meas = load_checked(args.meas, veh, channels, getattr(args, "dbc", None), start)
    ratio = args.steer_ratio if args.steer_ratio is not None else log_steer_ratio(args.meas, channels=channels)
    if ratio is not None and start is not None and "steer" in start.signals:
        ratio *= start.signals["steer"].scale  # the ratio of the corrected steer
    try:
        res = calibrate_lateral(meas, veh, log_ratio=ratio, max_nfev=args.max_nfev, processes=executor_of(args))
    except ValueError as e:
        raise MeasurementError(f"{meas.source}: {e}") from e
    print(f"lateral calibration of {veh.name} on {meas.source}")
    print(format_lateral(res))
    if args.json:
        out = Path(args.json)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(res.to_dict(), indent=2, allow_nan=False) + "\n")
        print(f"json: {out}")
    hits = at_bounds(res.values, BOUNDS)
    if hits:
        where = f"; nothing written to {args.apply}" if args.apply else ""
        print(f"error: {bound_message(hits, res.values)}{where}", file=sys.stderr)
        return 1
    if args.apply:
        print(f"calibrated vehicle: {write_calibrated_vehicle(res, args.apply, meas.source)}")
        sens = write_calibrated_sensors(res, start, sensors_path_for(args.apply), meas.source)
        print(f"sensor calibration: {sens} (steer scale, a_y and yaw-rate biases; compare, diagnose, fit and loop "
              f"apply it with --sensors {sens}, or to every log of a folder as its sensors.yaml)")  # fmt: skip
    return 0
