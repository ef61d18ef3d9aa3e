"""Sensor calibration of a logger setup: the scale and bias of each measured signal, corrected before any use.

A log's signals are what its sensors read: a gyro with an offset, an accelerometer on a tilted mount, a
steering-angle sensor converted to a road-wheel angle with an assumed steering ratio. These belong to the
*measurement setup* (the car's logger and its converter), not to the vehicle model and not to one log: every log of
a campaign recorded with that setup shares them. So they live in a sensors file, not in the vehicle file:

    sensors:
      steer: {scale: 1.135}        # [1] logged steer = 1.135 x road-wheel angle (ratio 16.88 assumed, 19.16 true)
      ay: {bias: 0.0905}           # [m/s^2] a_y reads +0.09 when the car goes straight (sensor tilt, crossfall)
      yaw_rate: {bias: -0.00627}   # [rad/s] gyro offset

One model for every signal (canonical names of ``msg_conventions/signals.yaml``, SI units):
measured = scale x true + bias, so the correction is true = (measured - bias) / scale (``scale`` [1] default 1,
``bias`` in the signal's SI unit, default 0). For ``steer`` the lateral calibration's steer gain g (road-wheel angle
= g x logged steer) is ``scale = 1 / g``; with the log's assumed ratio R_log the steering ratio is R_log x scale.

Where it is found (:func:`sensors_for_log`): ``--sensors FILE`` if given, else ``sensors.yaml`` in the log's folder
(the campaign folder holding every log of that logger setup; for a bag directory its parent folder), else none.
``awd-sim calibrate --apply NEW.yaml`` writes ``NEW.sensors.yaml`` beside the new vehicle (a log folder is often an
archive that must not change); pass it with ``--sensors`` or copy it to the campaign folder as ``sensors.yaml``.
:func:`apply_sensors` is the one correction, applied by the log loader
(:func:`awd_sim.workbench.cli_io.load_any_measurement`) before the consistency check, so compare, diagnose, fit,
loop and calibrate see the corrected log. The file is read strictly (:func:`awd_sim.yamlfile.load_yaml`: a key
given twice is an error); an unknown signal or field or a value out of range is one line naming the file and key.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from awd_sim.conventions import conventions
from awd_sim.params import ParamsError
from awd_sim.workbench.residual.measurement import Measurement
from awd_sim.yamlfile import load_yaml

__all__ = [
    "SensorCorrection",
    "Sensors",
    "load_sensors",
    "sensors_for_log",
    "campaign_sensors_file",
    "sensors_path_for",
    "apply_sensors",
    "compose",
    "write_sensors",
]

#: a scale outside this range is a unit or sign error, which belongs in the channel map, not here
SCALE_RANGE = (0.2, 5.0)
#: signals a sensors file may correct: the canonical inputs and outputs with a continuous value
CORRECTABLE: tuple[str, ...] = tuple(
    n for n, s in conventions().signals.items() if s.kind in ("input", "output") and n != "gear"
)


@dataclass(frozen=True)
class SensorCorrection:
    """measured = scale x true + bias; ``scale`` [1], ``bias`` [SI unit of the signal]."""

    scale: float = 1.0
    bias: float = 0.0

    def correct(self, measured: np.ndarray) -> np.ndarray:
        """true = (measured - bias) / scale (NaN stays NaN)."""
        return (np.asarray(measured, dtype=float) - self.bias) / self.scale


@dataclass(frozen=True)
class Sensors:
    """The corrections of a logger setup, by canonical signal name; ``source`` the file it came from."""

    signals: dict[str, SensorCorrection] = field(default_factory=dict)
    source: str = ""

    def describe(self, present: tuple[str, ...] | None = None) -> str:
        """One line: each correction in SI; a signal not in ``present`` is marked '(not in this log)'."""
        units = {n: s.unit for n, s in conventions().signals.items()}
        parts = []
        for name, c in self.signals.items():
            txt = [f"scale {c.scale:.6g}"] if c.scale != 1.0 else []
            txt += [f"bias {c.bias:+.6g} {units[name]}"] if c.bias != 0.0 else []
            gone = " (not in this log)" if present is not None and name not in present else ""
            parts.append(f"{name} {', '.join(txt) or 'unchanged'}{gone}")
        return f"sensors ({self.source}): " + ("; ".join(parts) or "no correction")


def _number(path: str | Path, key: str, v: object, lo: float, hi: float, unit: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or not lo <= v <= hi:
        raise ParamsError(f"{path}: key '{key}': expected a number in [{lo:g}, {hi:g}] {unit}, got {v!r}")
    return float(v)


def load_sensors(path: str | Path) -> Sensors:
    """The ``sensors:`` mapping of ``path`` (module doc); ParamsError naming the file and the key."""
    doc = load_yaml(path, "a sensors YAML file (sensors: {SIGNAL: {scale: S, bias: B}})", ParamsError)
    if not isinstance(doc, dict) or set(doc) != {"sensors"} or not isinstance(doc["sensors"], dict):
        raise ParamsError(f"{path}: expected one mapping 'sensors:' of signal -> {{scale, bias}}")
    sigs = conventions().signals
    out = {}
    for name, entry in doc["sensors"].items():
        key = f"sensors.{name}"
        if name not in CORRECTABLE:
            raise ParamsError(f"{path}: key '{key}': not a correctable signal; expected one of {list(CORRECTABLE)}")
        if not isinstance(entry, dict) or not entry or set(entry) - {"scale", "bias"}:
            bad = sorted(set(entry) - {"scale", "bias"}) if isinstance(entry, dict) else []
            where = f"{key}.{bad[0]}" if bad else key
            raise ParamsError(f"{path}: key '{where}': expected a mapping with 'scale' [1] and/or 'bias' [SI]")
        lo, hi = sigs[name].range or (-math.inf, math.inf)
        span = hi - lo
        scale = _number(path, f"{key}.scale", entry.get("scale", 1.0), *SCALE_RANGE, "")
        bias = _number(path, f"{key}.bias", entry.get("bias", 0.0), -span, span, sigs[name].unit)
        out[str(name)] = SensorCorrection(scale=scale, bias=bias)
    return Sensors(signals=out, source=str(path))


def campaign_sensors_file(log: str | Path) -> Path:
    """``sensors.yaml`` in the folder holding ``log`` (a file or a bag directory): the campaign's sensors."""
    return Path(log).parent / "sensors.yaml"


def sensors_path_for(vehicle_file: str | Path) -> Path:
    """Where ``calibrate --apply VEHICLE_FILE`` writes the sensor calibration: ``<stem>.sensors.yaml`` beside it."""
    p = Path(vehicle_file)
    return p.with_name(p.stem + ".sensors.yaml")


def sensors_for_log(log: str | Path, explicit: str | Path | None = None) -> Sensors | None:
    """The sensors of ``log``: ``explicit`` if given, else the campaign file if it exists, else None."""
    if explicit is not None:
        return load_sensors(explicit)
    side = campaign_sensors_file(log)
    return load_sensors(side) if side.is_file() else None


def apply_sensors(meas: Measurement, sensors: Sensors | None) -> Measurement:
    """``meas`` with each measured signal corrected, true = (measured - bias) / scale (the one place a sensor
    calibration acts); signals the log lacks are skipped. A new Measurement; ``meas`` is unchanged."""
    if sensors is None or not sensors.signals:
        return meas
    table = meas.table.copy()
    for name, c in sensors.signals.items():
        if name in table.columns:
            table[name] = c.correct(table[name].to_numpy(dtype=float))
    return dataclasses.replace(meas, table=table)


def compose(first: Sensors | None, then: dict[str, SensorCorrection], source: str = "") -> Sensors:
    """One correction equal to ``first`` followed by ``then`` (a correction found on the ``first``-corrected log):
    measured = s1 (s2 true + b2) + b1, so scale = s1 s2 and bias = b1 + s1 b2."""
    merged = dict(first.signals) if first is not None else {}
    for name, c2 in then.items():
        c1 = merged.get(name, SensorCorrection())
        merged[name] = SensorCorrection(scale=c1.scale * c2.scale, bias=c1.bias + c1.scale * c2.bias)
    return Sensors(signals=merged, source=source)


def write_sensors(sensors: Sensors, path: str | Path, header: list[str] | None = None) -> Path:
    """Write ``sensors`` as a sensors file (module doc), ``header`` lines as comments on top; read back by
    :func:`load_sensors` to the same numbers (17 significant digits)."""
    units = {n: s.unit for n, s in conventions().signals.items()}
    lines = [f"# {h}" for h in header or []]
    lines.append("# measured = scale x true + bias (awd_sim.workbench.residual.sensors); scale [1], bias in SI")
    lines.append("sensors:")
    for name, c in sensors.signals.items():
        lines.append(f"  {name}: {{scale: {float(c.scale)!r}, bias: {float(c.bias)!r}}}   # bias [{units[name]}]")
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return p
