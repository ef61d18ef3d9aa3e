"""Channel map: which logged channel (or expression of channels) is which canonical signal, in which unit.

A YAML file (the format, with the RAV4 map as the example, is in docs/REAL_LOG.md)::

    dbc: [extra.dbc]                # optional, DBC files relative to this file (beside the --dbc ones)
    can: {channel: can0}            # optional, only frames of this bus interface
    time_base: {rate_hz: 50, span: overlap, max_gap_s: 0.25, t0: first}
    signals:
      vx:    {expr: "mean(WHEEL_SPEEDS.WHEEL_SPEED_FL, WHEEL_SPEEDS.WHEEL_SPEED_FR)", unit: km/h}
      steer: {channel: STEER_ANGLE_SENSOR.STEER_ANGLE, unit: deg, scale: 1/16.88}
      ax:    {channel: KINEMATICS.ACCEL_X, unit: m/s^2, scale: -1}
      brake: {channel: BRAKE_MODULE.BRAKE_PRESSED, unit: "1", interpolation: previous}

Per signal (the key is a canonical table signal of msg_conventions/signals.yaml): ``channel`` (an MDF channel
name or a DBC ``MESSAGE.SIGNAL``, taken literally) or ``expr`` (awd_sim.workbench.formats.expr); ``unit`` of the
channel(s), a pint unit (default: the unit the DBC or MDF file declares); ``scale`` and ``offset``, pint quantities
(defaults 1 and 0): ``SI value = (value [unit] * scale + offset) in the signal's SI unit`` (awd_sim.workbench.formats.
units); ``interpolation`` ``linear`` (default) or ``previous``. ``time_base`` (awd_sim.workbench.formats.align):
``rate_hz`` a number or ``fastest`` (default), ``span`` ``overlap`` (default) or ``union``, ``max_gap_s`` (default
0.25 s, the longest gap bridged), ``t0`` ``first`` (default: t = k dt, 0 at the first grid point) or ``log`` (the log's
own time).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from awd_sim.conventions import TABLE_COLUMNS, conventions
from awd_sim.workbench.formats.align import INTERPOLATIONS, SPANS
from awd_sim.workbench.formats.errors import FormatError
from awd_sim.workbench.formats.expr import Expression, ExpressionError, parse_expression
from awd_sim.workbench.formats.units import UnitProblem, linear_conversion, quantity

__all__ = ["SignalMap", "ChannelMap", "load_channel_map", "identity_map"]

_TOP_KEYS = {"version", "description", "dbc", "can", "time_base", "signals"}
_SIGNAL_KEYS = {"channel", "expr", "unit", "scale", "offset", "interpolation", "comment"}
_TIME_KEYS = {"rate_hz", "span", "max_gap_s", "t0"}


@dataclass(frozen=True)
class SignalMap:
    """One canonical signal's source: the expression of channels, their unit, scale, offset, interpolation."""

    name: str
    expr: Expression
    unit: str | None
    scale: Any
    offset: Any
    interpolation: str = "linear"
    default_unit: str | None = None

    def conversion(self, source_unit: str | None, where: str) -> tuple[float, float]:
        """``(a, b)``: SI value = a * logged value + b; ``source_unit`` the unit the log declares (or None)."""
        unit = next((u for u in (self.unit, source_unit, self.default_unit) if u is not None), None)
        if unit is None:
            raise FormatError(f"{where}: signals.{self.name}: no 'unit:' and the log declares none; expected one")
        target = conventions().signals[self.name].unit
        try:
            return linear_conversion(unit, self.scale, self.offset, target, f"{where}: signals.{self.name}")
        except UnitProblem as e:
            raise FormatError(str(e)) from None


@dataclass(frozen=True)
class ChannelMap:
    """A parsed channel map (module doc); ``source`` is its file (named in every error)."""

    source: str
    signals: dict[str, SignalMap]
    rate_hz: float | str = "fastest"
    span: str = "overlap"
    max_gap_s: float = 0.25
    t0: str = "first"
    dbc: tuple[Path, ...] = ()
    can_channel: str | None = None
    identity: bool = False

    def channels(self) -> tuple[str, ...]:
        """Every channel the map reads, in order of first use."""
        out: list[str] = []
        for s in self.signals.values():
            out += [n for n in s.expr.names if n not in out]
        return tuple(out)

    def steer_ratio(self) -> float | None:
        """1 / scale of ``steer`` when it is a plain number (a steering-wheel angle divided by the ratio)."""
        s = self.signals.get("steer")
        if s is None or not s.scale.dimensionless or float(s.scale.to("").magnitude) in (0.0, 1.0):
            return None
        return 1.0 / float(s.scale.to("").magnitude)


def _fail(where: str, text: str) -> FormatError:
    return FormatError(f"{where}: {text}")


def _mapping(raw: Any, where: str, keys: set[str], what: str) -> dict:
    if not isinstance(raw, dict):
        raise _fail(where, f"{what} must be a mapping, got {type(raw).__name__}")
    unknown = sorted(set(raw) - keys)
    if unknown:
        raise _fail(where, f"{what}: unknown key(s) {unknown}; expected some of {sorted(keys)}")
    return raw


def _signal(name: str, raw: Any, where: str) -> SignalMap:
    key = f"signals.{name}"
    if name not in TABLE_COLUMNS or name == "t":
        raise _fail(where, f"{key}: not a canonical table signal; expected one of {list(TABLE_COLUMNS[1:])}")
    raw = _mapping(raw, where, _SIGNAL_KEYS, key)
    if ("channel" in raw) == ("expr" in raw):
        raise _fail(where, f"{key}: expected exactly one of 'channel:' (a channel name) or 'expr:' (an expression)")
    try:
        expr = parse_expression(f"`{raw['channel']}`") if "channel" in raw else parse_expression(str(raw["expr"]))
    except ExpressionError as e:
        raise _fail(where, f"{key}.expr: {e}") from None
    interp = raw.get("interpolation", "linear")
    if interp not in INTERPOLATIONS:
        raise _fail(where, f"{key}.interpolation: {interp!r}; expected one of {list(INTERPOLATIONS)}")
    try:
        scale = quantity(raw.get("scale", 1.0), f"{where}: {key}.scale")
        offset = quantity(raw.get("offset", 0.0), f"{where}: {key}.offset")
        unit = None if raw.get("unit") is None else str(raw["unit"])
        sig = SignalMap(name, expr, unit, scale, offset, interp)
        if unit is not None:
            sig.conversion(None, where)  # checks the dimensions now, not after reading the log
    except UnitProblem as e:
        raise FormatError(str(e)) from None
    return sig


def _time_base(raw: Any, where: str) -> dict[str, Any]:
    tb = _mapping(raw or {}, where, _TIME_KEYS, "time_base")
    rate = tb.get("rate_hz", "fastest")
    if rate != "fastest" and not (isinstance(rate, int | float) and not isinstance(rate, bool) and rate > 0):
        raise _fail(where, f"time_base.rate_hz: {rate!r}; expected a rate > 0 [Hz] or 'fastest'")
    gap = tb.get("max_gap_s", 0.25)
    if not (isinstance(gap, int | float) and not isinstance(gap, bool) and gap >= 0):
        raise _fail(where, f"time_base.max_gap_s: {gap!r}; expected a number of seconds >= 0")
    span, t0 = tb.get("span", "overlap"), tb.get("t0", "first")
    if span not in SPANS:
        raise _fail(where, f"time_base.span: {span!r}; expected one of {list(SPANS)}")
    if t0 not in ("first", "log"):
        raise _fail(where, f"time_base.t0: {t0!r}; expected 'first' or 'log'")
    return {"rate_hz": rate if rate == "fastest" else float(rate), "span": span, "max_gap_s": float(gap), "t0": t0}


def load_channel_map(path: str | Path) -> ChannelMap:
    """Read and check a channel map file (module doc); :class:`FormatError` names the file and the key."""
    p = Path(path)
    where = str(p)
    try:
        raw = yaml.safe_load(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise _fail(where, "no such channel map file; expected a YAML file (docs/REAL_LOG.md)") from None
    except (OSError, UnicodeDecodeError) as e:
        raise _fail(where, f"cannot read the channel map ({e}); expected a YAML text file") from None
    except yaml.YAMLError as e:
        raise _fail(where, f"not valid YAML ({str(e).splitlines()[0]})") from None
    raw = _mapping(raw, where, _TOP_KEYS, "the channel map")
    sigs = raw.get("signals")
    if not sigs or not isinstance(sigs, dict):
        raise _fail(where, "no 'signals:' mapping; expected canonical signal -> {channel|expr, unit, ...}")
    signals = {name: _signal(name, spec, where) for name, spec in sigs.items()}
    dbc = raw.get("dbc") or []
    if isinstance(dbc, str) or not isinstance(dbc, list):
        dbc = [dbc]
    can = _mapping(raw.get("can") or {}, where, {"channel"}, "can")
    return ChannelMap(
        source=where,
        signals=signals,
        dbc=tuple((p.parent / str(d)).resolve() for d in dbc),
        can_channel=None if can.get("channel") is None else str(can["channel"]),
        **_time_base(raw.get("time_base"), where),
    )


def identity_map(names: Sequence[str], source: str) -> ChannelMap:
    """The map of a log whose channels already carry canonical names (e.g. written by ``awd-sim export --mf4``):
    each such signal from its own channel, in the unit the log declares (SI when it declares none)."""
    signals = {}
    for n in names:
        if n in TABLE_COLUMNS and n != "t":
            one = quantity(1.0, n)
            unit = conventions().signals[n].unit
            signals[n] = SignalMap(n, parse_expression(f"`{n}`"), None, one, 0 * one, default_unit=unit)
    if not signals:
        raise FormatError(f"{source}: no channel has a canonical signal name; give a channel map (--channels MAP)")
    return ChannelMap(source=source, signals=signals, span="union", t0="log", identity=True)
