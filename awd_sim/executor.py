"""One interface for batches of simulations: ``Executor.map(fn, jobs) -> list`` (issue 18).

Back ends:

* :class:`SerialExecutor`: ``[fn(job) for job in jobs]`` in this thread.
* :class:`LocalExecutor` (the default): :func:`awd_sim.simulation.parallel_map` on ``processes`` cores of this
  machine (threads of this process, since the compiled loop releases the GIL; worker processes under
  NUMBA_DISABLE_JIT).
* :class:`DaskExecutor`: the tasks of a ``dask.distributed.Client``, either of a running scheduler
  (``--scheduler tcp://host:8786``) or of a LocalCluster it starts (``--dask-local N``: N worker processes of one
  thread each).

Every back end returns ``[fn(job) for job in jobs]`` in input order, bit for bit (the simulation is deterministic
and the same compiled code runs everywhere); an exception of ``fn`` is raised here (the first in input order for
the local back ends). ``fn`` must be a module-level function and the jobs picklable for the Dask back end.

State that had better stay where it is computed (a campaign's logs) lives in objects resident on the workers:
:meth:`Executor.host` (awd_sim.resident): in this process (serial), on forked worker processes (local), on the
cluster's workers (Dask).

The compiled kernels on a Dask worker: each worker process imports awd_sim and loads numba's on-disk cache from
``awd_sim.models.compiled.CACHE_DIR`` (``~/.cache/awd_sim/kernels-<hash of models/*.py>``, or
``$NUMBA_CACHE_DIR``). Workers of a LocalCluster and workers on machines that share the home directory (or a
``NUMBA_CACHE_DIR`` on a shared filesystem, set in the workers' environment) load the code this process compiled.
A worker with its own disk compiles once and keeps the result in its own cache: :meth:`DaskExecutor.warm` runs
:func:`awd_sim.simulation.compile_kernels` on every worker (``awd-sim sweep`` does before its grid), so that no
task pays the compile time and the first batch is not slowed by every worker compiling at once; it returns each
worker's (kernels loaded from the cache, kernels compiled), so a caller can see which workers compiled
(tests/test_executor.py: a LocalCluster's workers compile none). The workers need
the same awd_sim source (the same hash), and an effect plug-in's file at the same path.

Small batches: a pool costs time to hand the jobs out. ``min_steps`` is the work (variants x co-simulation steps)
below which a caller (awd_sim.workbench.replay.openloop.open_loop_batch) runs the batch serially instead; for the local
back end it is :data:`LOCAL_MIN_STEPS`, measured by bench/bench_pool.py.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from awd_sim.resident import Hosted

__all__ = [
    "Executor",
    "SerialExecutor",
    "LocalExecutor",
    "DaskExecutor",
    "LOCAL_MIN_STEPS",
    "DASK_CHUNKS_PER_WORKER",
    "DASK_WORKER_CONFIG",
    "local_cluster",
    "as_executor",
    "executor_of",
    "add_executor_options",
    "close_executor_of",
    "kernel_cache_counts",
]

#: local back end: below this many steps in all (variants x log rows) a batch runs serially. Measured with
#: bench/bench_pool.py (2 cores, load 12): the pool (two threads) starts and hands out its jobs in 0.25 ms, one
#: open-loop run costs 6.6 us per row (15 ms for a 23 s log), so the pool's cost is below 5 % of the work from
#: 0.25 ms / (0.05 x 6.6 us) ~ 760 steps on; rounded up. (It was 40 000: every batch of <= 17 variants of a 23 s
#: log ran serially, 0.64 of 2 cores used.)
LOCAL_MIN_STEPS = 1_000
#: Dask back end: a map is split into up to this many tasks per worker (consecutive jobs each); more tasks balance
#: uneven jobs better, fewer cost fewer round trips (bench/bench_campaign.py)
DASK_CHUNKS_PER_WORKER = 4
#: the Dask settings of the LocalCluster that ``--dask-local`` starts (its scheduler and workers), and the README's
#: advice for a real cluster's workers (as environment variables: ``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False``
#: ``DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL=1s``). A campaign's calls are long Python computations (fits,
#: evaluations) on one thread of each worker, and the worker's event loop interrupts them:
#:
#: * the statistical profiler: every 10 ms the event loop walks the computing thread's stack (twice), holding the
#:   GIL. Off: the 20-log campaign of bench/bench_campaign.py on a LocalCluster of 2 workers 17.0 -> 14.3 s and
#:   13.3 -> 11.1 s (two interleaved pairs, 2026-12-25 08:37); a log's part table on a worker's actor
#:   0.86-1.00 -> 0.55-0.82 s; the worker's event-loop thread 0.2-0.4 -> 0.04-0.07 s CPU per 3 s call.
#: * the event loop's tick (a check that it is responsive) every 20 ms -> 1 s and the system monitor (the
#:   dashboard's CPU and memory plots) every 0.5 -> 2 s: the worker's event-loop thread 0.41-0.52 -> 0.15-0.22 s
#:   and the command's process (the scheduler's loop) 1.2-1.8 -> 0.5-0.7 s CPU per campaign (four interleaved
#:   pairs, 08:45); the wall time moved within the machine's noise.
DASK_WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}


class Executor:
    """``map(fn, jobs)`` = ``[fn(j) for j in jobs]`` on some back end (module doc); ``min_steps``: the work below
    which a caller had better run a batch serially."""

    min_steps: int = 0
    workers: int = 1

    def map(self, fn: Callable[[Any], Any], jobs: Sequence) -> list:
        raise NotImplementedError

    def map_reading(self, fn: Callable[[Any], Any], jobs: Sequence) -> list:
        """``[fn(j) for j in jobs]`` for jobs that hold the GIL and read this machine's files (a campaign's logs):
        in this thread unless a back end has processes of this machine (the local one)."""
        return [fn(j) for j in jobs]

    def host(self, make: Callable[..., Any], args: Sequence[tuple], costs: Sequence[float] | None = None) -> Hosted:
        """Objects ``make(*args_i)`` resident on this back end's workers (awd_sim.resident; ``costs``: each one's
        expected share of the work, to spread them); in this process unless a back end has workers of its own."""
        from awd_sim.resident import InProcess

        return InProcess(make, args)

    def close(self) -> None:
        """Release the back end's resources (a Dask LocalCluster); the executor is unusable after it."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class SerialExecutor(Executor):
    """Every job in this thread, one after another."""

    def map(self, fn: Callable[[Any], Any], jobs: Sequence) -> list:
        return [fn(j) for j in jobs]

    def __repr__(self) -> str:
        return "SerialExecutor()"


class LocalExecutor(Executor):
    """:func:`awd_sim.simulation.parallel_map` on ``processes`` cores (None: all)."""

    min_steps = LOCAL_MIN_STEPS

    def __init__(self, processes: int | None = None):
        import os

        self.processes = processes
        self.workers = max(1, processes or os.cpu_count() or 1)

    def map(self, fn: Callable[[Any], Any], jobs: Sequence) -> list:
        from awd_sim.simulation import parallel_map

        return parallel_map(fn, jobs, self.processes)

    def map_reading(self, fn: Callable[[Any], Any], jobs: Sequence) -> list:
        """``[fn(j) for j in jobs]`` on ``workers`` processes forked from this one (parsing a file holds the GIL, so
        threads would not share it; forked, a process starts in milliseconds), consecutive jobs per process. A job
        that raises there is run again here, so that its exception is raised as itself (some do not pickle)."""
        if self.workers <= 1 or len(jobs) <= 1:
            return super().map_reading(fn, jobs)
        from awd_sim.resident import forked_pool

        pool = forked_pool(min(self.workers, len(jobs)))
        try:
            done = list(pool.map(functools.partial(_or_none, fn), jobs, chunksize=math.ceil(len(jobs) / self.workers)))
        finally:
            pool.shutdown(wait=False)  # (its processes exit meanwhile: ~40 ms each)
        return [fn(j) if d is None else d[0] for j, d in zip(jobs, done, strict=True)]

    def host(self, make: Callable[..., Any], args: Sequence[tuple], costs: Sequence[float] | None = None) -> Hosted:
        """The objects on ``workers`` processes forked from this one (awd_sim.resident.ProcessHosts)."""
        from awd_sim.resident import InProcess, ProcessHosts

        if self.workers > 1 and len(args) > 1:
            return ProcessHosts(make, args, self.workers, costs)
        return InProcess(make, args)

    def __repr__(self) -> str:
        return f"LocalExecutor(processes={self.processes})"


class DaskExecutor(Executor):
    """The tasks of a ``dask.distributed.Client``: of the scheduler at ``scheduler`` (``tcp://host:8786``), or of a
    LocalCluster of ``local_workers`` processes (one thread each, :data:`DASK_WORKER_CONFIG`) started here and closed
    by :meth:`close`."""

    def __init__(self, scheduler: str | None = None, local_workers: int | None = None, client: Any = None):
        from dask.distributed import Client

        self._cluster = None
        if client is not None:
            self.client = client
        elif scheduler:
            self.client = Client(scheduler)
        else:
            self._cluster = local_cluster(local_workers or 2)
            self.client = Client(self._cluster)
        self.workers = max(1, len(self.client.scheduler_info().get("workers", {})))
        self._warm: dict[tuple, dict[str, tuple[int, int]]] = {}

    def map(self, fn: Callable[[Any], Any], jobs: Sequence) -> list:
        """``[fn(j) for j in jobs]`` as up to :data:`DASK_CHUNKS_PER_WORKER` tasks per worker, each a run of
        consecutive jobs (one task per job costs a scheduler round trip and a pickled copy of every shared
        argument, e.g. a log's replay table, per job; a chunk pickles a shared object once)."""
        if not jobs:
            return []
        jobs = list(jobs)
        size = max(1, math.ceil(len(jobs) / (DASK_CHUNKS_PER_WORKER * self.workers)))
        chunks = [jobs[a : a + size] for a in range(0, len(jobs), size)]
        futures = self.client.map(functools.partial(_run_chunk, fn), chunks, pure=False)
        return [r for part in self.client.gather(futures) for r in part]

    def host(self, make: Callable[..., Any], args: Sequence[tuple], costs: Sequence[float] | None = None) -> Hosted:
        """The objects on the cluster's workers, each task pinned to its object's (awd_sim.resident.DaskHosts)."""
        from awd_sim.resident import DaskHosts

        return DaskHosts(self.client, make, args, costs)

    def warm(self, vehicle: Any, scenario: Any) -> dict[str, tuple[int, int]]:
        """Compile or load the kernels of ``vehicle`` on ``scenario`` on every worker (module doc), once each;
        {worker address: (kernels loaded from the on-disk cache, kernels compiled)} (:func:`kernel_cache_counts`)."""
        key = (id(vehicle), id(scenario))
        if key not in self._warm:
            self._warm[key] = self.client.run(_warm_worker, vehicle, scenario)
        return self._warm[key]

    def close(self) -> None:
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()

    def __repr__(self) -> str:
        return f"DaskExecutor({self.client.scheduler.address}, {self.workers} workers)"


def local_cluster(n_workers: int) -> Any:
    """A ``dask.distributed.LocalCluster`` of ``n_workers`` one-thread worker processes set up with
    :data:`DASK_WORKER_CONFIG` (what ``--dask-local`` runs on; the caller closes it)."""
    import dask
    from dask.distributed import LocalCluster

    with dask.config.set(DASK_WORKER_CONFIG):  # (a nanny takes the config its worker starts with from here)
        return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=None)


def _or_none(fn: Callable[[Any], Any], job: Any) -> tuple[Any] | None:
    """(fn(job),), or None when it raises (LocalExecutor.map_reading runs it again in the caller)."""
    try:
        return (fn(job),)
    except Exception:
        return None


def _run_chunk(fn: Callable[[Any], Any], chunk: Sequence) -> list:
    """``[fn(j) for j in chunk]``: one Dask task of :meth:`DaskExecutor.map`."""
    return [fn(j) for j in chunk]


def kernel_cache_counts() -> tuple[int, int]:
    """(loaded from numba's on-disk cache, compiled) over this process' compiled awd_sim kernels so far."""
    import sys

    from numba.core.registry import CPUDispatcher

    hits = misses = 0
    for name, module in list(sys.modules.items()):
        if name.startswith("awd_sim") and module is not None:
            for obj in list(vars(module).values()):
                if isinstance(obj, CPUDispatcher):
                    hits += sum(obj.stats.cache_hits.values())
                    misses += sum(obj.stats.cache_misses.values())
    return hits, misses


def _warm_worker(vehicle: Any, scenario: Any) -> tuple[int, int]:
    from awd_sim.simulation import compile_kernels

    compile_kernels(vehicle, scenario)
    return kernel_cache_counts()


def as_executor(processes: int | Executor | None) -> Executor:
    """``processes`` as an executor: an Executor as is, 0 or 1 serial, else :class:`LocalExecutor` (None: all
    cores). The batch functions take either, so a diagnosis passes its executor through as ``processes``."""
    if isinstance(processes, Executor):
        return processes
    if processes is not None and processes <= 1:
        return SerialExecutor()
    return LocalExecutor(processes)


def executor_of(args: Any) -> int | Executor:
    """The back end a command's options name: a :class:`DaskExecutor` for ``--scheduler ADDR`` or ``--dask-local
    N`` (made once per ``args`` and kept on it; awd_sim.workbench.commands closes it after the command), else
    ``--processes`` (0 or 1 serial, else the local back end)."""
    ex = getattr(args, "_executor", None)
    if ex is not None:
        return ex
    scheduler, local = getattr(args, "scheduler", None), getattr(args, "dask_local", None)
    if not scheduler and not local:
        return getattr(args, "processes", 2)
    args._executor = DaskExecutor(scheduler=scheduler, local_workers=local)
    return args._executor


def _positive_int(text: str) -> int:
    import argparse

    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return n


def add_executor_options(p: Any, processes_default: int | None = 2, what: str = "the simulations") -> None:
    """Add ``--processes N`` and the mutually exclusive Dask back ends ``--scheduler ADDR`` / ``--dask-local N`` to
    the argparse parser ``p`` (the one place they are defined: every command that runs batches reuses it, then
    runs them on :func:`executor_of` its args and calls :func:`close_executor_of` when done)."""
    cores = "all cores" if processes_default is None else str(processes_default)
    p.add_argument(
        "--processes", type=int, default=processes_default, metavar="N",
        help=f"cores of this machine for {what} (0 or 1: serially; default {cores})",
    )  # fmt: skip
    g = p.add_mutually_exclusive_group()
    g.add_argument("--scheduler", metavar="ADDR", help=f"run {what} on a Dask cluster, e.g. tcp://host:8786")
    g.add_argument(
        "--dask-local", type=_positive_int, metavar="N", help=f"run {what} on a local Dask cluster of N processes"
    )


def close_executor_of(args: Any) -> None:
    """Close the Dask client (and LocalCluster) that :func:`executor_of` made for ``args``, if any."""
    ex = getattr(args, "_executor", None)
    if ex is not None:
        args._executor = None
        ex.close()
