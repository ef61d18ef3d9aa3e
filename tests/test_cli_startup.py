"""``awd-sim --help`` and ``awd-sim <cmd> --help`` import no heavy module (issue 18; timing: bench/bench_startup.py)."""

from __future__ import annotations

import subprocess
import sys

HEAVY = ("numpy", "pandas", "scipy", "numba", "matplotlib", "rclpy", "awd_sim.models", "awd_sim.simulation")

_PROBE = """
import contextlib, io, sys
from awd_sim.cli import main
for argv in ([], ["simulate"], ["diagnose"], ["calibrate"], ["import"], ["bag", "info"], ["sweep"]):
    with contextlib.redirect_stdout(io.StringIO()) as out:
        try:
            main([*argv, "--help"])
        except SystemExit as e:
            assert e.code == 0, (argv, e.code)
    assert "usage: awd-sim" in out.getvalue(), argv
print(",".join(sorted({m.split(".")[0] if not m.startswith("awd_sim") else m for m in sys.modules})))
"""


def test_help_of_every_command_imports_no_numeric_plotting_or_ros_module():
    out = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, check=True).stdout
    loaded = set(out.strip().split(","))
    assert not [m for m in HEAVY if m in loaded or any(x.startswith(m + ".") for x in loaded)]
