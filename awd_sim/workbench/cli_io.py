"""The workbench commands' shared input and output: loading and checking a log, bad input and a diverged
run as exit codes, JSON files."""

from __future__ import annotations

import argparse
import functools
import json
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from awd_sim.bag.errors import BagError
from awd_sim.conventions import INPUT_SIGNALS
from awd_sim.params import ParamsError, Vehicle
from awd_sim.simulation import SimulationError
from awd_sim.table import TableError, read_csv_text
from awd_sim.workbench.residual.measurement import (
    Measurement,
    MeasurementError,
    check_consistency,
    load_measurement,
    measurement_from_table,
)
from awd_sim.workbench.residual.sensors import Sensors, apply_sensors
from awd_sim.workbench.residual.thresholds import ThresholdsError

__all__ = [
    "InputError",
    "Loaded",
    "load_any_measurement",
    "load_checked",
    "load_quietly",
    "announce",
    "expand_logs",
    "refuse_conditions",
    "LOG_SUFFIXES",
]

#: inputs a log must carry; the open loop takes a missing ``awd_pressure_cmd`` as 0 Pa
#: (awd_sim.workbench.replay.openloop)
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
    logger setup's calibration, :func:`awd_sim.workbench.residual.sensors.sensors_for_log`) corrects the measured
    signals (:func:`awd_sim.workbench.residual.sensors.apply_sensors`). With ``vehicle``, the signals are then checked
    against each other (units, signs: :func:`awd_sim.workbench.residual.measurement.check_consistency`) before any
    simulation. Every workbench command loads its logs here.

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


def _parse_offset(text: str) -> float | str | None:
    if text == "auto":
        return "auto"
    if text == "none":
        return None
    try:
        return float(text)
    except ValueError:
        raise InputError(f"--time-offset: expected 'auto', 'none' or a number of seconds, got {text!r}") from None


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
    from awd_sim.workbench.replay.conditions import sidecar_for

    for p in paths:
        if sidecar_for(p).is_file():
            raise InputError(f"{sidecar_for(p)}: {command} does not apply a log's test conditions yet; calibrate on "
                             "logs without a conditions sidecar (or move it aside)")  # fmt: skip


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
    return announce(load_quietly(path, vehicle, channels, dbc, sensors))


class Loaded(NamedTuple):
    """A log read by :func:`load_quietly`: the measurement, its warnings and the sensors' note (None: no sensors
    file), to be printed by :func:`announce` (so that logs read in worker processes print in the logs' order)."""

    meas: Measurement
    warnings: list[str]
    note: str | None


def load_quietly(
    path: str | Path,
    vehicle: Vehicle,
    channels: str | Path | None = None,
    dbc: Sequence[str | Path] | None = (),
    sensors: Sensors | None = None,
) -> Loaded:
    """:func:`load_checked` without printing: what it would print comes back with the measurement."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        meas = load_any_measurement(path, channels, dbc, vehicle, sensors)
    note = sensors.describe(tuple(meas.table.columns)) if sensors is not None else None
    return Loaded(meas, [str(w.message) for w in caught], note)


def announce(loaded: Loaded) -> Measurement:
    """Print a :class:`Loaded` log's ``warning:`` and ``note:`` lines; its measurement."""
    for w in loaded.warnings:
        _warn(w)
    if loaded.note is not None:
        print(f"note: {loaded.note}")
    return loaded.meas
