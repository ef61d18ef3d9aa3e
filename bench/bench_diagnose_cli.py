"""CLI wall time of one diagnosis per log length (issue 18: a 20-25 s log in <= 5 s, start-up included).

    .venv/bin/python bench/bench_diagnose_cli.py [--set testset|truthsim|both] [--cases NAME,...] [--all]
        [--truth-dir DIR | --truth-short] [--processes N]

Each row is ``python -m awd_sim.cli diagnose LOG --vehicle VEHICLE --json OUT --quiet`` as a subprocess, timed
from process start to exit (imports, numba cache load, log reading, the diagnosis and the JSON included). Logs:

* testset: the diagnosis test set (awd_sim.workbench.testset.cases at full length; by default one case per
  manoeuvre and length, ``--all`` every case without a plug-in), each written as its measured CSV and the
  case's model vehicle file (generation not timed);
* truthsim: the independent-truth set (``python -m truthsim.make_cases DIR``: logs our model did not make; at
  full length, 8-20 s, so that its 20 s coast-down is among them; ``--truth-short`` for ``--short``, 60 %), made in
  a temporary folder unless ``--truth-dir`` names one already made; its conditions sidecars are picked up by the
  CLI as a user's would be.

awd_sim's modules are byte-compiled first (``make bytecode``, which ``make env`` runs: where PYTHONDONTWRITEBYTECODE
is set, as on this project's machines, Python never writes them, and each process compiled them again, ~0.25 s).
A first diagnosis (not in the table) loads or compiles the kernels' on-disk cache, as a user's first run does.
Per row: log length [s], wall [s], CPU [s] of the process (user + system, its threads summed: the part that the
other loads of a shared machine do not inflate), exit code, verdict, simulations; summary: the max wall and CPU
over the 20-25 s logs against the 5 s target, with the load average before and after (a load above the core
count slows every wall figure), and a machine reference before and after (a fixed Python loop: this VM's speed moves
between hours at the same load). Prints figures; asserts nothing.
"""

from __future__ import annotations

import argparse
import compileall
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGET_S = 5.0
#: the default testset selection: one case per manoeuvre and length (20 s acceleration, coast, slalom, step-steer,
#: tip-in, pressure steps, accel-brake; a control case)
DEFAULT_CASES = (
    "mass+8%/accel", "aero_drag/coast", "control/accel", "shift_dynamics/accel", "control/slalom",
    "cornering_stiffness_rear+25%/step-steer", "torque_converter/tip-in", "hydraulic_lag/pressure-steps",
    "cg_height+20%/accel-brake",
)  # fmt: skip


def reference_s() -> float:
    """A fixed single-thread Python workload [s] (best of 3): how fast this machine runs at the moment (the speed
    of this VM moves by 1.5-2x between hours at the same load average, and every wall figure with it)."""
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        acc = 0
        for i in range(3_000_000):
            acc += i * i
        best = min(best, time.perf_counter() - t0)
    return best


def load() -> str:
    return "/".join(f"{x:.2f}" for x in os.getloadavg())


def diagnose_cli(log: Path, vehicle: Path, processes: int, out: Path) -> dict:
    """One timed CLI diagnosis: wall [s], exit code, verdict and simulation count from its JSON."""
    cmd = [sys.executable, "-m", "awd_sim.cli", "diagnose", str(log), "--vehicle", str(vehicle), "--json", str(out),
           "--quiet", "--processes", str(processes)]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    doc = json.loads(out.read_text()) if out.exists() else {}
    err = p.stderr.strip().splitlines()[-1] if p.returncode not in (0, 1) and p.stderr.strip() else ""
    verdict = doc.get("verdict", err[:60])
    return {"wall": wall, "cpu": cpu, "rc": p.returncode, "verdict": verdict, "sims": doc.get("n_simulations")}


def testset_logs(tmp: Path, names: set[str] | None) -> list[tuple[str, float, Path, Path]]:
    """(name, log length, CSV, vehicle file) of the chosen test-set cases, generated into ``tmp``."""
    from awd_sim.params import save_vehicle
    from awd_sim.table import save_csv
    from awd_sim.workbench.testset import cases, make_case

    out = []
    for i, c in enumerate(cases()):
        if (names is not None and c.name not in names) or any(s.plugin for s in c.model.effects.values()):
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            made = make_case(c)
        csv = save_csv(made.generated.measured, tmp / f"case{i}.csv")
        out.append(
            (c.name, float(made.generated.measured["t"].iloc[-1]), csv, save_vehicle(c.model, tmp / f"v{i}.yaml"))
        )
    return out


def truthsim_logs(folder: Path | None, tmp: Path, short: bool = False) -> list[tuple[str, float, Path, Path]]:
    """(name, log length, CSV, vehicle file) of the independent-truth set (made in ``tmp`` unless ``folder``)."""
    import yaml

    if folder is None:
        folder = tmp / "truthsim"
        cmd = [sys.executable, "-m", "truthsim.make_cases", str(folder), *(["--short"] if short else [])]
        subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    manifest = yaml.safe_load((folder / "cases.yaml").read_text())["cases"]
    return [(c["name"], float(c["duration"]), folder / c["log"], folder / c["vehicle"]) for c in manifest]


def table(label: str, logs: list[tuple[str, float, Path, Path]], processes: int, tmp: Path) -> list[tuple]:
    print(f"\n{label} (load average before {load()})")
    print("| log | length s | wall s | CPU s | exit | verdict | simulations |")
    print("|---|---|---|---|---|---|---|")
    rows = []
    for name, length, csv, veh in logs:
        r = diagnose_cli(csv, veh, processes, tmp / f"{abs(hash(name))}.json")
        rows.append((label, name, length, r["wall"], r["cpu"]))
        cells = [name, f"{length:.1f}", f"{r['wall']:.2f}", f"{r['cpu']:.2f}", r["rc"], r["verdict"], r["sims"]]
        print("| " + " | ".join(str(c) for c in cells) + " |", flush=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", choices=("testset", "truthsim", "both"), default="both")
    ap.add_argument("--cases", help="comma-separated test-set case names (default: DEFAULT_CASES)")
    ap.add_argument("--all", action="store_true", help="every test-set case (without a plug-in)")
    ap.add_argument("--truth-dir", type=Path, help="an independent-truth set already made (default: made here)")
    ap.add_argument("--truth-short", action="store_true", help="make the independent-truth set with --short")
    ap.add_argument("--processes", type=int, default=2, help="the CLI's --processes (default 2)")
    args = ap.parse_args(argv)
    compileall.compile_dir(ROOT / "awd_sim", quiet=1)  # what make bytecode does (module doc)
    names = None if args.all else set(args.cases.split(",") if args.cases else DEFAULT_CASES)
    print(f"load average at start: {load()} on {os.cpu_count()} cores; target: a 20-25 s log <= {TARGET_S:g} s")
    print(f"machine reference (a fixed Python loop, best of 3): {reference_s():.3f} s")
    rows: list[tuple] = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        logs = {}
        if args.set in ("testset", "both"):
            logs["testset"] = testset_logs(tmp, names)
        if args.set in ("truthsim", "both"):
            logs["truthsim"] = truthsim_logs(args.truth_dir, tmp, args.truth_short)
        first = next(iter(logs.values()))[0]
        warm = diagnose_cli(first[2], first[3], args.processes, tmp / "warm.json")
        print(f"first diagnosis (kernel cache load or compile, not in the tables): {warm['wall']:.2f} s")
        for label, sel in logs.items():
            rows += table(label, sel, args.processes, tmp)
    for label in logs:
        mine = [r for r in rows if r[0] == label]
        long = [r for r in mine if 20.0 <= r[2] <= 25.0]
        worst = (
            f"max wall {max(r[3] for r in long):.2f} s, max CPU {max(r[4] for r in long):.2f} s over {len(long)} logs "
            "of 20-25 s" if long else "no log of 20-25 s"
        )  # fmt: skip
        print(f"{label}: {worst}; max wall {max(r[3] for r in mine):.2f} s over all {len(mine)} logs")
    print(f"load average after: {load()}; machine reference: {reference_s():.3f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
