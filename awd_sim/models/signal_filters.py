"""Signal-filter plug-ins: a filter or delay on an exchanged command signal, applied by its consumer.

A catalogue effect with ``signal_filter=fn, signal=NAME`` (awd_sim.effects) acts on the command NAME
(``throttle``, ``brake``, ``steer`` or ``awd_pressure_cmd``) where it is consumed: the powertrain (throttle), the
chassis (brake, steer), the AWD coupling (awd_pressure_cmd) use ``fn``'s return value instead of the command
published, in the in-process loop (awd_sim.models.cosim_loop) and in the node graph (awd_sim.nodes.powertrain,
chassis, awd_module) alike, through the one kernel :func:`filter_value`. The recorded table, the bag and any other
reader of the topic see the command as published; a user's own controller node is filtered too.

Call: once per co-simulation step k that the consumer advances (or, for the powertrain, evaluates its outputs;
it does so at every k <= n_steps), with t = t_k = k dt [s], dt the co-simulation step [s], value the command of
step k; the returned value is held over [t_k, t_k+1). Each effect's state is a named record of its own
(``Effect.filter_state``), zeroed at the start of a run. Several filters on one signal are chained in catalogue
order; a filter the vehicle switches off is skipped, so the value passes bit for bit unchanged.

Bound statically like the body wrenches (awd_sim.models.body_effects.apply_wrenches): numba resolves
:func:`apply_filters` at compile time from the parameter records' marker fields, one inlined call per effect.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba.extending import overload

from awd_sim.effects import CATALOGUE, FILTERED_SIGNALS, by_marker, params_record, state_record
from awd_sim.models.compiled import fields_of, kernel
from awd_sim.params import Vehicle

__all__ = ["FilterArgs", "InputFilters", "SignalFilters", "apply_filters", "filter_value", "input_filters"]


class FilterArgs(NamedTuple):
    """The records filter_value takes for one signal: every catalogue filter of it (enabled or not)."""

    qs: tuple  # one-element parameter records (Effect.params_dtype), catalogue order
    states: tuple  # one-element state records (Effect.state_dtype), same order
    enabled: np.ndarray  # bool per effect: the vehicle switches it on


class InputFilters(NamedTuple):
    """The FilterArgs of each filtered signal (awd_sim.effects.FILTERED_SIGNALS), as the loop kernels take them."""

    throttle: FilterArgs
    brake: FilterArgs
    steer: FilterArgs
    awd_pressure_cmd: FilterArgs


assert InputFilters._fields == tuple(FILTERED_SIGNALS)


def apply_filters(qs, states, enabled, t: float, dt: float, value: float) -> float:
    """``value`` passed through every enabled filter j in order: value = signal_filter_j(states[j][0], qs[j][0],
    t, dt, value). (Python version; compiled code uses the overload below, which binds each filter statically.)"""
    for j, q in enumerate(qs):
        if enabled[j]:
            value = by_marker(q.dtype).signal_filter(states[j][0], q[0], t, dt, value)
    return value


@overload(apply_filters)
def _apply_filters_compiled(qs, states, enabled, t, dt, value):
    scope = {"__name__": __name__}  # the generated impl belongs to this module (numba's cache re-imports it)
    lines = ["def impl(qs, states, enabled, t, dt, value):", "    out = float(value)"]
    for j, q in enumerate(qs.types):  # static calls: generated lines per effect
        scope[f"filter_{j}"] = by_marker(q.dtype).signal_filter
        lines += [f"    if enabled[{j}]:", f"        out = float(filter_{j}(states[{j}][0], qs[{j}][0], t, dt, out))"]
    exec("\n".join([*lines, "    return out"]), scope)
    return scope["impl"]


@kernel
def filter_value(f, t: float, dt: float, value: float) -> float:
    """The value the consumer uses at t [s] (step dt [s]) for the command ``value``; ``f`` a FilterArgs."""
    return apply_filters(f.qs, f.states, f.enabled, t, dt, value)


class SignalFilters:
    """The signal filters of one consumed ``signal`` of ``vehicle`` (the consumer's Python face; its records are
    the ones the compiled loop runs on, awd_sim.simulation.loop_arguments). Every catalogue filter of the signal is
    in the records (one compiled specialisation per catalogue, not per vehicle); those the vehicle switches on act.
    """

    def __init__(self, vehicle: Vehicle, signal: str) -> None:
        if signal not in FILTERED_SIGNALS:
            raise KeyError(f"no signal filters for {signal!r}; expected one of {list(FILTERED_SIGNALS)}")
        self.signal = signal
        effects = [e for e in CATALOGUE.values() if e.signal_filter is not None and e.signal == signal]
        self.names = tuple(e.name for e in effects)
        qs = tuple(params_record(e, vehicle.effects[e.name].values if e.name in vehicle.effects else None)
                   for e in effects)  # fmt: skip
        enabled = np.array([vehicle.on(e.name) for e in effects], dtype=np.bool_)
        self.args = FilterArgs(qs, tuple(state_record(e) for e in effects), enabled)
        self.active = bool(enabled.any())

    def __call__(self, t: float, dt: float, value: float) -> float:
        """The filtered value at t [s] for step dt [s] (advances the filters' states); ``value`` when none acts."""
        if not self.active:  # what the kernel returns too, without a call
            return float(value)
        return float(filter_value(self.args, float(t), float(dt), float(value)))

    def state(self, name: str) -> np.record:
        """Attribute view of effect ``name``'s state record (writes through)."""
        return fields_of(self.args.states[self.names.index(name)])


def input_filters(vehicle: Vehicle) -> dict[str, SignalFilters]:
    """The SignalFilters of every filtered signal of ``vehicle``, keyed by signal name (FILTERED_SIGNALS order)."""
    return {s: SignalFilters(vehicle, s) for s in FILTERED_SIGNALS}
