"""A dragging rear driveline as a user's own shaft-torque plug-in: the whole effect is this file.

Name it in a vehicle file to use it (path relative to that file):

    effects:
      rear_driveline_drag: {plugin: ../examples/effects/rear_driveline_drag.py, enabled: true,
                            viscous: 0.8, coulomb: 15.0}

The chassis adds the torque to the rear differential carrier at every internal step (beside the powertrain's)
and books its work; the diagnosis considers it like a built-in effect.
"""

import math

from awd_sim.effects import Effect, EffectParam


def rear_driveline_drag(body, p):
    """T_rear = -(c omega_r + T_0 tanh(omega_r / 1 rad/s)) on the rear carrier; returns (T_front, T_rear)."""
    w = body.carrier_speed_rear
    return 0.0, -(p["viscous"] * w + p["coulomb"] * math.tanh(w / 1.0))


EFFECT = Effect(
    name="rear_driveline_drag",
    summary="Drag of a rear driveline that turns with the wheels (bearings, seals, an open coupling's oil shear).",
    equation="T_rear = -(c omega_r + T_0 tanh(omega_r / 1 rad/s)) at the rear differential carrier",
    signature="A decelerating force growing slowly with speed, present even with the coupling open: ax lower in "
    "coast-downs, more so at speed; like rolling resistance but acting through the rear wheels only.",
    params=(
        EffectParam("viscous", "N*m*s/rad", 0.0, 5.0, 0.0, "viscous drag c"),
        EffectParam("coulomb", "N*m", 0.0, 100.0, 0.0, "speed-independent drag T_0"),
    ),
    signals=("vx", "ax", "wheel_speed_rl", "wheel_speed_rr"),
    primary="coulomb",
    shaft_torque=rear_driveline_drag,
)
