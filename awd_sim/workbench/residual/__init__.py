"""Residual: the measured log (checks, sensor calibration, time alignment), its filtering, and the comparison
with a simulation (metrics, ISO 18571, thresholds)."""
