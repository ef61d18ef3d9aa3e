"""The component models as blocks of :mod:`awd_sim.models.interconnect`: the calls each node makes, once.

A block wraps one component model (built by ``awd_sim.simulation.build_components``, or by a replay) with the
signal filters its node applies, and exposes the two calls of every exchange t_k: ``output(t, u)`` (the model's
outputs at t_k; the dict the node publishes) and ``advance(t, u)`` (one co-simulation step with ``u`` held). A
ROS node (``awd_sim.nodes``), :func:`awd_sim.models.interconnect.run` and the isolated replays all step these
same objects, so the graph, the Python scheduler and the compiled loop agree bit for bit.

A command filter (signal-filter plug-in) is applied by the block that consumes the command, once per exchange:
the powertrain's throttle in ``output`` (kept for ``advance``), the chassis' steer and brake and the coupling's
awd_pressure_cmd in ``advance``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from awd_sim.models.awd_controller import AwdController
from awd_sim.models.chassis import ChassisInputs, ChassisModel, carrier_speeds
from awd_sim.models.cosim_loop import ice_args, run_ice_powertrain
from awd_sim.models.coupling import AwdModule, clutch_capacity
from awd_sim.models.driver import Driver
from awd_sim.models.interconnect import WHEEL_SPEEDS, declaration
from awd_sim.models.powertrain_ev import EvPowertrainModel
from awd_sim.models.powertrain_ice import IcePowertrainModel
from awd_sim.models.signal_filters import SignalFilters

__all__ = ["ChassisBlock", "AwdModuleBlock", "DriverBlock", "AwdControllerBlock", "PowertrainBlock",
           "PowertrainInGearBlock", "ClutchPackBlock", "NO_COUPLING", "wheel_speeds"]  # fmt: skip

NO_COUPLING = {"awd_pressure": 0.0, "awd_capacity": 0.0}  # awd_module outputs of a vehicle without coupling


_FL, _FR, _RL, _RR = WHEEL_SPEEDS


def wheel_speeds(u: Mapping[str, float]) -> tuple[float, float, float, float]:
    """(fl, fr, rl, rr) wheel speeds [rad/s] of a signal mapping (per step: the names unpacked once, above)."""
    return (u[_FL], u[_FR], u[_RL], u[_RR])


class ChassisBlock:
    """The chassis (state-only outputs); steer and brake through their filters when it advances."""

    declaration = declaration("chassis")

    def __init__(self, model: ChassisModel, steer: SignalFilters, brake: SignalFilters, dt: float):
        self.model, self._steer, self._brake, self._dt = model, steer, brake, dt

    def output(self, t: float, u: Mapping[str, float] | None = None) -> dict[str, float]:
        return self.model.outputs()

    def advance(self, t: float, u: Mapping[str, float]) -> None:
        v = dict(u)
        v["steer"], v["brake"] = self._steer(t, self._dt, u["steer"]), self._brake(t, self._dt, u["brake"])
        self.model.step(ChassisInputs.from_signals(v))


class AwdModuleBlock:
    """The AWD hydraulics (state-only outputs; :data:`NO_COUPLING` for a car without coupling)."""

    declaration = declaration("awd_module")

    def __init__(self, model: AwdModule | None, pressure_cmd: SignalFilters, dt: float):
        self.model, self._filter, self._dt = model, pressure_cmd, dt

    def output(self, t: float, u: Mapping[str, float] | None = None) -> dict[str, float]:
        return self.model.outputs() if self.model else NO_COUPLING

    def advance(self, t: float, u: Mapping[str, float]) -> None:
        if self.model:
            self.model.step(self._filter(t, self._dt, u["awd_pressure_cmd"]))


class DriverBlock:
    """The driver: pedals and steering at t from the chassis speed ``vx`` [m/s] (and the replayed row)."""

    declaration = declaration("driver")

    def __init__(self, model: Driver):
        self.model = model

    def output(self, t: float, u: Mapping[str, float] | None) -> dict[str, float]:
        return self.model.outputs(t, u["vx"])

    def advance(self, t: float, u: Mapping[str, float]) -> None:
        self.model.step(t, u["vx"])


class AwdControllerBlock:
    """The torque-transfer controller (no state); on a replay the logged command, which the driver replays."""

    declaration = declaration("awd_controller")

    def __init__(self, model: AwdController, driver: Driver, replay: bool):
        self.model, self._driver, self._replay = model, driver, replay

    def output(self, t: float, u: Mapping[str, float] | None) -> dict[str, float]:
        replayed = self._driver.outputs(t, math.nan).get("awd_pressure_cmd") if self._replay else None
        return {"awd_pressure_cmd": self.model.outputs(wheel_speeds(u), replayed)}

    def advance(self, t: float, u: Mapping[str, float]) -> None:
        pass


class PowertrainBlock:
    """The ICE or EV powertrain; the throttle through its filter once per exchange (in ``output``)."""

    declaration = declaration("powertrain")
    #: the outputs :meth:`run_compiled` gives
    COMPILED_OUTPUTS = ("engine_speed", "gear")

    def __init__(self, model: IcePowertrainModel | EvPowertrainModel, throttle: SignalFilters, dt: float):
        self.model, self._filter, self._dt = model, throttle, dt
        self._held: tuple = ()

    def output(self, t: float, u: Mapping[str, float] | None) -> dict[str, float]:
        self._held = (self._filter(t, self._dt, u["throttle"]), wheel_speeds(u))
        return self.model.outputs(*self._held)

    def advance(self, t: float, u: Mapping[str, float]) -> None:
        self.model.step(*self._held)

    def run_compiled(self, times: np.ndarray, u: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """``engine_speed`` [rad/s] and ``gear`` of this ICE block alone on boundary arrays ``u`` (throttle, wheel
        speeds; ``times`` [s] handed to the filter): what interconnect.run gives for it, in one compiled call
        (cosim_loop.run_ice_powertrain; bit for bit, test)."""
        pt = self.model
        if not isinstance(pt, IcePowertrainModel):
            raise TypeError("run_compiled: an ICE powertrain only")
        n = len(u["throttle"])
        we, gear = np.empty(n), np.empty(n)
        args = ice_args(pt)
        carrier = carrier_speeds([np.asarray(w, dtype=float) for w in wheel_speeds(u)])[0]
        use_gear = "gear" in self.declaration.inputs
        gear_in = np.asarray(u["gear"], dtype=float) if use_gear else np.zeros(n)
        run_ice_powertrain(self._dt, args, self._filter.args, np.asarray(times, dtype=float),
                           np.asarray(u["throttle"], dtype=float), carrier, gear_in, use_gear, we, gear)  # fmt: skip
        pt._key = None
        return dict(zip(self.COMPILED_OUTPUTS, (we, gear), strict=True))


class PowertrainInGearBlock(PowertrainBlock):
    """The ICE powertrain shifting into the ``gear`` input (its shift schedule bypassed: command_gear); a gear
    that is NaN or below 1 leaves the schedule in charge."""

    declaration = declaration("powertrain_in_logged_gear")

    def output(self, t: float, u: Mapping[str, float] | None) -> dict[str, float]:
        self.model.command_gear(u["gear"])
        return super().output(t, u)


class ClutchPackBlock:
    """The clutch pack alone (seed 000 eqs 13-16, return spring included): ``awd_torque`` [N*m] at the pack =
    T_c(p) sign(slip) where the pack slips, NaN where it is stuck (it then passes whatever torque the drivelines
    ask for, which the pack alone does not know). Slip: mean front minus mean rear wheel speed [rad/s]; a pack
    slips when |slip| >= ``slip_min`` + ``scale_slip`` * mean wheel speed (the sensors' scale errors read as slip)."""

    declaration = declaration("clutch_pack")

    def __init__(self, coupling, spring_preload: float, slip_min: float, scale_slip: float):
        self._c, self._f, self._min, self._scale = coupling, spring_preload, slip_min, scale_slip

    def output(self, t: float, u: Mapping[str, float] | None) -> dict[str, float]:
        front, rear = carrier_speeds(wheel_speeds(u))
        slip = front - rear
        if not abs(slip) >= self._min + self._scale * 0.5 * abs(front + rear):
            return {"awd_torque": math.nan}
        return {"awd_torque": clutch_capacity(u["awd_pressure"], self._c, self._f) * (1.0 if slip > 0 else -1.0)}

    def advance(self, t: float, u: Mapping[str, float]) -> None:
        pass
