"""Default AWD controller (the ``awd_controller`` node's model): 2WD, 4WD, slip-based auto, or replayed pressure.

* 2wd: p_cmd = 0 (coupling open)
* 4wd: p_cmd = max_pressure (fully engaged, seed 000 §4)
* auto: p_cmd = clip(K (dw - deadband), 0, max_pressure), dw = front carrier - rear carrier speed [rad/s]
  (front wheels of the front-based car slipping more than the rear)
* pressure: p_cmd taken from the replayed input ``awd_pressure_cmd``

The control law is the kernel :func:`pressure_command` on an AWD_CONTROLLER_PARAMS record.
"""

from __future__ import annotations

from awd_sim.models.chassis import carrier_speeds
from awd_sim.models.compiled import kernel, make_dtype, record
from awd_sim.params import Scenario, Vehicle

__all__ = ["AWD_CONTROLLER_PARAMS", "MODES", "pressure_command", "AwdController"]

#: awd_mode -> the code the kernel switches on (any other mode runs the auto law, as before)
MODES = {"2wd": 0, "4wd": 1, "auto": 2, "pressure": 3}

AWD_CONTROLLER_PARAMS = make_dtype([
    ("mode", "i8"),  # MODES[awd_mode]
    ("max_pressure", "f8"),  # [Pa] the coupling's max_pressure (0 without a coupling)
    ("gain", "f8"),  # [Pa/(rad/s)] auto mode gain K
    ("deadband", "f8"),  # [rad/s] auto mode deadband
])  # fmt: skip


@kernel
def pressure_command(params, front: float, rear: float, replayed: float) -> float:
    """awd_pressure_cmd [Pa] for the carrier speeds ``front``, ``rear`` [rad/s] and the ``replayed`` command."""
    p = params[0]
    if p.mode == 0 or p.max_pressure == 0.0:
        return 0.0
    if p.mode == 1:
        return p.max_pressure
    if p.mode == 3:
        return replayed
    dw = front - rear
    return min(max(p.gain * (dw - p.deadband), 0.0), p.max_pressure)


class AwdController:
    def __init__(self, vehicle: Vehicle, scenario: Scenario):
        self.mode = scenario.awd_mode
        self.p_max = vehicle.coupling.max_pressure if vehicle.coupling else 0.0
        self.gain, self.deadband = scenario.awd_auto_gain, scenario.awd_auto_deadband
        params = record(AWD_CONTROLLER_PARAMS, mode=MODES.get(self.mode, MODES["auto"]), max_pressure=self.p_max,
                        gain=self.gain, deadband=self.deadband)  # fmt: skip
        self._p = params

    def outputs(self, wheel_speeds: tuple[float, float, float, float], replayed_cmd: float | None = None) -> float:
        """awd_pressure_cmd [Pa]."""
        replayed = float(replayed_cmd or 0.0) if self.mode == "pressure" else 0.0
        front, rear = carrier_speeds(wheel_speeds)
        return float(pressure_command(self._p, float(front), float(rear), replayed))
