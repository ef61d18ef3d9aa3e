"""Start the awd_sim node graph as separate processes, wait for the scenario to end, leave a bag.

Each node runs exactly as ``ros2 run awd_sim <node>`` runs it: the same entry point
(``awd_sim.nodes.<node>:main``, started here as ``python -m awd_sim.nodes.<node>``) with
``--ros-args --params-file VEHICLE --params-file SCENARIO``. The recorder starts first; the
simulation nodes each run the scenario to its end; the recorder closes the bag once it has the final
step of every lockstep topic, and every process exits 0. If a node exits non-zero the others are
stopped (SIGINT, then SIGTERM, then SIGKILL), the bag written so far is closed, and
:class:`GraphRunError` names the node.

Isolation: the children get ``ROS_DOMAIN_ID`` (argument ``domain_id``; else the environment's
``ROS_DOMAIN_ID``; else :func:`free_domain_id`, the first domain from a pid-based start in 1..232 with no
DDS participant on this host) and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (unless the environment sets
a range). Domain ids are 0..232: with Fast DDS's default port mapping (port = 7400 + 250 x domain + offset,
RTPS spec 9.6.1.1) a larger id needs UDP ports above 65535 on Linux. The nodes of one run are started in a
namespace of their own (``/awd_sim_run_<run id>``; topics stay absolute), so every node can tell this run's
publishers from a foreign one's (:class:`awd_sim.nodes.lockstep.PublisherGuard`): two runs on one domain
fail with :class:`DomainCollisionError` instead of mixing their messages. Node logs go to
``<bag_dir>.logs/<run id>/<node>.log`` (run id: launcher pid and a random suffix, also the namespace's suffix), so
no two runs ever write the same log file.

One folder, one run: a run claims ``bag_dir`` atomically (an exclusive ``flock`` on ``<bag_dir>.logs/lock``,
inherited by its nodes, then a create-exclusive ``mkdir``); a second run on the same folder, even with
``overwrite``, fails at once with :class:`RunInputError` naming the folder, before it starts a process.

Errors: :class:`GraphRunError` (a node failed or the run timed out; ``exit_code`` 1) and its subclasses for
bad input, :class:`RunInputError` (unknown node, existing bag, bad domain id, bad ``wait_for``) and
:class:`DomainCollisionError` (``exit_code`` 2).
"""

from __future__ import annotations

import fcntl
import os
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from awd_sim.nodes.graph import NODES, SIM_NODES
from awd_sim.nodes.lockstep import PARENT_PID_ENV, RUN_NS_PREFIX, GraphError, parse_wait_for
from awd_sim.params import Scenario, load_scenario, load_vehicle
from awd_sim.simulation import compile_kernels

__all__ = [
    "DomainCollisionError",
    "GraphRunError",
    "MAX_DOMAIN_ID",
    "RunInfo",
    "RunInputError",
    "check_domain_id",
    "check_port_free",
    "domain_in_use",
    "free_domain_id",
    "graph_env",
    "node_command",
    "pick_domain_id",
    "bag_path",
    "replay_bag",
    "run",
    "run_graph",
]

#: largest ROS_DOMAIN_ID usable on Linux with Fast DDS's default ports (7400 + 250 x 232 + offsets < 65536)
MAX_DOMAIN_ID = 232


class GraphRunError(RuntimeError):
    """A graph run failed; ``node`` is the node to blame: the one that crashed, or the one whose message the
    others waited for in vain (hung or missing), or the one still running at a timeout. ``reporter``: the node
    whose error revealed it. ``exit_code``: the CLI's exit code for it (1: the run failed)."""

    exit_code = 1

    def __init__(self, message: str, node: str, bag_dir: Path | None = None, reporter: str | None = None):
        super().__init__(message)
        self.node, self.bag_dir = node, bag_dir
        self.reporter = node if reporter is None else reporter


class RunInputError(GraphRunError, ValueError):
    """Bad input to a run (unknown node, recorder excluded, existing bag, bad domain id or wait_for); exit 2."""

    exit_code = 2


class DomainCollisionError(GraphRunError):
    """A foreign participant (another run or ROS graph) uses this run's topics on its ROS domain; exit 2."""

    exit_code = 2


@dataclass
class RunInfo:
    """Result of :func:`run`: bag directory, log directory, domain id, wall time [s], node exit codes and the
    ROS namespace of the run's nodes."""

    bag_dir: Path
    log_dir: Path
    domain_id: int
    wall_time: float
    returncodes: dict[str, int]
    namespace: str = "/"
    live_view: str | None = None


def check_domain_id(domain_id: object, where: str = "domain id") -> int:
    """``domain_id`` as an int in 0..:data:`MAX_DOMAIN_ID`, else :class:`RunInputError` saying why."""
    try:
        d = int(str(domain_id).strip())
    except ValueError:
        raise RunInputError(f"{where} {domain_id!r} is not an integer; expected 0..{MAX_DOMAIN_ID}", "") from None
    if not 0 <= d <= MAX_DOMAIN_ID:
        raise RunInputError(
            f"{where} {d} is out of range; ROS 2 allows 0..{MAX_DOMAIN_ID} on Linux (Fast DDS's default ports "
            "7400 + 250 x domain + offsets must stay below 65536)",
            "",
        )
    return d


def domain_in_use(domain_id: int, participants: int = 10) -> bool:
    """True if a DDS participant of ``domain_id`` runs on this host: one of the RTPS default unicast ports of
    participants 0..``participants``-1 (7400 + 250 d + 10|11 + 2 i) is bound. Takes microseconds."""
    for i in range(participants):
        for offset in (10, 11):
            port = 7400 + 250 * domain_id + offset + 2 * i
            if port > 65535:
                return True
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
                try:
                    sock.bind(("", port))
                except OSError:
                    return True
    return False


def free_domain_id(start: int | None = None, exclude: Iterable[int] = ()) -> int:
    """The first domain id from ``start`` (default: pid-based) cycling through 1..232 that
    :func:`domain_in_use` finds free and is not in ``exclude``; RunInputError if none is."""
    skip = set(exclude)
    first = (os.getpid() % MAX_DOMAIN_ID) + 1 if start is None else int(start)
    for i in range(MAX_DOMAIN_ID):
        d = (first - 1 + i) % MAX_DOMAIN_ID + 1
        if d not in skip and not domain_in_use(d):
            return d
    raise RunInputError(f"no free ROS domain in 1..{MAX_DOMAIN_ID} on this host", "")


def _domain_id(domain_id: int | None) -> int:
    if domain_id is not None:
        return check_domain_id(domain_id, "--domain-id")
    env = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if env:
        return check_domain_id(env, "ROS_DOMAIN_ID")
    return free_domain_id()


def pick_domain_id(salt: int = 0) -> int:
    """A ROS domain id in 1..100 derived from this process id and ``salt`` (for isolated test runs)."""
    return (os.getpid() * 7 + salt * 13) % 100 + 1


def graph_env(domain_id: int | None = None) -> dict[str, str]:
    """Environment for graph processes: this one plus ROS_DOMAIN_ID and a localhost discovery range."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(_domain_id(domain_id))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    root = str(Path(__file__).resolve().parent.parent)  # children import this very awd_sim
    env["PYTHONPATH"] = os.pathsep.join([root, *[p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]])
    return env


def node_command(
    node: str, vehicle_path: str | Path, scenario_path: str | Path, namespace: str | None = None, **params: object
) -> list[str]:
    """argv that starts ``node`` like ``ros2 run awd_sim <node> --ros-args [-r __ns:=NS] --params-file V
    --params-file S [-p key:=value ...]``."""
    cmd = [sys.executable, "-m", f"awd_sim.nodes.{node}", "--ros-args"]
    if namespace:
        cmd += ["-r", f"__ns:={namespace}"]
    cmd += ["--params-file", str(vehicle_path), "--params-file", str(scenario_path)]
    for key, value in params.items():
        v = str(value).lower() if isinstance(value, bool) else str(value)
        cmd += ["-p", f"{key}:={v}"]
    return cmd


def _stop(procs: dict[str, subprocess.Popen], names: Iterable[str], grace_s: float = 5.0) -> None:
    """SIGINT, then SIGTERM, then SIGKILL the still running ``names`` (only processes started here)."""
    names = [n for n in names if procs[n].poll() is None]
    for sig, wait in ((signal.SIGINT, grace_s), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
        for n in names:
            if procs[n].poll() is None:
                procs[n].send_signal(sig)
                if sig != signal.SIGKILL and procs[n].poll() is None:
                    procs[n].send_signal(signal.SIGCONT)  # a stopped node handles the signal (closes its bag)
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline and any(procs[n].poll() is None for n in names):
            time.sleep(0.02)
        names = [n for n in names if procs[n].poll() is None]
        if not names:
            return


def _tail(path: Path, lines: int = 12) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return ""


_TIMEOUT_AT = re.compile(
    r"error: no message on (\S+) for t = \S+ s \(step (\d+)\) within \S+ s; expected from node '(\w+)'"
)
_DISCOVERY_MISS = re.compile(r"error: discovery timed out .*?(\S+) has no publisher \(expected node '(\w+)'\)")
_READERS_MISS = re.compile(r"(\S+) has \d+ of \d+ expected readers (\[[^\]]*\]) \(seen: (\[[^\]]*\])\)")
_COLLISION = "foreign participant"


def _missing_external(tail: str, procs: dict[str, subprocess.Popen]) -> str | None:
    """A node this run did not start that a discovery timeout in ``tail`` found missing (publisher or reader)."""
    if "discovery timed out" not in tail:
        return None
    m = _DISCOVERY_MISS.search(tail)
    if m and m.group(2) not in procs:
        return m.group(2)
    for m in _READERS_MISS.finditer(tail):
        want, seen = (set(re.findall(r"'(\w+)'", g)) for g in (m.group(2), m.group(3)))
        absent = sorted(n for n in want - seen if n not in procs)
        if absent:
            return absent[0]
    named = [n for n in NODES if n not in procs and f"'{n}'" in tail]  # an excluded node the message names
    return named[0] if named else None


def _stopped(proc: subprocess.Popen) -> bool:
    """True if the process is stopped (SIGSTOP, SIGTSTP, a tracer): state T or t in /proc/<pid>/stat."""
    try:
        stat = Path(f"/proc/{proc.pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2 :][:1] in ("T", "t")


def _root_cause(
    procs: dict[str, subprocess.Popen],
    log_dir: Path,
    names: Sequence[str],
    settle_s: float = 0.3,
    chain_s: float = 2.0,
) -> tuple[str, str, str, list[str]]:
    """``(blamed, reporter, what, chain)`` once some node failed, after a short settle time: see
    :func:`_rank_failures`. A chain of waits that ends at a node still running (neither stopped nor failed) is
    read again for up to ``chain_s`` [s wall]: that node is most likely waiting itself and times out within its
    step timeout (on a loaded machine the nodes waiting for one stopped node time out seconds apart: with 2 s
    here a CI run blamed the stopped driver as "took no part" with the awd_controller as reporter; with a node of
    the run stopped, twice that: a loaded CI run blamed it so after 7 s with the chassis as reporter).
    A node of the run found stopped (SIGSTOP) while another one crashed or timed out waiting for someone else
    is blamed (``what`` "stopped"): a stopped recorder, say, acknowledges nothing, and the chassis then fails to
    publish."""
    time.sleep(settle_s)
    start = time.monotonic()
    while True:
        blamed, reporter, what, chain = _rank_failures(procs, log_dir, names)
        proc = procs.get(blamed)
        running = proc is not None and proc.poll() is None and not _stopped(proc)
        stopped = [n for n, p in procs.items() if p.poll() is None and _stopped(p)]
        if what != "timeout" or not running or time.monotonic() - start > chain_s * (2 if stopped else 1):
            break
        time.sleep(0.1)
    if what in ("timeout", "crash") and stopped and blamed not in stopped:
        return stopped[0], reporter, "stopped", [reporter, stopped[0]]
    return blamed, reporter, what, chain


def _rank_failures(
    procs: dict[str, subprocess.Popen], log_dir: Path, names: Sequence[str]
) -> tuple[str, str, str, list[str]]:
    """A foreign participant (exit 2) comes first, then a crash (another reason than a timeout), then the step
    timeout at the earliest step: the blamed node is the publisher its reporter waited for, followed along the
    chain of waits (a powertrain waiting for the driver while the chassis waits for the powertrain blames the
    driver; the reporter is then the powertrain, the node that waited for the blamed one, and ``chain`` is
    ``[chassis, powertrain, driver]``), or the publisher a node found missing at discovery."""
    ranked = []
    waits: dict[str, tuple[str, int, str]] = {}
    for order, name in enumerate(["recorder", *names]):
        if procs[name].poll() in (None, 0):
            continue
        tail = _tail(log_dir / f"{name}.log", 3)
        m = _TIMEOUT_AT.search(tail)
        if m:
            waits[name] = (m.group(1), int(m.group(2)), m.group(3))
        kind = 0 if _COLLISION in tail else 2 if m else 1
        ranked.append((kind, int(m.group(2)) if m else 0, order, name))
    kind, _, _, reporter = min(ranked)
    if kind == 2:  # follow the waits: who did not publish
        chain, step = [reporter], waits[reporter][1]
        while chain[-1] in waits and waits[chain[-1]][1] <= step:
            topic, step, publisher = waits[chain[-1]]
            if publisher in chain:
                break
            chain.append(publisher)
        waiter = chain[-2] if len(chain) > 1 else reporter
        return chain[-1], waiter, "timeout", chain
    absent = _missing_external(_tail(log_dir / f"{reporter}.log", 3), procs)
    if absent:  # an excluded node that never came
        return absent, reporter, "missing", [reporter, absent]
    return reporter, reporter, "collision" if kind == 0 else "crash", [reporter]


def _prepare_bag_dir(bag_dir: Path, overwrite: bool = False) -> None:
    """Make room for a new bag: an existing non-empty ``bag_dir`` is replaced only with ``overwrite`` (and only
    if it holds nothing but a bag: metadata.yaml and MCAP files)."""
    if bag_dir.exists() and not bag_dir.is_dir():
        raise RunInputError(f"{bag_dir}: exists and is not a directory; expected a new bag directory", "")
    if bag_dir.exists():
        entries = list(bag_dir.iterdir())
        ours = all(e.name == "metadata.yaml" or e.suffix == ".mcap" for e in entries)
        if entries and not ours:
            raise RunInputError(f"{bag_dir}: exists and is not an awd_sim bag; expected a new bag directory", "")
        if entries and not overwrite:
            raise RunInputError(
                f"{bag_dir}: a bag is already recorded there; not overwritten (give --overwrite to replace it, "
                "or another --out)",
                "",
            )
        shutil.rmtree(bag_dir)


#: name of the lock file in ``<bag_dir>.logs/`` that a run holds (flock) while it records into ``bag_dir``
LOCK_NAME = "lock"


def _claim_bag_dir(bag_dir: Path, overwrite: bool = False) -> int:
    """Claim ``bag_dir`` for this run, atomically: an exclusive ``flock`` on ``<bag_dir>.logs/lock`` (held until
    this process and the nodes it starts, which inherit the descriptor, have all exited; the kernel releases it
    even after SIGKILL), then :func:`_prepare_bag_dir` and a create-exclusive ``mkdir`` of ``bag_dir``. Returns the
    lock's file descriptor (close it when the run is over). A second run on the same folder gets
    :class:`RunInputError` (exit 2) naming the folder and the pid holding it, before it starts any process."""
    log_root = bag_dir.with_name(bag_dir.name + ".logs")
    try:
        log_root.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RunInputError(f"{log_root}: cannot create the log folder: {e.strerror}", "") from None
    lock = log_root / LOCK_NAME
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
        os.close(fd)
        raise RunInputError(
            f"{bag_dir}: another awd-sim run (pid {holder}) is recording there; not touched (give another --out, "
            "or wait for that run to end)",
            "",
        ) from None
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        _prepare_bag_dir(bag_dir, overwrite)
        try:
            bag_dir.mkdir()  # create-exclusive: nothing else may have made it since the check
        except FileExistsError:
            raise RunInputError(f"{bag_dir}: created by another process meanwhile; not touched", "") from None
    except BaseException:
        os.close(fd)
        raise
    return fd


def _remove_if_empty(path: Path) -> None:
    try:
        path.rmdir()
    except OSError:
        pass


def _close_bag_left_open(bag_dir: Path) -> str:
    """Close the bag if the recorder died without closing it (SIGKILL, crash): footer, summary and a
    metadata.yaml agreeing with the MCAP (:func:`awd_sim.bag.repair.close_bag`). Returns a note for the run's
    error ("" if there was nothing to do). Never raises: the run's own error matters more."""
    from awd_sim.bag.repair import close_bag, mcap_file

    try:
        if mcap_file(bag_dir) is None:
            _remove_if_empty(bag_dir)  # the recorder died before it opened the bag: leave none
            return ""
        done = close_bag(bag_dir)
    except Exception as e:  # noqa: BLE001 - a damaged bag stays as it is; say so
        return f"the recorder left the bag unclosed and it could not be closed: {e}"
    if not done.repaired:
        return ""
    return (
        f"the recorder left the bag unclosed; the launcher closed it ({done.messages} messages of the complete "
        f"chunks kept, {done.dropped_bytes} bytes of an incomplete chunk dropped)"
    )


def _recorder_progress(log: Path) -> float | None:
    """The latest ``progress t = <s>`` the recorder logged [s], or None."""
    try:
        with log.open("rb") as f:
            f.seek(max(0, f.seek(0, os.SEEK_END) - 400))
            tail = f.read().decode(errors="replace")
    except OSError:
        return None
    found = re.findall(r"progress t = (\S+)", tail)
    return float(found[-1]) if found else None


def run(
    vehicle_path: str | Path,
    scenario_path: str | Path,
    bag_dir: str | Path,
    exclude: Sequence[str] = (),
    timeout: float | None = None,
    domain_id: int | None = None,
    step_timeout: float = 10.0,
    discovery_timeout: float = 30.0,
    overwrite: bool = False,
    wait_for: Sequence[str] = (),
    progress: Callable[[float], None] | None = None,
    foxglove_port: int | None = None,
    foxglove_wait: bool = False,
    on_start: Callable[[int], None] | None = None,
) -> RunInfo:
    """Run the graph (all of :data:`awd_sim.nodes.graph.NODES` except ``exclude``) and record ``bag_dir``.

    ``timeout`` [s wall] for the whole run (default: 120 s + 20 x the scenario duration). Nodes left out
    with ``exclude`` must be provided by the caller (same topics, same lockstep) in the same domain.
    An existing bag at ``bag_dir`` is replaced only with ``overwrite`` (else RunInputError naming it).
    ``wait_for``: start barrier, ``NODE`` or ``TOPIC[:count]`` items (see awd_sim.nodes.lockstep): step 0 waits,
    within ``discovery_timeout`` [s], for that node or that many subscriptions outside the run on the topic.
    ``progress(fraction)`` is called about twice a second with the recorded share of the scenario.
    ``foxglove_port``: also start the ``live_view`` node (awd_sim.nodes.live_view), serving every topic over the
    Foxglove WebSocket protocol on that port (the simulation nodes wait for its readers); with ``foxglove_wait``
    step 0 waits (within ``discovery_timeout``) for a Foxglove client. Its closing line is ``RunInfo.live_view``.
    ``on_start(domain_id)`` is called once every input is checked, just before the nodes start.
    Raises GraphRunError naming the node to blame; the bag written until then stays readable: a bag the recorder
    left unclosed (killed, crashed) is closed by the launcher (:func:`awd_sim.bag.repair.close_bag`), an empty
    bag folder removed.
    """
    vehicle_path, scenario_path, bag_dir = Path(vehicle_path), Path(scenario_path), Path(bag_dir)
    scenario = _check_run_inputs(vehicle_path, scenario_path, exclude, wait_for, step_timeout, discovery_timeout)
    timeout = 120.0 + 20.0 * scenario.duration if timeout is None else timeout
    if foxglove_port is not None:
        check_port_free(foxglove_port)
    env = graph_env(domain_id)
    env[PARENT_PID_ENV] = str(os.getpid())  # the nodes end with this process (die_with_parent)
    lock_fd = _claim_bag_dir(bag_dir, overwrite)
    run_id = f"{os.getpid()}_{secrets.token_hex(3)}"
    log_dir = bag_dir.with_name(bag_dir.name + ".logs") / run_id  # this run's own log files
    sim = [n for n in SIM_NODES if n not in exclude]
    namespace = f"{RUN_NS_PREFIX}{run_id}"
    procs: dict[str, subprocess.Popen] = {}
    logs: dict = {}
    t0 = time.monotonic()
    try:
        log_dir.mkdir(parents=True)
        if on_start is not None:
            on_start(int(env["ROS_DOMAIN_ID"]))
        extra = _node_params(bag_dir, exclude, wait_for, step_timeout, discovery_timeout, foxglove_port, foxglove_wait)
        aux = ["recorder", *(["live_view"] if foxglove_port is not None else [])]
        for name in [*aux, *sim]:
            logs[name] = (log_dir / f"{name}.log").open("w")
            procs[name] = subprocess.Popen(
                node_command(name, vehicle_path, scenario_path, namespace=namespace, **extra.get(name, extra["sim"])),
                env=env,
                stdout=logs[name],
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                pass_fds=(lock_fd,),  # the claim lasts as long as any node of this run
            )
        failed = _supervise(procs, sim, log_dir, bag_dir, scenario.duration, timeout, t0, progress)
        if failed:
            raise _failure(procs, sim, log_dir, bag_dir, env["ROS_DOMAIN_ID"], step_timeout)
    except BaseException as exc:
        _stop(procs, [n for n in procs])
        if not procs:
            _remove_if_empty(bag_dir)  # nothing started: leave no empty bag folder behind
        elif procs["recorder"].poll() is not None:
            note = _close_bag_left_open(bag_dir)
            if note and isinstance(exc, GraphRunError) and exc.args:
                exc.args = (f"{exc.args[0]}\n{note}", *exc.args[1:])
        raise
    finally:
        for f in logs.values():
            f.close()
        os.close(lock_fd)
    if progress is not None:
        progress(1.0)
    return RunInfo(
        bag_dir,
        log_dir,
        int(env["ROS_DOMAIN_ID"]),
        time.monotonic() - t0,
        {n: p.returncode for n, p in procs.items()},
        namespace,
        _live_view_summary(log_dir / "live_view.log") if foxglove_port is not None else None,
    )


def check_port_free(port: int, host: str = "127.0.0.1") -> None:
    """RunInputError unless TCP ``port`` (0..65535; 0 = any free port) can be bound on ``host``."""
    if not 0 <= int(port) <= 65535:
        raise RunInputError(f"--foxglove port {port}: expected 0..65535", "live_view")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((host, int(port)))
        except OSError as e:
            raise RunInputError(
                f"--foxglove port {port} on {host} is not free ({e.strerror}); give another port", "live_view"
            ) from None


def _live_view_summary(log: Path) -> str | None:
    """The live view's closing line (messages served, dropped in the view), or None."""
    from awd_sim.nodes.live_view import SUMMARY_PREFIX

    lines = [ln for ln in _tail(log, 40).splitlines() if ln.startswith(SUMMARY_PREFIX)]
    return lines[-1].removeprefix("awd_sim ") if lines else None


def _check_run_inputs(vehicle_path, scenario_path, exclude, wait_for, step_timeout, discovery_timeout) -> Scenario:
    """Every input of :func:`run` checked before any process starts (RunInputError / the params loader's)."""
    vehicle = load_vehicle(vehicle_path)  # fail early, with the params loader's message
    scenario = load_scenario(scenario_path)
    try:
        compile_kernels(vehicle, scenario)  # the nodes then load compiled kernels from the cache
    except Exception:  # noqa: BLE001 - a vehicle that cannot run fails in its node, which the run then names
        pass
    unknown = sorted(set(exclude) - set(NODES))
    if unknown:
        raise RunInputError(f"exclude names unknown node {unknown[0]!r}; nodes are {list(NODES)}", unknown[0])
    if "recorder" in exclude:
        raise RunInputError("the recorder cannot be excluded: run() leaves a bag", "recorder")
    try:
        parse_wait_for(wait_for, where="--wait-for")
    except GraphError as e:
        raise RunInputError(str(e), "") from None
    if not step_timeout > 0 or not discovery_timeout > 0:
        raise RunInputError(f"step_timeout {step_timeout!r} and discovery_timeout {discovery_timeout!r}: need > 0", "")
    return scenario


def _node_params(
    bag_dir, exclude, wait_for, step_timeout, discovery_timeout, foxglove_port=None, foxglove_wait=False
) -> dict[str, dict[str, object]]:
    """ROS parameters of the nodes: {"sim": simulation nodes, "recorder": ..., "live_view": ...}."""
    common: dict[str, object] = {"step_timeout": float(step_timeout), "discovery_timeout": float(discovery_timeout)}
    recorder: dict[str, object] = {"bag_dir": str(bag_dir.resolve())}
    view: dict[str, object] = {"port": int(foxglove_port or 0), "wait_client": bool(foxglove_wait)}
    view["discovery_timeout"] = float(discovery_timeout)
    if foxglove_port is not None:
        common["with_live_view"] = True
    external = ",".join(n for n in SIM_NODES if n in exclude)
    if external:
        common["external_nodes"] = recorder["external_nodes"] = view["external_nodes"] = external
    if wait_for:
        common["wait_for"] = ",".join(wait_for)
    return {"sim": common, "recorder": recorder, "live_view": view}


def _supervise(procs, sim, log_dir, bag_dir, duration, timeout, t0, progress) -> str | None:
    """Wait for the run's processes; the first that failed (or None when all ended with 0). Shows progress,
    closes the bag when the simulation nodes are done, raises GraphRunError on the wall-clock ``timeout``."""
    names = [*(n for n in procs if n not in sim), *sim]
    sim_done_at, shown_at = None, 0.0
    while True:
        failed = next((n for n in names if procs[n].poll() not in (None, 0)), None)
        if failed or all(procs[n].poll() is not None for n in names):
            return failed
        now = time.monotonic()
        if progress is not None and now - shown_at > 0.5:
            shown_at = now
            t_rec = _recorder_progress(log_dir / "recorder.log")
            if t_rec is not None and duration > 0:
                progress(min(t_rec / duration, 1.0))
        if sim_done_at is None and all(procs[n].poll() is not None for n in sim):
            sim_done_at = now
        if sim_done_at is not None and now - sim_done_at > 10.0:
            late = [n for n in names if n not in sim and procs[n].poll() is None]
            stopped = [n for n in late if _stopped(procs[n])]  # read before _stop continues it
            _stop(procs, late, grace_s=10.0)  # recorder / live view should have ended by themselves; close the bag
            if stopped:  # a stopped recorder need not block the publishers: the run ends without it
                raise GraphRunError(
                    f"node {stopped[0]!r} (stopped by SIGSTOP or a debugger, not running) took no part in the run: "
                    f"node {sim[-1]!r} and the other simulation nodes ended meanwhile; bag so far in {bag_dir}",
                    stopped[0],
                    bag_dir,
                )
            continue
        if now - t0 > timeout:
            running = [n for n in names if procs[n].poll() is None]
            _stop(procs, [*sim, "recorder"])
            raise GraphRunError(
                f"graph run timed out after {timeout:g} s; still running: {running}; logs in {log_dir}",
                running[0],
                bag_dir,
            )
        time.sleep(0.02)


def _failure(procs, sim, log_dir, bag_dir, domain, step_timeout: float = 10.0) -> GraphRunError:
    """The error for a failed run, blaming the node whose message was missing; stops the other nodes.
    ``step_timeout`` [s]: the nodes' own; a chain of waits ending at a running node is read again that long."""
    names = [n for n in procs if n != "recorder"]
    blamed, reporter, what, chain = _root_cause(procs, log_dir, names, chain_s=step_timeout + 2.0)
    state = _state(procs, blamed)  # before the others are stopped (a stopped node would end "exited -9")
    _stop(procs, [n for n in procs if n != reporter and n != "recorder"])
    _stop(procs, ["recorder"])
    rc = procs[reporter].returncode
    log = log_dir / f"{reporter}.log"
    tail = _tail(log)
    if what == "collision":
        return DomainCollisionError(
            f"another participant uses this run's topics on ROS domain {domain}: node "
            f"{reporter!r} exited with code {rc}; the other nodes were stopped; bag so far (this run's "
            f"messages only) in {bag_dir}; log {log}:\n{tail}",
            reporter,
            bag_dir,
        )
    if what in ("timeout", "missing"):
        verb = "did not publish in time" if what == "timeout" else "never appeared"
        via = f" (chain of waits: {' -> '.join(chain)})" if len(chain) > 2 else ""
        return GraphRunError(
            f"node {blamed!r} ({state}) {verb}: node {reporter!r} exited with code {rc} waiting for it{via}; "
            f"the other nodes were stopped; bag so far in {bag_dir}; log {log}:\n{tail}",
            blamed,
            bag_dir,
            reporter,
        )
    if what == "stopped":
        return GraphRunError(
            f"node {blamed!r} ({state}) took no part in the run: node {reporter!r} exited with code {rc} "
            f"meanwhile; the other nodes were stopped; bag so far in {bag_dir}; log {log}:\n{tail}",
            blamed,
            bag_dir,
            reporter,
        )
    return GraphRunError(
        f"node {reporter!r} exited with code {rc}; the other nodes were stopped; bag so far in {bag_dir}; "
        f"log {log}:\n{tail}",
        reporter,
        bag_dir,
    )


def _state(procs: dict[str, subprocess.Popen], name: str) -> str:
    """How the blamed node ``name`` is doing, for the run's error message."""
    if name not in procs:
        return "external: not started by this run"
    if procs[name].poll() is not None:
        return f"exited {procs[name].returncode}"
    if _stopped(procs[name]):
        return "stopped by SIGSTOP or a debugger, not running"
    return "still running (hung?)"


def bag_path(vehicle_path: str | Path, scenario_path: str | Path, out_dir: str | Path) -> Path:
    """Where ``awd-sim run`` records: ``out_dir/<vehicle name>__<scenario name>``."""
    return Path(out_dir) / f"{load_vehicle(vehicle_path).name}__{load_scenario(scenario_path).name}"


def run_graph(
    vehicle_path: str | Path,
    scenario_path: str | Path,
    out_dir: str | Path,
    exclude: Sequence[str] = (),
    domain_id: int | None = None,
    **kwargs: object,
) -> Path:
    """CLI entry (``awd-sim run``): run the graph, bag at ``out_dir/<vehicle>__<scenario>``; returns the bag dir.
    ``kwargs`` go to :func:`run` (``overwrite``, ``wait_for``, ``progress``, timeouts)."""
    bag = bag_path(vehicle_path, scenario_path, out_dir)
    return run(vehicle_path, scenario_path, bag, exclude=exclude, domain_id=domain_id, **kwargs).bag_dir


def replay_bag(
    bag_dir: str | Path,
    rate: float = 1.0,
    domain_id: int | None = None,
    start_delay: float = 1.0,
    progress: Callable[[float], None] | None = None,
    view: object = None,
) -> int:
    """CLI entry (``awd-sim replay``): publish every message of the bag (/clock included) at its recorded
    timing divided by ``rate``; returns the number of messages published.

    Topics keep their signals.yaml type and QoS. ``domain_id`` None: the environment's ROS_DOMAIN_ID.
    ``start_delay`` [s wall] lets subscribers discover the publishers first. ``progress(fraction)``: share of
    the bag's time span published so far. ``view``: a FoxgloveView that is offered every message published.
    """
    from awd_sim.nodes.replayer import replay

    if domain_id is not None:
        domain_id = check_domain_id(domain_id, "--domain-id")
    return replay(Path(bag_dir), rate=rate, domain_id=domain_id, start_delay=start_delay, progress=progress, view=view)
