"""Load a measured test log (CSV with canonical column names) and put it on a uniform time base.

Real logs are messy: signals sampled at different rates (NaN where a signal has no sample on a
row), dropouts, noise, bias and unit mistakes. :func:`load_measurement` checks the file, masks
missing samples, resamples every signal onto a uniform grid and flags implausible signals.

Resampling rule per signal (times in s):

* only finite samples are used;
* if the signal's native spacing is finer than half the grid spacing, samples are first averaged in
  bins of one grid spacing centred on the grid points (anti-aliasing, reduces noise);
* integer-valued signals (e.g. ``gear``) are held (previous sample), all others linearly interpolated;
* a grid point is filled only if it coincides with a sample or lies between two samples that are at
  most ``max_gap_s`` apart; across a longer gap, and outside the first/last sample, it stays NaN.
"""

from __future__ import annotations

import csv
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from awd_sim.conventions import INPUT_SIGNALS, OUTPUT_SIGNALS, TABLE_COLUMNS, conventions

__all__ = [
    "MeasurementError",
    "MeasurementWarning",
    "Measurement",
    "load_measurement",
    "measurement_from_table",
    "resample_table",
    "uniform_grid",
    "plausibility_hints",
    "check_consistency",
]

DEFAULT_RATE_HZ = 100.0
DEFAULT_MAX_GAP_S = 0.25
#: fewest rows a log must have, raw and on the uniform grid (derivatives, offsets and fits need a time history)
MIN_ROWS = 10

# Likely unit mistakes per SI unit: (wrong unit, factor wrong/SI).
_UNIT_SUSPECTS: dict[str, tuple[tuple[str, float], ...]] = {
    "m/s": (("km/h", 3.6),),
    "rad": (("deg", 180.0 / np.pi),),
    "rad/s": (("deg/s", 180.0 / np.pi), ("rpm", 60.0 / (2.0 * np.pi))),
    "Pa": (("bar", 1.0e-5), ("kPa", 1.0e-3)),
}


class MeasurementError(ValueError):
    """A measured log cannot be used; the message names the file and the signal."""


class MeasurementWarning(UserWarning):
    """A measured log is usable but suspicious (unknown columns, implausible values)."""


@dataclass
class Measurement:
    """A measured log on a uniform time base.

    ``table``: canonical columns, ``t`` [s] first, uniform spacing ``dt`` [s], NaN where masked.
    ``implausible``: signal -> hint text. ``warnings``: every warning issued while loading.
    """

    table: pd.DataFrame
    source: str
    dt: float
    ignored_columns: list[str] = field(default_factory=list)
    implausible: dict[str, str] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    @property
    def valid_fraction(self) -> dict[str, float]:
        """Fraction of grid points with a finite value, per signal."""
        return {c: float(np.isfinite(self.table[c].to_numpy()).mean()) for c in self.table.columns if c != "t"}


def _warn(msgs: list[str], text: str) -> None:
    msgs.append(text)
    warnings.warn(text, MeasurementWarning, stacklevel=3)


def _check_csv_structure(path: Path, source: str) -> list[str]:
    """Empty file, header only, rows with a wrong number of fields, cut last line; returns the header.

    Streams the file (one row in memory at a time), so a log of millions of rows is checked in bounded memory.
    """
    with open(path, newline="", encoding="utf-8-sig") as f:
        reader = csv.reader(f)
        header: list[str] | None = None
        for row in reader:
            if row and any(x.strip() for x in row):
                header = row
                break
        if header is None:
            raise MeasurementError(f"{source}: file is empty; expected a CSV header with a 't' column and data rows")
        n = len(header)
        if n == 1 and ";" in header[0]:
            raise MeasurementError(
                f"{source}: the header is ';'-separated ({header[0][:60]!r}); expected comma-separated values "
                "with '.' as the decimal point"
            )
        dup = sorted({c for c in header if header.count(c) > 1})
        if dup:
            raise MeasurementError(f"{source}: duplicate column names {dup}")
        last_line, last_row = 0, None
        for row in reader:
            if not row:
                continue
            line = reader.line_num
            if len(row) != n:
                is_last = next((r for r in reader if r), None) is None
                what = "last line is incomplete (file truncated?)" if is_last else "malformed row"
                raise MeasurementError(f"{source}: line {line} has {len(row)} fields, header has {n}: {what}")
            last_line, last_row = line, row
    if last_row is None:
        raise MeasurementError(f"{source}: no data rows after the header")
    with open(path, "rb") as fb:
        fb.seek(-1, 2)
        ends_in_newline = fb.read(1) in (b"\n", b"\r")
    if not ends_in_newline and last_row[-1].strip() == "":
        raise MeasurementError(
            f"{source}: last line {last_line} ends in an empty field without a newline (file truncated?)"
        )
    return [str(c).strip() for c in header]


def _parse_numeric(raw: pd.DataFrame, source: str) -> pd.DataFrame:
    out = {}
    for c in raw.columns:
        col = pd.to_numeric(raw[c], errors="coerce")
        bad = col.isna() & raw[c].notna() & (raw[c].astype(str).str.strip() != "")
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0])
            raise MeasurementError(
                f"{source}: signal {c!r} has a non-numeric value {raw[c].iloc[row]!r} on data row {row + 1}"
            )
        out[c] = col.astype(float)
    return pd.DataFrame(out)


def _check_time(t: np.ndarray, source: str) -> None:
    if not np.all(np.isfinite(t)):
        row = int(np.flatnonzero(~np.isfinite(t))[0])
        raise MeasurementError(f"{source}: column 't' has a missing/non-finite value on data row {row + 1}")
    d = np.diff(t)
    if np.any(d == 0):
        row = int(np.flatnonzero(d == 0)[0]) + 1
        raise MeasurementError(f"{source}: duplicate timestamp t={float(t[row])!r} s on data rows {row} and {row + 1}")
    if np.any(d < 0):
        row = int(np.flatnonzero(d < 0)[0]) + 1
        raise MeasurementError(
            f"{source}: timestamps not increasing: t={float(t[row])!r} s on data row {row + 1} "
            f"follows t={float(t[row - 1])!r} s"
        )


def uniform_grid(t_start: float, t_end: float, dt: float) -> np.ndarray:
    """Uniform time grid [s] ``t_start + k*dt`` covering ``[t_start, t_end]``."""
    if not dt > 0:
        raise ValueError(f"time step must be positive, got {dt!r} s")
    n = int(np.floor((t_end - t_start) / dt + 1e-9)) + 1
    return t_start + dt * np.arange(max(n, 0))


def _resample_signal(ts: np.ndarray, ys: np.ndarray, grid: np.ndarray, max_gap_s: float) -> np.ndarray:
    ok = np.isfinite(ys)
    ts, ys = ts[ok], ys[ok]
    out = np.full(grid.shape, np.nan)
    if ts.size == 0 or grid.size == 0:
        return out
    hold = bool(np.all(ys == np.round(ys)))
    dt = grid[1] - grid[0] if grid.size > 1 else np.inf
    if not hold and ts.size > 1 and np.median(np.diff(ts)) < 0.5 * dt:
        k = np.floor((ts - grid[0]) / dt + 0.5).astype(np.int64)
        inside = (k >= 0) & (k < grid.size)
        counts = np.bincount(k[inside], minlength=grid.size)
        sums = np.bincount(k[inside], weights=ys[inside], minlength=grid.size)
        have = counts > 0
        ts, ys = grid[have], sums[have] / counts[have]
    tol = 1e-9 * max(1.0, abs(grid[-1]))
    left = np.searchsorted(ts, grid + tol, side="right") - 1
    valid = left >= 0
    li = np.clip(left, 0, ts.size - 1)
    exact = valid & (np.abs(grid - ts[li]) <= tol)
    ri = np.clip(li + 1, 0, ts.size - 1)
    between = valid & (li + 1 < ts.size) & ((ts[ri] - ts[li]) <= max_gap_s + tol)
    fill = exact | between
    if hold:
        out[fill] = ys[li[fill]]
    else:
        out[fill] = np.interp(grid[fill], ts, ys)
    return out


def resample_table(table: pd.DataFrame, grid: np.ndarray, max_gap_s: float = DEFAULT_MAX_GAP_S) -> pd.DataFrame:
    """Resample every column of ``table`` (needs increasing ``t`` [s]) onto ``grid`` [s] (rules: module doc)."""
    t = table["t"].to_numpy(dtype=float)
    cols = {"t": np.asarray(grid, dtype=float)}
    for c in table.columns:
        if c != "t":
            cols[c] = _resample_signal(t, table[c].to_numpy(dtype=float), cols["t"], max_gap_s)
    return pd.DataFrame(cols)


ABSURD_FACTOR = 1000.0  # a signal beyond this many times its plausible range's magnitude is refused


def _refuse_absurd(table: pd.DataFrame, source: str) -> None:
    """A signal with a finite value beyond :data:`ABSURD_FACTOR` x max(|low|, |high|) of its ``Signal.range`` is no
    measurement in the documented unit (vx of 1e12 m/s): MeasurementError naming the signal."""
    sigs = conventions().signals
    for c in table.columns:
        s = sigs.get(c)
        if s is None or s.range is None:
            continue
        y = table[c].to_numpy(dtype=float)
        y = y[np.isfinite(y)]
        span = max(abs(float(v)) for v in s.range)
        if y.size and span > 0 and float(np.max(np.abs(y))) > ABSURD_FACTOR * span:
            raise MeasurementError(
                f"{source}: signal {c!r} reaches {float(np.max(np.abs(y))):.4g} {s.unit}, more than "
                f"{ABSURD_FACTOR:g}x its plausible range [{float(s.range[0]):g}, {float(s.range[1]):g}] {s.unit}; "
                "expected SI units (msg_conventions/signals.yaml)"
            )


def plausibility_hints(table: pd.DataFrame, outside_fraction: float = 0.01) -> dict[str, str]:
    """Signals whose values are implausible for their ``Signal.range``, with a likely unit error.

    Flagged when more than ``outside_fraction`` of the finite samples lie outside the range, or when a
    suspect unit with factor < 1 (e.g. bar for Pa, ~1e-5x) explains a signal that is non-zero but
    everywhere smaller than ``factor * max|range|``.
    """
    sigs = conventions().signals
    hints: dict[str, str] = {}
    for c in table.columns:
        s = sigs.get(c)
        if s is None or s.range is None:
            continue
        y = table[c].to_numpy(dtype=float)
        y = y[np.isfinite(y)]
        if y.size == 0:
            continue
        lo, hi = (float(v) for v in s.range)  # float(): YAML 1.1 reads e.g. "1.0e7" as a string
        suspects = _UNIT_SUSPECTS.get(s.unit, ())
        outside = float(np.mean((y < lo) | (y > hi)))
        peak = float(np.max(np.abs(y)))
        if outside > outside_fraction:
            likely = [
                f"values look ~{f:.3g}x too large: {u} instead of {s.unit}?"
                for u, f in suspects
                if f > 1 and np.all((y / f >= lo) & (y / f <= hi))
            ]
            hint = likely[0] if likely else "no simple unit factor explains it"
            hints[c] = (
                f"{c}: {100 * outside:.1f}% of samples outside the plausible range [{lo:g}, {hi:g}] {s.unit} "
                f"(observed {y.min():.4g} .. {y.max():.4g}); {hint}"
            )
            continue
        span = max(abs(lo), abs(hi))
        for u, f in suspects:
            if f < 1 and 0 < peak <= f * span:
                hints[c] = (
                    f"{c}: max |value| {peak:.4g} {s.unit} is implausibly small for a range up to {span:g} "
                    f"{s.unit}; values look ~{f:.3g}x: {u} instead of {s.unit}?"
                )
                break
    return hints


def measurement_from_table(
    raw: pd.DataFrame,
    source: str = "<table>",
    *,
    rate_hz: float = DEFAULT_RATE_HZ,
    max_gap_s: float = DEFAULT_MAX_GAP_S,
    required_inputs: Sequence[str] = INPUT_SIGNALS,
    ignored_columns: Sequence[str] = (),
) -> Measurement:
    """Check a raw (possibly multi-rate, NaN-holed) table and resample it onto a ``rate_hz`` grid.

    ``ignored_columns``: names of further source columns that were not read (reported like unknown columns)."""
    msgs: list[str] = []
    if "t" not in raw.columns:
        raise MeasurementError(f"{source}: missing time column 't' [s]; columns are {list(raw.columns)}")
    unknown = [str(c) for c in raw.columns if c not in TABLE_COLUMNS]
    unknown += [str(c) for c in ignored_columns if str(c) not in unknown]
    if unknown:
        _warn(msgs, f"{source}: ignoring columns that are not canonical signal names: {unknown}")
    known = [c for c in TABLE_COLUMNS if c in raw.columns]
    data = raw if list(raw.columns) == known else raw[known]
    data = _infinite_as_gaps(data, source, msgs)
    if len(data) < MIN_ROWS:
        raise MeasurementError(
            f"{source}: {len(data)} data row(s); expected at least {MIN_ROWS} (a log to compare needs a time history)"
        )
    t = data["t"].to_numpy(dtype=float)
    _check_time(t, source)

    def has_data(c: str) -> bool:
        return c in data.columns and bool(np.isfinite(data[c].to_numpy(dtype=float)).any())

    missing = [c for c in required_inputs if not has_data(c)]
    if missing:
        raise MeasurementError(
            f"{source}: required input signals missing or without samples: {missing} "
            f"(required: {list(required_inputs)})"
        )
    if not any(has_data(c) for c in OUTPUT_SIGNALS):
        raise MeasurementError(
            f"{source}: none of the output signals {list(OUTPUT_SIGNALS)} has samples; nothing to compare"
        )
    if not rate_hz > 0:
        raise ValueError(f"rate_hz must be positive, got {rate_hz!r}")
    dt = 1.0 / rate_hz
    grid = uniform_grid(float(t[0]), float(t[-1]), dt)
    if grid.size < MIN_ROWS:
        raise MeasurementError(
            f"{source}: the log spans {float(t[-1] - t[0]):.4g} s, {grid.size} sample(s) at {rate_hz:g} Hz; expected "
            f"at least {MIN_ROWS} ({(MIN_ROWS - 1) * dt:g} s)"
        )
    table = resample_table(data, grid, max_gap_s)
    _refuse_absurd(table, source)
    hints = plausibility_hints(table)
    for h in hints.values():
        _warn(msgs, f"{source}: implausible signal {h}")
    return Measurement(table=table, source=source, dt=dt, ignored_columns=unknown, implausible=hints, warnings=msgs)


def _infinite_as_gaps(data: pd.DataFrame, source: str, msgs: list[str]) -> pd.DataFrame:
    """Signal samples of +-inf (a sensor overflow, a logger's placeholder) are gaps (NaN), with a warning each."""
    out = None
    for c in data.columns:
        if c == "t":
            continue
        y = data[c].to_numpy(dtype=float)
        inf = np.isinf(y)
        if inf.any():
            if out is None:
                out = data.copy()
            out[c] = np.where(inf, np.nan, y)
            row = int(np.flatnonzero(inf)[0])
            _warn(msgs, f"{source}: signal {c!r}: {int(inf.sum())} infinite sample(s) (first on data row {row + 1}) "
                  "treated as gaps")  # fmt: skip
    return data if out is None else out


# ---------------------------------------------------------------------------------------------
# physical consistency of the measured signals with each other (units), given the vehicle
# ---------------------------------------------------------------------------------------------

G = 9.80665  # m/s^2 per g
RPM = 60.0 / (2.0 * np.pi)  # rpm per rad/s
DEG = 180.0 / np.pi  # deg per rad
KMH, MPH = 3.6, 1.0 / 0.44704  # per m/s
_TOL = 0.12  # relative tolerance of a unit factor match
# (observed ratio, what it means) per check
_VX_SUSPECTS = (
    (KMH, "vx looks like km/h"),
    (MPH, "vx looks like mph"),
    (1 / RPM, "the wheel speeds look like rpm"),
    (1 / DEG, "the wheel speeds look like deg/s"),
)
_AY_SUSPECTS = (
    (1 / G, "ay looks like g"),
    (1 / DEG, "yaw_rate looks like deg/s"),
    (1 / KMH, "vx looks like km/h"),
    (-1.0, "ay or yaw_rate has the wrong sign"),
)


def _smooth(y: np.ndarray, n: int) -> np.ndarray:
    """Centred moving average over ``n`` samples (NaN where a sample of the window is missing or off the ends)."""
    if n <= 1:
        return y
    ok = np.isfinite(y)
    c = np.convolve(np.where(ok, y, 0.0), np.ones(n) / n, mode="same")
    full = np.convolve(ok.astype(float), np.ones(n), mode="same") > n - 0.5
    return np.where(full, c, np.nan)


def _gain(a: np.ndarray, b: np.ndarray, min_std: float) -> float | None:
    """Signed amplitude ratio std(a)/std(b) on the rows where both are finite (sign of their correlation);
    None when b is not excited beyond ``min_std`` or there are fewer than 20 rows."""
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 20:
        return None
    a, b = a[ok] - a[ok].mean(), b[ok] - b[ok].mean()
    sb = float(np.sqrt(np.mean(b * b)))
    if not sb > min_std:
        return None
    sa = float(np.sqrt(np.mean(a * a)))
    return float(np.copysign(sa / sb, np.mean(a * b)))


def _ratio(a: np.ndarray, b: np.ndarray, min_abs: float) -> float | None:
    """Median of a / b on the rows where both are finite and |b| > ``min_abs``; None for fewer than 20 rows."""
    ok = np.isfinite(a) & np.isfinite(b) & (np.abs(b) > min_abs)
    if ok.sum() < 20:
        return None
    return float(np.median(a[ok] / b[ok]))


def _match(k: float, factors: Sequence[tuple[float, str]], low: float = 1 - _TOL, high: float = 1 + _TOL) -> str | None:
    """The first factor's text with ``low <= k / factor <= high``."""
    return next((text for f, text in factors if low <= k / f <= high), None)


def _mean_of(table: pd.DataFrame, cols: Sequence[str]) -> np.ndarray | None:
    have = [c for c in cols if c in table.columns and np.isfinite(table[c].to_numpy(dtype=float)).any()]
    if not have:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows stay NaN
        return np.nanmean(np.column_stack([table[c].to_numpy(dtype=float) for c in have]), axis=1)


def check_consistency(meas: Measurement, vehicle) -> None:
    """Refuse a log whose signals contradict each other by a unit factor or sign, before any simulation or fit.

    Checks (each when the signals are logged and excited; ``vehicle`` gives the rolling radius r, the wheelbase L
    and the gear ratios): vx against the wheel speeds x r (and the engine speed through the gear and final drive
    ratios when gear is logged), ax against d(vx)/dt, ay against vx * yaw_rate, yaw_rate against vx * steer / L
    (kinematic). Raises :class:`MeasurementError` in one line naming the signal and the likely unit, e.g.
    ``vx looks like km/h: 3.6x the wheel speeds x rolling radius``.
    """
    tb, src = meas.table, meas.source
    n_smooth = max(1, int(round(0.5 / meas.dt)))

    def col(c: str) -> np.ndarray | None:
        return (
            tb[c].to_numpy(dtype=float) if c in tb.columns and np.isfinite(tb[c].to_numpy(dtype=float)).any() else None
        )

    def fail(text: str) -> None:
        raise MeasurementError(f"{src}: {text}")

    r = float(vehicle.wheels.radius)
    vx = col("vx")
    wheels = _mean_of(tb, [f"wheel_speed_{w}" for w in ("fl", "fr", "rl", "rr")])
    v_wheels = None if wheels is None else wheels * r
    if vx is not None and v_wheels is not None:
        k = _ratio(vx, v_wheels, 2.0)
        if k is not None and not 0.67 <= k <= 1.5:
            what = f"{k:.3g}x the wheel speeds x rolling radius ({r:g} m)"
            likely = _match(k, [*_VX_SUSPECTS, (1 / r, "the wheel speeds look like m/s (already x the radius)")])
            fail(f"{likely or 'vx and the wheel speeds disagree'}: vx is {what}; expected vx in m/s and wheel "
                 "speeds in rad/s agreeing within slip")  # fmt: skip
    engine, gear = col("engine_speed"), col("gear")
    ice = getattr(vehicle, "ice", None)
    v_ref = v_wheels if v_wheels is not None else vx
    if ice is not None and engine is not None and gear is not None and v_ref is not None:
        ratios = np.asarray(ice.transmission.gear_ratios, dtype=float)
        g = np.where(np.isfinite(gear), np.round(gear), 0).astype(int)
        ok = (g >= 1) & (g <= ratios.size)
        turbine = np.full(g.shape, np.nan)
        turbine[ok] = v_ref[ok] / r * ratios[g[ok] - 1] * float(vehicle.driveline.final_drive_ratio)
        k = _ratio(engine, turbine, 5.0 / r * float(vehicle.driveline.final_drive_ratio))
        if k is not None and not 0.6 <= k <= 2.5:
            # the converter slips (engine above the turbine): up to 1.6x at a launch
            suspects = [(RPM, "engine_speed looks like rpm"), (DEG, "engine_speed looks like deg/s")]
            if v_wheels is None:  # the speed is vx's
                suspects += [(1 / KMH, "vx looks like km/h"), (1 / MPH, "vx looks like mph")]
            likely = _match(k, suspects, 0.85, 1.6)
            fail(f"{likely or 'engine_speed disagrees with the vehicle speed'}: engine_speed is {k:.3g}x the speed "
                 "through the logged gear and the final drive; expected rad/s")  # fmt: skip
    if vx is not None:
        vs = _smooth(vx, n_smooth)
        dvdt = np.gradient(vs, meas.dt)
        ax = col("ax")
        if ax is not None:
            k = _gain(_smooth(ax, n_smooth), dvdt, 0.3)
            if k is not None and not 0.6 <= k <= 1.7:
                likely = _match(k, [(1 / G, "ax looks like g"), (1 / KMH, "vx looks like km/h"),
                                    (1 / MPH, "vx looks like mph"), (-1.0, "ax has the opposite sign")])  # fmt: skip
                fail(f"{likely or 'ax disagrees with d(vx)/dt'}: ax is {k:.3g}x d(vx)/dt; expected ax in m/s^2 "
                     "(REP-103: positive forward) and vx in m/s")  # fmt: skip
        yaw_rate = col("yaw_rate")
        ay = col("ay")
        if yaw_rate is not None and ay is not None:
            k = _gain(_smooth(ay, n_smooth), _smooth(vx * yaw_rate, n_smooth), 0.3)
            if k is not None and not 0.6 <= k <= 1.7:
                likely = _match(k, _AY_SUSPECTS)
                fail(f"{likely or 'ay disagrees with vx * yaw_rate'}: ay is {k:.3g}x vx * yaw_rate; expected ay in "
                     "m/s^2 and yaw_rate in rad/s (REP-103: both positive to the left)")  # fmt: skip
        steer = col("steer")
        if yaw_rate is not None and steer is not None:
            kin = _smooth(vx * steer / float(vehicle.body.wheelbase), n_smooth)
            k = _gain(_smooth(yaw_rate, n_smooth), kin, 0.03)
            if k is not None and not 0.035 <= abs(k) <= 3.0:
                # understeer: the yaw rate is 0.3..1 of the kinematic one
                likely = _match(
                    abs(k), [(1 / DEG, "steer looks like deg"), (DEG, "yaw_rate looks like deg/s")], 0.3, 1.3
                )
                fail(f"{likely or 'steer disagrees with yaw_rate'}: yaw_rate is {k:.3g}x the kinematic vx * steer / "
                     "wheelbase; expected the road-wheel angle steer in rad and yaw_rate in rad/s")  # fmt: skip


def load_measurement(
    path: str | Path,
    *,
    rate_hz: float = DEFAULT_RATE_HZ,
    max_gap_s: float = DEFAULT_MAX_GAP_S,
    required_inputs: Sequence[str] = INPUT_SIGNALS,
) -> Measurement:
    """Load a measured CSV log (canonical names, ``t`` [s]) and resample it onto a ``rate_hz`` [Hz] grid.

    ``max_gap_s`` [s]: longest gap between two valid samples that is bridged by interpolation.
    ``required_inputs``: input signals that must be present. Raises :class:`MeasurementError`.
    """
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise MeasurementError(f"{source}: cannot read measured log: no such file")
    try:
        header = _check_csv_structure(path, source)
    except OSError as e:
        raise MeasurementError(f"{source}: cannot read measured log: {e}") from e
    except UnicodeDecodeError as e:
        raise MeasurementError(f"{source}: not a text CSV file: {e}") from e
    if "t" not in header:
        raise MeasurementError(f"{source}: missing time column 't' [s]; columns are {header}")
    raw, ignored = _read_columns(path, source, header)
    return measurement_from_table(
        raw, source, rate_hz=rate_hz, max_gap_s=max_gap_s, required_inputs=required_inputs, ignored_columns=ignored
    )


def _read_columns(path: Path, source: str, header: list[str]) -> tuple[pd.DataFrame, list[str]]:
    """The canonical columns of the CSV as float64 (other columns are not parsed, only named: they are ignored
    with a warning). Memory: 8 bytes per value of the canonical columns; a 5e6-row, 13-column log is ~0.5 GB.

    A value the fast float parser rejects sends the file through the text parser, whose error names the signal,
    the value and the row."""
    keep = [c for c in header if c in TABLE_COLUMNS]
    ignored = [c for c in header if c not in TABLE_COLUMNS]
    try:
        raw = pd.read_csv(
            path, usecols=lambda c: str(c).strip() in TABLE_COLUMNS, dtype=np.float64, encoding="utf-8-sig"
        )
        raw.columns = [str(c).strip() for c in raw.columns]
    except (ValueError, pd.errors.ParserError):
        try:
            text = pd.read_csv(path, usecols=lambda c: str(c).strip() in TABLE_COLUMNS, dtype=str, encoding="utf-8-sig")
        except (pd.errors.ParserError, pd.errors.EmptyDataError) as e:
            raise MeasurementError(f"{source}: not a readable CSV: {e}") from e
        text.columns = [str(c).strip() for c in text.columns]
        raw = _parse_numeric(text, source)
    return raw[keep], ignored
