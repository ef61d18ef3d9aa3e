"""``chassis`` node: vehicle body, wheels and driveline (awd_sim.models.chassis.ChassisModel); owns /clock.

At every t_k it publishes its state (/vehicle/twist and /vehicle/wheels first, they start the step's
chain; then pose, accel, axle torque, coupling and /clock), then waits for the driver command, the
powertrain torques and the AWD capacity stamped t_k and advances to t_{k+1} with them held, steer and brake
through the vehicle's signal-filter plug-ins (awd_sim.models.signal_filters), as simulate does.
The calls are its block's (awd_sim.models.blocks.ChassisBlock), stepped by awd_sim.nodes.lockstep.run_block.
"""

from __future__ import annotations

from collections.abc import Sequence

from awd_sim.nodes.lockstep import run_block, run_main

NAME = "chassis"


def run(argv: Sequence[str]) -> None:
    run_block(NAME, argv)


def main(argv: Sequence[str] | None = None) -> int:
    return run_main(NAME, __doc__, run, argv)


if __name__ == "__main__":
    raise SystemExit(main())
