"""Start-up time of the ``awd-sim`` CLI (issue 18 target: ``--help`` and ``<cmd> --help`` in <= 1 s).

    .venv/bin/python bench/bench_startup.py [--runs N]

Runs ``python -m awd_sim.cli [CMD] --help`` as a subprocess N times (default 5) per command and prints the median
and maximum wall time, with the load average (the machine is shared). Before issue 18 the parser's module imported
scipy.signal (ISO 18571 metrics), pandas, numba and the compiled models at start-up: 5.5 s measured by a user.
Prints figures; asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

COMMANDS = ("", "simulate", "run", "compare", "diagnose", "fit", "calibrate", "import", "bag info", "sweep")
TARGET_S = 1.0


def wall(cmd: str) -> float:
    """Wall time [s] of one ``python -m awd_sim.cli CMD --help`` (exit status checked)."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "awd_sim.cli", *cmd.split(), "--help"], check=True, capture_output=True)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    print(f"load average before: {'/'.join(f'{x:.2f}' for x in os.getloadavg())} ({os.cpu_count()} cores)")
    print("| command | median s | max s |")
    print("|---|---|---|")
    worst = 0.0
    for cmd in COMMANDS:
        try:
            ts = [wall(cmd) for _ in range(args.runs)]
        except subprocess.CalledProcessError:
            print(f"| awd-sim {cmd} --help | (no such command) | |")
            continue
        med = statistics.median(ts)
        worst = max(worst, med)
        print(f"| awd-sim {cmd + ' ' if cmd else ''}--help | {med:.3f} | {max(ts):.3f} |")
    print(f"worst median {worst:.3f} s; target <= {TARGET_S:.0f} s: {'met' if worst <= TARGET_S else 'NOT met'}")
    print(f"load average after: {'/'.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
