"""``awd_module`` node: hydraulic pressure and clutch capacity (awd_sim.models.coupling.AwdModule).

State-only outputs: publishes /awd/capacity and /awd/pressure for t_k, then waits for /awd/pressure_cmd
at t_k and advances to t_{k+1}, the command through the vehicle's signal-filter plug-ins
(awd_sim.models.signal_filters). A vehicle without coupling (EV) publishes 0 Pa / 0 N*m, as simulate does.
"""

from __future__ import annotations

from collections.abc import Sequence

from awd_sim.nodes import graph
from awd_sim.nodes.lockstep import Lockstep, run_main

NAME = "awd_module"


def run(argv: Sequence[str]) -> None:
    from awd_sim.simulation import NO_COUPLING, build_components

    ls = Lockstep(NAME, argv, graph.INPUTS[NAME], graph.outputs_of(NAME))
    try:
        c = build_components(ls.vehicle, ls.scenario)
        awd, pressure_filter = c.awd, c.filters["awd_pressure_cmd"]
        ls.wait_discovery()
        for k in range(ls.n_steps + 1):
            y = awd.outputs() if awd else NO_COUPLING
            ls.publish("/awd/capacity", y, k)
            ls.publish("/awd/pressure", y, k)
            if k == ls.n_steps:
                break
            p_cmd = ls.take(k)["awd_pressure_cmd"]
            if awd:
                awd.step(pressure_filter(ls.t(k), ls.dt, p_cmd))
        ls.finish()
    finally:
        ls.close()


def main(argv: Sequence[str] | None = None) -> int:
    return run_main(NAME, __doc__, run, argv)


if __name__ == "__main__":
    raise SystemExit(main())
