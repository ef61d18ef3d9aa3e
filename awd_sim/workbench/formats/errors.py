"""Errors of the log formats package: a subclass of MeasurementError, so every workbench command reports them
as bad input (one line naming the file, key or signal and what was expected; exit code 2)."""

from __future__ import annotations

from awd_sim.workbench.residual.measurement import MeasurementError

__all__ = ["FormatError"]


class FormatError(MeasurementError):
    """A channel map, a raw log (CAN, MDF) or a DBC cannot be used; the message names the file and the key,
    channel or signal, and what was expected."""
