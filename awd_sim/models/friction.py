"""The one friction element (stick/slip), used by the AWD clutch pack and the brakes.

A friction element joins two bodies whose relative speed (slip) s [rad/s] it opposes with a torque
T [N*m] of at most its capacity T_cap. Over one step h of the semi-implicit (speeds-first) integrator the
slip obeys

    s_new = s + h (T_free - T) / J_eff

with J_eff [kg*m^2] the effective inertia of the relative motion and T_free [N*m] the torque that keeps
s constant (what the pack has to carry when locked). The element is solved implicitly:

    T_hold = T_free + J_eff s / h          (the torque that brings the slip to zero at the end of the step)
    T      = clip(T_hold, -T_cap, T_cap)

so |T| <= T_cap always; the element sticks (s_new = 0 exactly) whenever it can, i.e. it locks only on a
real zero crossing of the slip within the step or when |T_free| <= T_cap at zero slip; at break-away
T takes the sign of T_free (the slip develops that way), never the sign of a round-off slip.
The torque is constant over the step and the speeds change linearly, so the work the element takes out
of the relative motion is exactly T h (s + s_new) / 2 (booked by the caller), and T s_new >= 0 always.
"""

from __future__ import annotations

from awd_sim.models.compiled import kernel

__all__ = ["friction_torque", "stuck"]


@kernel
def friction_torque(t_free: float, slip: float, j_eff: float, h: float, capacity: float) -> float:
    """T = clip(T_free + J_eff s / h, -T_cap, T_cap) [N*m]; 0 for T_cap <= 0 (element open)."""
    if capacity <= 0.0:
        return 0.0
    t_hold = t_free + j_eff * slip / h
    return max(-capacity, min(capacity, t_hold))


@kernel
def stuck(t_free: float, slip: float, j_eff: float, h: float, capacity: float) -> bool:
    """True when the element sticks over this step (|T_hold| <= T_cap > 0): the slip ends at zero."""
    return capacity > 0.0 and abs(t_free + j_eff * slip / h) <= capacity
