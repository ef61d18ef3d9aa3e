"""The finish watchdog of a lockstep node (awd_sim.nodes.lockstep.Lockstep._stuck) ends a process whose
middleware call never returns, with the exit code saying whether its messages were delivered."""

import subprocess
import sys

import pytest

_CODE = """
import types
from awd_sim.nodes.lockstep import Lockstep
Lockstep._stuck(types.SimpleNamespace(name="awd_controller", step_timeout=10.0), [{stage!r}])
print("not reached")
"""


@pytest.mark.parametrize(("stage", "code", "what"), [("closing", 0, "teardown"), ("delivering", 1, "delivery check")])
def test_a_node_stuck_after_its_last_step_exits_saying_whether_it_delivered(stage, code, what):
    out = subprocess.run([sys.executable, "-c", _CODE.format(stage=stage)], capture_output=True, text=True, timeout=60)
    assert out.returncode == code, out.stderr
    assert "not reached" not in out.stdout
    assert f"awd_sim awd_controller: {what} did not return within 20 s after the last step" in out.stderr
    assert f"exiting with {code}" in out.stderr
