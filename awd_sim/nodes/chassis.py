"""``chassis`` node: vehicle body, wheels and driveline (awd_sim.models.chassis.ChassisModel); owns /clock.

At every t_k it publishes its state (/vehicle/twist and /vehicle/wheels first, they start the step's
chain; then pose, accel, axle torque, coupling and /clock), then waits for the driver command, the
powertrain torques and the AWD capacity stamped t_k and advances to t_{k+1} with them held, steer and brake
through the vehicle's signal-filter plug-ins (awd_sim.models.signal_filters), as simulate does.
"""

from __future__ import annotations

from collections.abc import Sequence

from awd_sim.nodes import graph
from awd_sim.nodes.lockstep import Lockstep, run_main

NAME = "chassis"
FIRST = ("/vehicle/twist", "/vehicle/wheels")


def run(argv: Sequence[str]) -> None:
    from awd_sim.models.chassis import ChassisInputs
    from awd_sim.simulation import build_components

    outputs = graph.outputs_of(NAME)
    order = (*[t for t in FIRST if t in outputs], *[t for t in outputs if t not in FIRST])
    ls = Lockstep(NAME, argv, graph.INPUTS[NAME], order)
    try:
        c = build_components(ls.vehicle, ls.scenario)
        chassis, steer, brake = c.chassis, c.filters["steer"], c.filters["brake"]
        ls.wait_discovery()
        for k in range(ls.n_steps + 1):
            y = chassis.outputs()
            for topic in order:
                ls.publish(topic, y, k)
            if k == ls.n_steps:
                break
            u = ls.take(k)
            t = ls.t(k)
            u["steer"], u["brake"] = steer(t, ls.dt, u["steer"]), brake(t, ls.dt, u["brake"])
            chassis.step(ChassisInputs.from_signals(u))
        ls.finish()
    finally:
        ls.close()


def main(argv: Sequence[str] | None = None) -> int:
    return run_main(NAME, __doc__, run, argv)


if __name__ == "__main__":
    raise SystemExit(main())
