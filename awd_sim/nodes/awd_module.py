"""``awd_module`` node: hydraulic pressure and clutch capacity (awd_sim.models.coupling.AwdModule).

State-only outputs: publishes /awd/capacity and /awd/pressure for t_k, then waits for /awd/pressure_cmd
at t_k and advances to t_{k+1}, the command through the vehicle's signal-filter plug-ins
(awd_sim.models.signal_filters). A vehicle without coupling (EV) publishes 0 Pa / 0 N*m, as simulate does.
The calls are its block's (awd_sim.models.blocks.AwdModuleBlock), stepped by awd_sim.nodes.lockstep.run_block.
"""

from __future__ import annotations

from collections.abc import Sequence

from awd_sim.nodes.lockstep import run_block, run_main

NAME = "awd_module"


def run(argv: Sequence[str]) -> None:
    run_block(NAME, argv)


def main(argv: Sequence[str] | None = None) -> int:
    return run_main(NAME, __doc__, run, argv)


if __name__ == "__main__":
    raise SystemExit(main())
