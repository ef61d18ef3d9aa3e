"""``powertrain`` node: throttle and wheel speeds at t_k -> carrier torques, inertias and state at t_k.

Model: awd_sim.models.powertrain_ice / powertrain_ev (as built by awd_sim.simulation.build_components).
Inputs: /driver/command, /vehicle/wheels. Outputs: /powertrain/axle_torque (first: the chassis waits for
it), /powertrain/state. Same calls as simulate: ``outputs(throttle, ws)`` then ``step(throttle, ws)``, the throttle
through the vehicle's signal-filter plug-ins (awd_sim.models.signal_filters) once per step.
The calls are its block's (awd_sim.models.blocks.PowertrainBlock), stepped by awd_sim.nodes.lockstep.run_block.
"""

from __future__ import annotations

from collections.abc import Sequence

from awd_sim.nodes.lockstep import run_block, run_main

NAME = "powertrain"


def run(argv: Sequence[str]) -> None:
    run_block(NAME, argv)


def main(argv: Sequence[str] | None = None) -> int:
    return run_main(NAME, __doc__, run, argv)


if __name__ == "__main__":
    raise SystemExit(main())
