"""Declared blocks and one scheduler (issue 17 item 2; python-control's ``InputOutputSystem`` + ``interconnect``).

Each block of the car declares what it reads and writes at an exchange t_k, by the canonical names of
``msg_conventions/signals.yaml``:

* ``inputs``: the signals it reads at t_k;
* ``outputs``: the signals it publishes at t_k (a node's are every signal whose topic it publishes, so they are
  written once, in signals.yaml);
* ``feedthrough``: whether its outputs at t_k depend on its inputs at t_k (else on its state only).

From these declarations alone :func:`schedule` derives the exchange order: the blocks without feedthrough first
(their state starts the step's chain), then each feedthrough block after every block whose outputs it reads; an
algebraic loop (feedthrough blocks reading each other at t_k) is an error naming them. The same order is

* the in-process loop (:func:`run`; its compiled twin ``awd_sim.models.cosim_loop`` is checked equal to it bit
  for bit, and its ``ORDER`` against the schedule),
* the node graph's exchange (:func:`wait_topics`: which topics each node waits for, the causally last first),
* the isolated replays (:func:`boundary`: a subsystem or a chain of blocks run open loop, every input that no
  block of the chain writes taken from the log).

A block's behaviour lives in ``awd_sim.models.blocks`` (thin adapters of the component models); this module
only reads declarations and needs none of the models. Deterministic: no randomness, no wall clock.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from awd_sim.conventions import conventions

__all__ = [
    "Declaration", "DECLARATIONS", "NODE_BLOCKS", "Block", "AlgebraicLoopError", "declaration", "schedule",
    "boundary", "produced", "wait_topics", "run", "WHEEL_SPEEDS", "WHEEL_SLIPS",
]  # fmt: skip

#: the four wheel-speed signals of signals.yaml, in its order (fl, fr, rl, rr)
WHEEL_SPEEDS: tuple[str, ...] = tuple(n for n in conventions().signals if n.startswith("wheel_speed_"))
assert WHEEL_SPEEDS == ("wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl", "wheel_speed_rr")
#: the four wheel-slip signals of signals.yaml, in the same order
WHEEL_SLIPS: tuple[str, ...] = tuple(n for n in conventions().signals if n.startswith("wheel_slip_"))
assert WHEEL_SLIPS == ("wheel_slip_fl", "wheel_slip_fr", "wheel_slip_rl", "wheel_slip_rr")


@dataclass(frozen=True)
class Declaration:
    """What one block reads and writes at t_k (module doc). ``outputs`` empty: the signals of every topic that
    ``name`` publishes in signals.yaml (a node); else the block's own list (a component of a replay only)."""

    name: str
    inputs: tuple[str, ...]
    feedthrough: bool
    text: str
    declared_outputs: tuple[str, ...] = ()

    @property
    def outputs(self) -> tuple[str, ...]:
        if self.declared_outputs:
            return self.declared_outputs
        c = conventions()
        return tuple(n for n, s in c.signals.items() if s.kind != "time" and c.topics[s.topic].publisher == self.name)


#: the five nodes of the graph (the ROS nodes and the in-process loop); the powertrain in the logged gear and the
#: clutch pack (a component of the chassis), which only the isolated replays run
DECLARATIONS: tuple[Declaration, ...] = (
    Declaration("chassis", ("steer", "brake", "powertrain_torque_front", "powertrain_torque_rear",
                            "driveline_inertia_front", "driveline_inertia_rear", "driveline_damping_front",
                            "driveline_damping_rear", "awd_capacity"), False,
                "body, wheels, tyres and drivelines (seed 000 eqs 6-12): state-only outputs"),
    Declaration("awd_module", ("awd_pressure_cmd",), False,
                "AWD hydraulics: commanded -> actual pressure and clutch capacity (eq 16)"),
    Declaration("driver", ("vx",), True, "pedals and steering from the scenario, or the log replayed"),
    Declaration("awd_controller", WHEEL_SPEEDS, True, "torque-transfer controller: wheel speeds -> pressure command"),
    Declaration("powertrain", ("throttle", *WHEEL_SPEEDS), True,
                "engine, converter, gearbox (eqs 1-5): throttle and carrier speed -> carrier torque"),
    Declaration("powertrain_in_logged_gear", ("throttle", *WHEEL_SPEEDS, "gear"), True,
                "the powertrain with the gear as an input: engine, converter, lock-up and shifts, the schedule's "
                "decisions taken from the log", declared_outputs=("engine_speed",)),
    Declaration("clutch_pack", ("awd_pressure", *WHEEL_SPEEDS), True,
                "multi-plate pack alone (eqs 13-16): pressure and slip -> torque where it slips",
                declared_outputs=("awd_torque",)),
)  # fmt: skip
NODE_BLOCKS: tuple[str, ...] = ("chassis", "awd_module", "driver", "awd_controller", "powertrain")


class AlgebraicLoopError(ValueError):
    """Feedthrough blocks that read each other's outputs at the same t_k: no exchange order exists."""


class Block(Protocol):
    """A block that steps: its :class:`Declaration` and two calls per exchange (``u``: at least its inputs)."""

    declaration: Declaration

    def output(self, t: float, u: Mapping[str, float] | None) -> Mapping[str, float]:
        """Its outputs at ``t`` [s] (``u`` None for a block without feedthrough)."""

    def advance(self, t: float, u: Mapping[str, float]) -> None:
        """Advance to the next exchange with ``u`` held (zero-order hold)."""


def declaration(name: str) -> Declaration:
    """The :data:`DECLARATIONS` entry ``name`` (KeyError naming the known ones)."""
    for d in DECLARATIONS:
        if d.name == name:
            return d
    raise KeyError(f"unknown block {name!r}; expected one of {[d.name for d in DECLARATIONS]}")


def _decls(blocks: Iterable[Declaration | str]) -> list[Declaration]:
    return [declaration(b) if isinstance(b, str) else b for b in blocks]


def schedule(blocks: Iterable[Declaration | str]) -> tuple[str, ...]:
    """The exchange order of ``blocks`` (module doc): those without feedthrough first, then each feedthrough
    block after the blocks whose outputs it reads; ties kept in the given order. AlgebraicLoopError naming the
    blocks of a loop; ValueError if two blocks write one signal."""
    decls = _decls(blocks)
    writer: dict[str, str] = {}
    for d in decls:
        for s in d.outputs:
            if s in writer:
                raise ValueError(f"signal {s!r} is written by both {writer[s]!r} and {d.name!r}")
            writer[s] = d.name
    order = [d.name for d in decls if not d.feedthrough]
    pending = [d for d in decls if d.feedthrough]
    while pending:
        ready = [d for d in pending if all(writer.get(s) is None or writer[s] in order for s in d.inputs)]
        if not ready:
            names = sorted(d.name for d in pending)
            raise AlgebraicLoopError(f"algebraic loop: feedthrough blocks {names} read each other's outputs at t_k")
        order.append(ready[0].name)
        pending.remove(ready[0])
    return tuple(order)


def produced(blocks: Iterable[Declaration | str]) -> tuple[str, ...]:
    """The signals the blocks write, in declaration order."""
    return tuple(s for d in _decls(blocks) for s in d.outputs)


def boundary(blocks: Iterable[Declaration | str]) -> tuple[str, ...]:
    """The inputs of a chain of ``blocks`` that none of them writes: what an isolated replay takes from the log."""
    decls = _decls(blocks)
    inner = set(produced(decls))
    out: list[str] = []
    for d in decls:
        out += [s for s in d.inputs if s not in inner and s not in out]
    return tuple(out)


def wait_topics(blocks: Iterable[Declaration | str] = NODE_BLOCKS) -> dict[str, tuple[str, ...]]:
    """Per block, the topics carrying its inputs, in the order a lockstep node waits for them: the topic whose
    publisher comes last in :func:`schedule` first (the earlier ones are there when it wakes)."""
    decls = _decls(blocks)
    order = schedule(decls)
    c = conventions()
    out: dict[str, tuple[str, ...]] = {}
    for d in decls:
        topics = list(dict.fromkeys(c.signals[s].topic for s in d.inputs))
        topics.sort(key=lambda t: -order.index(c.topics[t].publisher))  # stable: signal order within a publisher
        out[d.name] = tuple(topics)
    return out


def run(
    blocks: Sequence[Block],
    n_steps: int,
    dt: float,
    boundary_signals: Mapping[str, Sequence[float]] | None = None,
    record: Sequence[str] | None = None,
    times: Sequence[float] | None = None,
) -> dict[str, np.ndarray]:
    """Step ``blocks`` through exchanges k = 0..n_steps in the :func:`schedule` order.

    At each t_k every block's outputs are taken in order (a block's inputs come from an earlier block at t_k or
    from ``boundary_signals[name][k]``, the measured signals at a replay's boundary); then, but after the last
    exchange, each block advances to t_{k+1} with its inputs held. ``times``: the time handed to the blocks at
    each k [s] (default k * dt, as the nodes and the compiled loop compute it). Returns ``record`` (default every
    signal the blocks write) as arrays of n_steps + 1 values. ValueError naming an input that nobody provides."""
    bnd = {k: np.asarray(v, dtype=float).tolist() for k, v in (boundary_signals or {}).items()}
    decls = [b.declaration for b in blocks]
    missing = [s for s in boundary(decls) if s not in bnd]
    if missing:
        raise ValueError(f"blocks {[d.name for d in decls]}: boundary signal(s) {missing} neither written by a "
                         f"block nor given")  # fmt: skip
    short = [k for k, v in bnd.items() if len(v) < n_steps + 1]
    if short:
        raise ValueError(f"boundary signal(s) {short} hold fewer than the {n_steps + 1} exchanges to run")
    by_name = {b.declaration.name: b for b in blocks}
    names = tuple(record) if record is not None else produced(decls)
    needed = {*names, *(s for d in decls for s in d.inputs)}
    plan = [(b.output, b.declaration.feedthrough, tuple(s for s in b.declaration.outputs if s in needed))
            for b in (by_name[n] for n in schedule(decls))]  # fmt: skip
    advances = [b.advance for b in blocks]
    columns = list(bnd.items())
    tk = np.asarray(times, dtype=float).tolist() if times is not None else None
    rec: dict[str, list[float]] = {s: [] for s in names}
    recs = [(s, rec[s].append) for s in names]
    sig: dict[str, float] = {}
    for k in range(n_steps + 1):
        t = tk[k] if tk is not None else k * dt
        for s, v in columns:
            sig[s] = v[k]
        for output, feedthrough, keep in plan:
            y = output(t, sig if feedthrough else None)
            for s in keep:
                sig[s] = y[s]
        for s, append in recs:
            append(sig[s])
        if k < n_steps:
            for advance in advances:
                advance(t, sig)
    return {s: np.array(v, dtype=float) for s, v in rec.items()}
