"""Validation workbench, comparison half: measured log vs simulated table (no ROS imports).

Typical use::

    meas = load_measurement("log.csv")                 # checks, masks, resamples to 100 Hz
    result = compare(meas, sim_table, time_offset="auto")
    write_report(result, "out/report")                 # awd_sim.workbench.reporting.report (imports matplotlib, Agg)

The names below are imported on first use (PEP 562), so importing a light submodule (the CLI's parser,
awd_sim.workbench.commands) does not import scipy.signal through the ISO 18571 metrics.
"""

from __future__ import annotations

import importlib
from typing import Any

#: public name -> the submodule that defines it
_WHERE = {
    "CompareResult": "residual.compare",
    "SignalResult": "residual.compare",
    "compare": "residual.compare",
    "IsoParams": "residual.iso18571",
    "IsoRating": "residual.iso18571",
    "iso18571": "residual.iso18571",
    "Measurement": "residual.measurement",
    "MeasurementError": "residual.measurement",
    "MeasurementWarning": "residual.measurement",
    "load_measurement": "residual.measurement",
    "SignalMetrics": "residual.metrics",
    "signal_metrics": "residual.metrics",
    "Thresholds": "residual.thresholds",
    "ThresholdsError": "residual.thresholds",
    "load_thresholds": "residual.thresholds",
    "apply_time_offset": "residual.time_offset",
    "estimate_time_offset": "residual.time_offset",
    "failing_windows": "reporting.where",
    "regime_breakdown": "reporting.where",
}

__all__ = list(_WHERE)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_WHERE))
