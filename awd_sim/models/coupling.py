"""Electro-hydraulic AWD coupling: hydraulics and clutch-pack capacity (seed 000 §3, eqs 13-16).

The seed writes diameters in mm and pressure in bar; here everything is SI (m, Pa, N, N*m).
The stick/slip of the pack itself (which torque it actually transmits) is solved in the driveline
(:mod:`awd_sim.models.chassis`), because it needs the inertias on both sides of the pack.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from awd_sim.params import Coupling, Vehicle

__all__ = [
    "effective_radius",
    "piston_force",
    "axial_force",
    "clutch_capacity",
    "HydraulicState",
    "AwdModule",
]


def effective_radius(d_out: float, d_in: float) -> float:
    """R_c = 2/3 (r_o^3 - r_i^3) / (r_o^2 - r_i^2) with r = D/2   [m]   (seed 000 eq 13).

    The seed prints eq 13 with the diameters D_out, D_in in place of the radii. Taken literally that
    gives the effective *diameter* (dimensionally a length, but twice the radius of a uniform-pressure
    annulus, int r dF / F). We use the radii, i.e. 1/3 (D_out^3 - D_in^3) / (D_out^2 - D_in^2), so the
    torque of eq 16 is the physical one; ``tests/test_coupling.py`` checks it against the integral.
    """
    return 1.0 / 3.0 * (d_out**3 - d_in**3) / (d_out**2 - d_in**2)


def piston_force(pressure: float, area: float) -> float:
    """F_piston = P A   [N]   (seed 000 eq 14; P in Pa, A in m^2)."""
    return pressure * area


def axial_force(f_piston: float, f_spring: float) -> float:
    """F_axial = F_piston - F_spring, never negative   [N]   (seed 000 eq 15)."""
    return max(0.0, f_piston - f_spring)


def clutch_capacity(pressure: float, p: Coupling, f_spring: float) -> float:
    """T_c = mu_c R_c F_axial n_c   [N*m]   (seed 000 eq 16): the pack's torque capacity at ``pressure`` [Pa]."""
    r_c = effective_radius(p.outer_diameter, p.inner_diameter)
    return p.friction_coefficient * r_c * axial_force(piston_force(pressure, p.piston_area), f_spring) * p.n_surfaces


@dataclass
class HydraulicState:
    """State of the coupling hydraulics."""

    pressure: float = 0.0  # actual piston pressure [Pa]
    delay_line: deque = field(default_factory=deque)  # commanded pressures waiting out the dead time [Pa]


class AwdModule:
    """Commanded pressure -> actual pressure -> torque capacity (the ``awd_module`` node's model).

    Effect ``hydraulic_lag``: tau dp/dt = p_cmd(t - T_d) - p, solved exactly for the zero-order-held
    command: with T_d = (n + f) dt (n whole steps, 0 <= f < 1), step k sees p_cmd[k-n-1] for its first f dt and
    p_cmd[k-n] for the rest, so any dead time is honoured, not rounded to whole steps. Off: p = p_cmd.
    Effect ``clutch_return_spring``: F_spring subtracted in eq 15. Off: F_spring = 0.
    """

    def __init__(self, vehicle: Vehicle, cosim_step: float):
        if vehicle.coupling is None:
            raise ValueError(f"{vehicle.source}: vehicle {vehicle.name!r} has no AWD coupling")
        self.p = vehicle.coupling
        self.dt = cosim_step
        self.lag = vehicle.on("hydraulic_lag")
        self.tau = vehicle.value("hydraulic_lag", "time_constant")
        delay_steps = vehicle.value("hydraulic_lag", "dead_time") / cosim_step if self.lag else 0.0
        self.n_delay = int(math.floor(delay_steps + 1e-9))
        self.frac = max(delay_steps - self.n_delay, 0.0) if delay_steps - self.n_delay > 1e-9 else 0.0
        self.f_spring = (
            vehicle.value("clutch_return_spring", "preload_force") if vehicle.on("clutch_return_spring") else 0.0
        )
        # first-order lag factors over the two parts of a step (exact for a piecewise-constant input)
        self.decay_first = math.exp(-self.frac * cosim_step / self.tau)
        self.decay_rest = math.exp(-(1.0 - self.frac) * cosim_step / self.tau)
        self.state = HydraulicState(delay_line=deque([0.0] * (self.n_delay + 1)))

    def outputs(self) -> dict[str, float]:
        """Signals at the current time: ``awd_pressure`` [Pa], ``awd_capacity`` [N*m at the rear carrier]."""
        p = self.state.pressure
        return {"awd_pressure": p, "awd_capacity": clutch_capacity(p, self.p, self.f_spring) * self.p.rear_drive_ratio}

    def step(self, awd_pressure_cmd: float) -> None:
        """Advance one co-simulation step with the command held constant over it."""
        cmd = min(max(awd_pressure_cmd, 0.0), self.p.max_pressure * 1.5)
        st = self.state
        if not self.lag:
            st.pressure = cmd
            return
        line = st.delay_line  # line[0] = p_cmd[k-n-1], line[-1] = p_cmd[k-1]; append p_cmd[k]
        line.append(cmd)
        older, current = line[0], line[1]  # p_cmd[k-n-1], p_cmd[k-n]
        line.popleft()
        p = st.pressure
        if self.frac > 0.0:
            p = older + (p - older) * self.decay_first
        st.pressure = current + (p - current) * self.decay_rest
