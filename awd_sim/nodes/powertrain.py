"""``powertrain`` node: throttle and wheel speeds at t_k -> carrier torques, inertias and state at t_k.

Model: awd_sim.models.powertrain_ice / powertrain_ev (as built by awd_sim.simulation.build_components).
Inputs: /driver/command, /vehicle/wheels. Outputs: /powertrain/axle_torque (first: the chassis waits for
it), /powertrain/state. Same calls as simulate: ``outputs(throttle, ws)`` then ``step(throttle, ws)``, the throttle
through the vehicle's signal-filter plug-ins (awd_sim.models.signal_filters) once per step.
"""

from __future__ import annotations

from collections.abc import Sequence

from awd_sim.nodes import graph
from awd_sim.nodes.lockstep import Lockstep, run_main

NAME = "powertrain"


def run(argv: Sequence[str]) -> None:
    from awd_sim.simulation import build_components, wheel_speeds_of

    ls = Lockstep(NAME, argv, graph.INPUTS[NAME], graph.outputs_of(NAME))
    try:
        c = build_components(ls.vehicle, ls.scenario)
        pt, throttle_filter = c.powertrain, c.filters["throttle"]
        ls.wait_discovery()
        for k in range(ls.n_steps + 1):
            u = ls.take(k)
            throttle, ws = throttle_filter(ls.t(k), ls.dt, u["throttle"]), wheel_speeds_of(u)
            y = pt.outputs(throttle, ws)
            ls.publish("/powertrain/axle_torque", y, k)
            ls.publish("/powertrain/state", y, k)
            if k < ls.n_steps:
                pt.step(throttle, ws)
        ls.finish()
    finally:
        ls.close()


def main(argv: Sequence[str] | None = None) -> int:
    return run_main(NAME, __doc__, run, argv)


if __name__ == "__main__":
    raise SystemExit(main())
