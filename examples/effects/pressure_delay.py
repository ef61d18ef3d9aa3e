"""A transport delay and a first-order lag on the AWD pressure command, as a user's own signal-filter plug-in: the
whole effect is this file.

Name it in a vehicle file to use it (path relative to that file):

    effects:
      pressure_delay: {plugin: ../examples/effects/pressure_delay.py, enabled: true,
                       delay: 0.03, time_constant: 0.05}

The AWD coupling (the awd_module node, or the in-process loop) then sees the filtered command instead of the one
the controller published; the recorded awd_pressure_cmd stays as published, awd_pressure shows the effect.

Discretisation, per co-simulation step k of length dt (t_k = k dt, the command u_k held over [t_k, t_k+1)):

* delay: n = round(T_d / dt) whole steps (half a step rounds up), the delayed command d_k = u_{k-n}; commands
  before t = 0 count as 0 Pa (the system at rest); n must stay below BUFFER_STEPS (a ValueError otherwise);
* lag: tau dy/dt = d - y, solved exactly for d held over the step (zero-order hold):
  y_{k+1} = d_k + (y_k - d_k) exp(-dt / tau), y_0 = 0 Pa; the coupling is given y_{k+1}, the lag's value at
  the end of the step it acts over (tau = 0: no lag, y_{k+1} = d_k). For a step u = U from t = 0 and n = 0 the
  coupling sees U (1 - exp(-(t_k + dt) / tau)): the continuous response sampled one step ahead, so
  |filtered_k - U (1 - exp(-t_k / tau))| = U exp(-t_k / tau) (1 - exp(-dt / tau)) <= U dt / tau.
"""

import math

from awd_sim.effects import Effect, EffectParam

BUFFER_STEPS = 2048  # commands the delay line holds: up to 2047 steps (0.2 s at cosim_step >= 1e-4 s)


def pressure_delay(state, p, t, dt, value):
    """The pressure command [Pa] the coupling uses at t [s] (step dt [s]) for the published ``value`` [Pa]."""
    n = int(math.floor(p["delay"] / dt + 0.5))  # whole co-simulation steps of the transport delay
    if n >= BUFFER_STEPS:
        raise ValueError("pressure_delay: delay spans more co-simulation steps than BUFFER_STEPS - 1")
    state.commands[state.head] = value  # the ring holds u_k at head, u_{k-j} j places before it
    delayed = state.commands[(state.head - n + BUFFER_STEPS) % BUFFER_STEPS]
    state.head = (state.head + 1) % BUFFER_STEPS
    tau = p["time_constant"]
    if tau <= 0.0:
        state.lagged = delayed
    else:
        state.lagged = delayed + (state.lagged - delayed) * math.exp(-dt / tau)
    return state.lagged


EFFECT = Effect(
    name="pressure_delay",
    summary="The AWD coupling acts on the pressure command late and smoothed: a transport delay (rounded to whole "
    "co-simulation steps) and a first-order lag between the controller and the coupling (a user plug-in).",
    equation="coupling input over [t_k, t_k+1) = y(t_k+1), tau dy/dt = p_cmd(t - n dt) - y, n = round(T_d / dt)",
    signature="awd_pressure and awd_torque lag awd_pressure_cmd (the recorded command is unchanged); at a 4WD step "
    "the rear axle torque (drive_torque_rear) rises late and the front wheels slip briefly; the residual of "
    "awd_pressure looks like a delay in whole steps followed by an exponential rise.",
    params=(
        EffectParam("delay", "s", 0.0, 0.2, 0.0, "transport delay T_d, rounded to whole co-simulation steps"),
        EffectParam("time_constant", "s", 0.0, 0.5, 0.05, "first-order time constant tau (0: no lag)"),
    ),
    applies_to=("ice",),  # the vehicles with an AWD coupling
    signals=("awd_pressure", "awd_torque", "drive_torque_rear", "drive_torque_front"),
    primary="time_constant",  # smooth in its value; the delay moves in whole steps
    signal="awd_pressure_cmd",
    signal_filter=pressure_delay,
    filter_state=(
        ("commands", "f8", (BUFFER_STEPS,)),  # [Pa] ring of the last BUFFER_STEPS published commands
        ("head", "i8"),  # index where the next command goes
        ("lagged", "f8"),  # [Pa] the lag's output y_k
    ),
)
