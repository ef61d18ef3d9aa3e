"""One output folder, one run (issue 20 E): a second ``awd-sim run`` on the folder another run records into fails at
once with exit 2 and one line naming the folder (the claim is an flock held by the first run and its nodes, not a
check-then-create race), and every run writes its node logs into a folder of its own."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from awd_sim.launcher import pick_domain_id
from tests.test_graph_launcher import ROOT, VEHICLE, scenario_file

BAG = "ice_suv__ice_slalom_4wd"


def _cli_run(sc: Path, out: Path, domain: int, *extra: str) -> subprocess.Popen:
    argv = [sys.executable, "-m", "awd_sim.cli", "run", "--vehicle", str(VEHICLE), "--scenario", str(sc)]
    argv += ["--out", str(out), "--domain-id", str(domain), "--quiet", *extra]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_a_second_run_on_the_out_folder_of_a_running_one_exits_2_naming_it(tmp_path):
    sc = scenario_file(tmp_path, 60.0)
    out = tmp_path / "out"
    first = _cli_run(sc, out, pick_domain_id(61))
    try:
        deadline = time.monotonic() + 90
        while not ((log := next((out / f"{BAG}.logs").glob("*/recorder.log"), None)) and "progress" in log.read_text()):
            assert time.monotonic() < deadline and first.poll() is None, first.communicate()
            time.sleep(0.1)
        before = {p: p.stat().st_mtime_ns for p in log.parent.iterdir()}
        # with --overwrite too: the second run must not replace the bag being recorded
        second = _cli_run(sc, out, pick_domain_id(62), "--overwrite")
        _, err = second.communicate(timeout=120)
        assert second.returncode == 2, err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and str(out / BAG) in lines[0] and "another awd-sim run" in lines[0], err
        assert "Traceback" not in err
        assert first.poll() is None, "the first run was disturbed"
        assert [p.name for p in (out / f"{BAG}.logs").iterdir() if p.is_dir()] == [log.parent.name]
        assert all(p.stat().st_mtime_ns >= before[p] for p in before)  # its logs are its own, still written
        assert (out / BAG / "metadata.yaml").is_file()
    finally:
        if first.poll() is None:
            first.send_signal(signal.SIGTERM)
        first.communicate(timeout=60)
    assert first.returncode == 143
