"""``driver`` node: chassis vx at t_k -> throttle, brake, steer at t_k (awd_sim.models.driver.Driver).

Inputs: /vehicle/twist. Outputs: /driver/command. Same calls as awd_sim.simulation.simulate:
``outputs(t_k, vx)`` then ``step(t_k, vx)``.
The calls are its block's (awd_sim.models.blocks.DriverBlock), stepped by awd_sim.nodes.lockstep.run_block.
"""

from __future__ import annotations

from collections.abc import Sequence

from awd_sim.nodes.lockstep import run_block, run_main

NAME = "driver"


def run(argv: Sequence[str]) -> None:
    run_block(NAME, argv)


def main(argv: Sequence[str] | None = None) -> int:
    return run_main(NAME, __doc__, run, argv)


if __name__ == "__main__":
    raise SystemExit(main())
