"""Validation workbench, comparison half: measured log vs simulated table (no ROS imports).

Typical use::

    meas = load_measurement("log.csv")                 # checks, masks, resamples to 100 Hz
    result = compare(meas, sim_table, time_offset="auto")
    write_report(result, "out/report")                 # awd_sim.workbench.report (imports matplotlib, Agg)

The names below are imported on first use (PEP 562), so importing a light submodule (the CLI's parser,
awd_sim.workbench.commands) does not import scipy.signal through the ISO 18571 metrics.
"""

from __future__ import annotations

import importlib
from typing import Any

#: public name -> the submodule that defines it
_WHERE = {
    "CompareResult": "compare",
    "SignalResult": "compare",
    "compare": "compare",
    "IsoParams": "iso18571",
    "IsoRating": "iso18571",
    "iso18571": "iso18571",
    "Measurement": "measurement",
    "MeasurementError": "measurement",
    "MeasurementWarning": "measurement",
    "load_measurement": "measurement",
    "SignalMetrics": "metrics",
    "signal_metrics": "metrics",
    "Thresholds": "thresholds",
    "ThresholdsError": "thresholds",
    "load_thresholds": "thresholds",
    "apply_time_offset": "time_offset",
    "estimate_time_offset": "time_offset",
    "failing_windows": "where",
    "regime_breakdown": "where",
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
