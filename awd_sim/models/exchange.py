"""The co-simulation exchange predictor both sides of the powertrain / chassis interface share."""

from __future__ import annotations

from awd_sim.models.compiled import kernel

__all__ = ["predicted_acceleration"]


@kernel
def predicted_acceleration(count: int, older: float, old: float, current: float, dt: float) -> float:
    """Carrier acceleration [rad/s^2] both sides of the powertrain exchange extrapolate over the next step.

    ``older``, ``old``: the carrier speed [rad/s] two and one exchanges ago, of which ``count`` (0, 1, 2) exist.
    The central difference (current - older) / (2 dt) over the last three exchanges (the backward difference
    with two, 0 with one): it ignores a step-to-step alternation, so the predictor cannot feed a
    Nyquist-frequency mode. The powertrain evaluates its torque along omega_0 + a tau and the chassis applies
    the published slope D about that same path, T = T0 + D (omega - omega_0 - a tau): no extra signal."""
    if count >= 2:
        return (current - older) / (2.0 * dt)
    if count == 1:
        return (current - old) / dt
    return 0.0
