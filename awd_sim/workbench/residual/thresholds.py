"""Pass/fail thresholds of the comparison, loaded from ``params/compare_thresholds.yaml``.

File layout: ``required`` (output signals a comparison cannot pass without), ``default`` (checks for every
output signal), ``signals`` (per-signal overrides, keys must be canonical output signal names), ``windows``
(failing-window detection) and ``iso18571`` (ISO parameters).
Every key is validated; a bad key or value raises :class:`ThresholdsError` naming the file and the key.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from awd_sim.conventions import OUTPUT_SIGNALS, data_dir
from awd_sim.workbench.residual.iso18571 import IsoParams
from awd_sim.yamlfile import load_yaml

__all__ = ["SignalThresholds", "WindowParams", "Thresholds", "ThresholdsError", "load_thresholds"]


class ThresholdsError(ValueError):
    """Bad thresholds file; the message names the file and the key."""


@dataclass(frozen=True)
class SignalThresholds:
    """Checks for one signal; ``None`` disables a check (units: see the YAML file header).

    ``noise_k``: with a measurable noise floor sigma_n (awd_sim.workbench.residual.metrics.noise_floor) the signal
    passes iff RMSE(sim - meas) <= noise_k * sigma_n and the other checks are reported but not decisive; ``None``: the
    other checks always decide. ``excitation_k``: a signal whose measured standard deviation is below
    excitation_k * sigma_n is "not excited" (its correlation-type metrics are not judged)."""

    noise_k: float | None = 3.0
    excitation_k: float = 3.0
    r_min: float | None = None
    nrmse_max: float | None = 0.10
    fit_percent_min: float | None = None
    iso_min: float | None = 0.58
    max_abs_error_max: float | None = None
    bias_abs_max: float | None = None
    flat_abs_tol: float = 1.0e-6
    corridor_frac: float = 0.10


@dataclass(frozen=True)
class WindowParams:
    """Failing-window detection: merge windows closer than ``merge_gap_s`` [s], drop shorter than ``min_duration_s``;
    a residual outside its corridor over more than ``whole_log_fraction`` of the log because of a log-wide offset has
    its windows found about its median (awd_sim.workbench.reporting.where.corridor_windows)."""

    merge_gap_s: float = 0.2
    min_duration_s: float = 0.1
    whole_log_fraction: float = 0.5


@dataclass(frozen=True)
class Thresholds:
    default: SignalThresholds = SignalThresholds()
    signals: dict[str, SignalThresholds] = field(default_factory=dict)
    required: tuple[str, ...] = ("vx",)
    windows: WindowParams = WindowParams()
    iso: IsoParams = IsoParams()
    source: str = "<defaults>"

    def for_signal(self, name: str) -> SignalThresholds:
        return self.signals.get(name, self.default)


def _number(v: Any, where: str, allow_none: bool, integer: bool = False) -> Any:
    if v is None and allow_none:
        return None
    if isinstance(v, bool) or not isinstance(v, int | float) or (integer and not isinstance(v, int)):
        kind = "an integer" if integer else "a number"
        raise ThresholdsError(f"{where}: expected {kind}{' or null' if allow_none else ''}, got {v!r}")
    return v


def _build(cls: type, raw: Any, base: Any, where: str) -> Any:
    if raw is None:
        return base
    if not isinstance(raw, Mapping):
        raise ThresholdsError(f"{where}: expected a mapping, got {raw!r}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    values = {}
    for k, v in raw.items():
        if k not in fields:
            raise ThresholdsError(f"{where}: unknown key {k!r}; expected one of {sorted(fields)}")
        f = fields[k]
        allow_none = "None" in str(f.type)
        values[k] = _number(v, f"{where}.{k}", allow_none, integer=f.type.startswith("int"))
    return dataclasses.replace(base, **values)


def thresholds_from_mapping(raw: Mapping[str, Any], source: str = "<mapping>") -> Thresholds:
    """Validate a parsed thresholds mapping (same layout as the YAML file)."""
    if not isinstance(raw, Mapping):
        raise ThresholdsError(f"{source}: expected a mapping at the top level")
    top = {"version", "required", "default", "signals", "windows", "iso18571"}
    for k in raw:
        if k not in top:
            raise ThresholdsError(f"{source}: unknown top-level key {k!r}; expected one of {sorted(top)}")
    default = _build(SignalThresholds, raw.get("default"), SignalThresholds(), f"{source}: default")
    per = {}
    sigs = raw.get("signals") or {}
    if not isinstance(sigs, Mapping):
        raise ThresholdsError(f"{source}: signals: expected a mapping of output signal name -> checks")
    for name, checks in sigs.items():
        if name not in OUTPUT_SIGNALS:
            raise ThresholdsError(
                f"{source}: signals: unknown signal {name!r}; expected an output signal of "
                f"msg_conventions/signals.yaml: {list(OUTPUT_SIGNALS)}"
            )
        per[name] = _build(SignalThresholds, checks, default, f"{source}: signals.{name}")
    windows = _build(WindowParams, raw.get("windows"), WindowParams(), f"{source}: windows")
    if not 0.0 <= windows.whole_log_fraction <= 1.0:
        got = windows.whole_log_fraction
        raise ThresholdsError(f"{source}: windows.whole_log_fraction: expected a fraction 0 .. 1, got {got}")
    iso = _build(IsoParams, raw.get("iso18571"), IsoParams(), f"{source}: iso18571")
    required = raw.get("required", list(Thresholds.required))
    if not isinstance(required, list) or any(r not in OUTPUT_SIGNALS for r in required):
        raise ThresholdsError(
            f"{source}: required: expected a list of output signal names of msg_conventions/signals.yaml "
            f"({list(OUTPUT_SIGNALS)}), got {required!r}"
        )
    return Thresholds(default=default, signals=per, required=tuple(required), windows=windows, iso=iso, source=source)


def load_thresholds(path: str | Path | None = None) -> Thresholds:
    """Load thresholds from ``path`` (default ``params/compare_thresholds.yaml``)."""
    file = Path(path) if path is not None else data_dir("params") / "compare_thresholds.yaml"
    raw = load_yaml(file, "a compare thresholds file (YAML, layout of params/compare_thresholds.yaml)", ThresholdsError)
    return thresholds_from_mapping(raw or {}, str(file))
