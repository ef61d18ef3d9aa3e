"""Electro-hydraulic AWD coupling: hydraulics and clutch-pack capacity (seed 000 §3, eqs 13-16).

The seed writes diameters in mm and pressure in bar; here everything is SI (m, Pa, N, N*m).
The stick/slip of the pack itself (which torque it actually transmits) is solved in the driveline
(:mod:`awd_sim.models.chassis`), because it needs the inertias on both sides of the pack.
The per-step arithmetic (eqs 14-16 and the hydraulic lag with its dead-time delay line) is compiled kernels on
a COUPLING_PARAMS and a COUPLING_STATE record; eq 13 is geometry, evaluated once per model.
"""

from __future__ import annotations

import math

from awd_sim.models.compiled import fields_of, kernel, make_dtype, record
from awd_sim.params import Coupling, Vehicle

__all__ = [
    "effective_radius",
    "piston_force",
    "axial_force",
    "capacity",
    "clutch_capacity",
    "COUPLING_PARAMS",
    "COUPLING_STATE",
    "AwdModule",
]

MAX_DELAY = 2048  # commanded pressures the delay line holds: dead_time <= 0.2 s at cosim_step >= 1e-4 s

#: parameters of the coupling model (built once from the Vehicle and the co-simulation step)
COUPLING_PARAMS = make_dtype([
    ("lag", "b1"),  # effect hydraulic_lag (else p = p_cmd)
    ("n_delay", "i8"),  # whole co-simulation steps n of the dead time T_d = (n + frac) dt
    ("frac", "f8"),  # fractional part f of the dead time, 0 <= f < 1
    ("decay_first", "f8"),  # exp(-f dt / tau): lag factor over the first part of a step
    ("decay_rest", "f8"),  # exp(-(1 - f) dt / tau): over the rest
    ("max_command", "f8"),  # [Pa] commands are clipped to [0, 1.5 max_pressure]
    ("friction_coefficient", "f8"),  # mu_c
    ("effective_radius", "f8"),  # R_c [m] (eq 13)
    ("piston_area", "f8"),  # A [m^2]
    ("spring_force", "f8"),  # F_spring [N] (effect clutch_return_spring, else 0)
    ("n_surfaces", "f8"),  # n_c
    ("rear_drive_ratio", "f8"),  # pack (propshaft) -> rear carrier
])  # fmt: skip

#: state of the coupling hydraulics
COUPLING_STATE = make_dtype([
    ("pressure", "f8"),  # actual piston pressure [Pa]
    ("delay_line", "f8", (MAX_DELAY,)),  # ring of the last n_delay + 1 commanded pressures [Pa]
    ("delay_head", "i8"),  # index of the oldest of them, p_cmd[k-n-1]
])  # fmt: skip


def effective_radius(d_out: float, d_in: float) -> float:
    """R_c = 2/3 (r_o^3 - r_i^3) / (r_o^2 - r_i^2) with r = D/2   [m]   (seed 000 eq 13).

    The seed prints eq 13 with the diameters D_out, D_in in place of the radii. Taken literally that
    gives the effective *diameter* (dimensionally a length, but twice the radius of a uniform-pressure
    annulus, int r dF / F). We use the radii, i.e. 1/3 (D_out^3 - D_in^3) / (D_out^2 - D_in^2), so the
    torque of eq 16 is the physical one; ``tests/test_coupling.py`` checks it against the integral.
    Geometry, not per step: evaluated once per model (COUPLING_PARAMS.effective_radius).
    """
    return 1.0 / 3.0 * (d_out**3 - d_in**3) / (d_out**2 - d_in**2)


@kernel
def piston_force(pressure: float, area: float) -> float:
    """F_piston = P A   [N]   (seed 000 eq 14; P in Pa, A in m^2)."""
    return pressure * area


@kernel
def axial_force(f_piston: float, f_spring: float) -> float:
    """F_axial = F_piston - F_spring, never negative   [N]   (seed 000 eq 15)."""
    return max(0.0, f_piston - f_spring)


@kernel
def capacity(pressure, mu, r_c, area, f_spring, n_surfaces):
    """T_c = mu_c R_c F_axial n_c   [N*m]   (seed 000 eq 16): the pack's torque capacity at ``pressure`` [Pa]."""
    return mu * r_c * axial_force(piston_force(pressure, area), f_spring) * n_surfaces


def clutch_capacity(pressure: float, p: Coupling, f_spring: float) -> float:
    """T_c [N*m] (seed 000 eq 16, :func:`capacity`) of the coupling ``p`` at ``pressure`` [Pa]."""
    r_c = effective_radius(p.outer_diameter, p.inner_diameter)
    return float(capacity(float(pressure), p.friction_coefficient, r_c, p.piston_area, float(f_spring),
                          float(p.n_surfaces)))  # fmt: skip


@kernel
def _outputs(params, state):
    """(actual pressure [Pa], capacity at the rear carrier [N*m])."""
    p, s = params[0], state[0]
    t_c = capacity(s.pressure, p.friction_coefficient, p.effective_radius, p.piston_area, p.spring_force,
                   p.n_surfaces)  # fmt: skip
    return s.pressure, t_c * p.rear_drive_ratio


@kernel
def _step(params, state, pressure_cmd):
    """One co-simulation step with the command held: tau dp/dt = p_cmd(t - T_d) - p, exact for the held command."""
    p, s = params[0], state[0]
    cmd = min(max(pressure_cmd, 0.0), p.max_command)
    if not p.lag:
        s.pressure = cmd
        return
    # the ring (size n + 1, n = n_delay) holds p_cmd[k-n-1] .. p_cmd[k-1], the oldest at delay_head; p_cmd[k]
    # takes the oldest's place
    size = p.n_delay + 1
    older = s.delay_line[s.delay_head]  # p_cmd[k-n-1]
    current = s.delay_line[(s.delay_head + 1) % size] if size > 1 else cmd  # p_cmd[k-n]
    s.delay_line[s.delay_head] = cmd
    s.delay_head = (s.delay_head + 1) % size
    pr = s.pressure
    if p.frac > 0.0:
        pr = older + (pr - older) * p.decay_first
    s.pressure = current + (pr - current) * p.decay_rest


class AwdModule:
    """Commanded pressure -> actual pressure -> torque capacity (the ``awd_module`` node's model).

    Effect ``hydraulic_lag``: tau dp/dt = p_cmd(t - T_d) - p, solved exactly for the zero-order-held
    command: with T_d = (n + f) dt (n whole steps, 0 <= f < 1), step k sees p_cmd[k-n-1] for its first f dt and
    p_cmd[k-n] for the rest, so any dead time is honoured, not rounded to whole steps. Off: p = p_cmd.
    Effect ``clutch_return_spring``: F_spring subtracted in eq 15. Off: F_spring = 0.
    ``state`` is the attribute view of the COUPLING_STATE record.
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
        if self.n_delay + 1 > MAX_DELAY:
            raise ValueError(f"{vehicle.source}: hydraulic_lag dead_time spans {self.n_delay} steps of "
                             f"{cosim_step} s, the compiled delay line holds {MAX_DELAY - 1}")  # fmt: skip
        self.frac = max(delay_steps - self.n_delay, 0.0) if delay_steps - self.n_delay > 1e-9 else 0.0
        self.f_spring = (
            vehicle.value("clutch_return_spring", "preload_force") if vehicle.on("clutch_return_spring") else 0.0
        )
        # first-order lag factors over the two parts of a step (exact for a piecewise-constant input)
        self.decay_first = math.exp(-self.frac * cosim_step / self.tau)
        self.decay_rest = math.exp(-(1.0 - self.frac) * cosim_step / self.tau)
        p = self.p
        self._p = (record(
            COUPLING_PARAMS, lag=self.lag, n_delay=self.n_delay, frac=self.frac, decay_first=self.decay_first,
            decay_rest=self.decay_rest, max_command=p.max_pressure * 1.5, friction_coefficient=p.friction_coefficient,
            effective_radius=effective_radius(p.outer_diameter, p.inner_diameter), piston_area=p.piston_area,
            spring_force=self.f_spring, n_surfaces=p.n_surfaces, rear_drive_ratio=p.rear_drive_ratio,
        ))  # fmt: skip
        self._s = record(COUPLING_STATE)
        self.state = fields_of(self._s)

    def start(self, pressure: float) -> None:
        """Start from a piston ``pressure`` [Pa] held in steady state: the dead-time line holds it as the commands
        of the steps before t = 0 (what a log's first sample says; its earlier commands are unknown)."""
        self.state.pressure = float(pressure)
        self._s[0]["delay_line"][:] = float(pressure)

    def outputs(self) -> dict[str, float]:
        """Signals at the current time: ``awd_pressure`` [Pa], ``awd_capacity`` [N*m at the rear carrier]."""
        pressure, cap = _outputs(self._p, self._s)
        return {"awd_pressure": float(pressure), "awd_capacity": float(cap)}

    def step(self, awd_pressure_cmd: float) -> None:
        """Advance one co-simulation step with the command held constant over it."""
        _step(self._p, self._s, float(awd_pressure_cmd))
