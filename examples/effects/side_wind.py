"""A steady side wind as a user's own effect plug-in: the whole effect is this file.

Name it in a vehicle file to use it (path relative to that file):

    effects:
      side_wind: {plugin: ../examples/effects/side_wind.py, enabled: true, force: 300.0, lever_arm: 0.8}

The chassis adds the wrench below at every internal step and books its work; the diagnosis considers it
like a built-in effect (switched on, its parameters fitted).
"""

from awd_sim.effects import Effect, EffectParam


def side_wind(body, p):
    """F_y = F (positive to the left, REP-103) acting l ahead of the CG: M_z = l F. Returns (F_x, F_y, M_z)."""
    return 0.0, p["force"], p["lever_arm"] * p["force"]


EFFECT = Effect(
    name="side_wind",
    summary="A steady lateral force on the body from a side wind (a user plug-in).",
    equation="F_y = F, M_z = l F (body frame at the CG)",
    signature="On a straight run the car needs a steady steer to hold its line; without it ay, vy and yaw_rate "
    "are offset and y drifts quadratically; in a slalom the left and right peaks of ay differ.",
    params=(
        EffectParam("force", "N", -3000.0, 3000.0, 0.0, "side force F, positive to the left"),
        EffectParam("lever_arm", "m", -2.0, 2.0, 0.0, "point of action ahead of the CG, l"),
    ),
    signals=("ay", "vy", "yaw_rate", "y", "yaw"),
    primary="force",
    wrench=side_wind,
)
