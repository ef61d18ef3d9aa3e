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


_HOLDS_THE_GIL = """
import re, types
from awd_sim.nodes import lockstep

lockstep.SHUTDOWN_GRACE_S, lockstep.GIL_BACKSTOP_S = 0.5, 0.5


class Publisher:  # a middleware call that blocks holding the GIL (a backtracking match never lets it go)
    def wait_for_all_acked(self, timeout):
        return re.match(r"(a+)+$", "a" * 64 + "b") is not None


fake = types.SimpleNamespace(name="chassis", step_timeout=0.5, pubs={"/awd/state": Publisher()}, with_recorder=True,
                             stats=dict, _outside_readers=lambda p: [], _recorder_reads=lambda p: True,
                             close=lambda: None)
fake._stuck = lambda stage: lockstep.Lockstep._stuck(fake, stage)
lockstep.Lockstep.finish(fake)
print("not reached")
"""


def test_a_node_whose_middleware_call_holds_the_gil_is_ended_by_the_backstop():
    """The Python watchdog cannot run while a call holds the GIL; faulthandler's C timer dumps the stacks and ends
    the process (exit 1) at step_timeout + SHUTDOWN_GRACE_S + GIL_BACKSTOP_S."""
    out = subprocess.run([sys.executable, "-c", _HOLDS_THE_GIL], capture_output=True, text=True, timeout=60)
    assert out.returncode == 1, out.stderr
    assert "not reached" not in out.stdout
    assert "Timeout (0:00:01" in out.stderr and "wait_for_all_acked" in out.stderr  # the stuck call, by name
    assert "did not return within" not in out.stderr  # the Python watchdog was starved
