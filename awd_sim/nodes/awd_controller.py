"""``awd_controller`` node: wheel speeds at t_k -> awd_pressure_cmd at t_k (awd_sim.models.awd_controller).

Inputs: /vehicle/wheels. Outputs: /awd/pressure_cmd. For a replay scenario the replayed command is
read from the driver model's replay table (``Driver.outputs``; the replay driver does not use vx), as
awd_sim.simulation.simulate hands it to ``AwdController.outputs``.
The calls are its block's (awd_sim.models.blocks.AwdControllerBlock), stepped by awd_sim.nodes.lockstep.run_block.
"""

from __future__ import annotations

from collections.abc import Sequence

from awd_sim.nodes.lockstep import run_block, run_main

NAME = "awd_controller"


def run(argv: Sequence[str]) -> None:
    run_block(NAME, argv)


def main(argv: Sequence[str] | None = None) -> int:
    return run_main(NAME, __doc__, run, argv)


if __name__ == "__main__":
    raise SystemExit(main())
