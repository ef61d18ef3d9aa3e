"""``awd-sim bag info`` names each topic's publisher node (from msg_conventions/signals.yaml; a bag records none)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from awd_sim.bag.exporter import table_to_bag
from awd_sim.cli import main


def test_bag_info_lists_the_publisher_node_of_each_topic(tmp_path, capsys):
    t = np.arange(0.0, 0.1, 0.01)
    bag = table_to_bag(pd.DataFrame({"t": t, "vx": 1.0 + t, "engine_speed": 100.0, "steer": 0.0}), tmp_path / "b")
    assert main(["bag", "info", str(bag)]) == 0
    lines = {ln.split()[0]: ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("  /")}
    assert "publisher chassis" in lines["/vehicle/twist"] and "publisher chassis" in lines["/clock"]
    assert "publisher powertrain" in lines["/powertrain/state"]
    assert "publisher driver" in lines["/driver/command"]
