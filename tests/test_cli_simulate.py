"""`awd-sim simulate`: writes a loss-free table and a summary; bad input exits 2 before simulating."""

from __future__ import annotations

import json

import numpy as np
import yaml

from awd_sim.cli import main
from awd_sim.conventions import TABLE_COLUMNS
from awd_sim.params import load_scenario, load_vehicle
from awd_sim.simulation import simulate
from awd_sim.table import load_csv
from tests.conftest import PARAMS


def _short_scenario(tmp_path, **changes):
    raw = yaml.safe_load((PARAMS / "scenarios" / "ice_slalom_4wd.yaml").read_text())
    raw["/**"]["ros__parameters"]["scenario"].update(duration=1.0, steer_start=0.2, **changes)
    p = tmp_path / "short.yaml"
    p.write_text(yaml.safe_dump(raw))
    return p


def test_simulate_writes_every_canonical_column_and_a_summary(tmp_path, capsys):
    sc = _short_scenario(tmp_path)
    rc = main(["simulate", "--vehicle", str(PARAMS / "ice_suv.yaml"), "--scenario", str(sc), "--out", str(tmp_path)])
    assert rc == 0
    table = load_csv(tmp_path / "ice_slalom_4wd.csv")
    assert tuple(table.columns) == TABLE_COLUMNS
    dt = load_scenario(sc).cosim_step
    assert len(table) == round(1.0 / dt) + 1 and np.isfinite(table.to_numpy()).all()
    summary = json.loads((tmp_path / "ice_slalom_4wd.summary.json").read_text())
    assert summary["peak_ay_mps2"] > 0.0
    assert "peak_ay_mps2" in capsys.readouterr().out


def test_bad_vehicle_file_exits_2_naming_file_and_key(tmp_path, capsys):
    raw = yaml.safe_load((PARAMS / "ice_suv.yaml").read_text())
    raw["/**"]["ros__parameters"]["vehicle"]["body"]["mass"] = -5.0
    bad = tmp_path / "bad_vehicle.yaml"
    bad.write_text(yaml.safe_dump(raw))
    rc = main(["simulate", "--vehicle", str(bad), "--scenario", str(_short_scenario(tmp_path)), "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2
    assert "bad_vehicle.yaml" in err and "vehicle.body.mass" in err
    assert not (tmp_path / "ice_slalom_4wd.csv").exists()


_BLOW_UP = """
import math
from awd_sim.effects import Effect, EffectParam


def blow_up(b, p):
    \"\"\"A broken user effect: a yaw moment that turns infinite at t >= t_fail.\"\"\"
    return 0.0, 0.0, math.inf if b.t >= p["t_fail"] else 0.0


EFFECT = Effect(name="blow_up", summary="a broken plug-in", equation="M_z = inf for t >= t_fail", signature="",
                params=(EffectParam("t_fail", "s", 0.0, 100.0, 0.5, "time it fails"),), wrench=blow_up)
"""


def test_run_that_turns_non_finite_keeps_the_partial_table(tmp_path, capsys, catalogue_restored):
    plugin = tmp_path / "blow_up.py"
    plugin.write_text(_BLOW_UP)
    data = yaml.safe_load((PARAMS / "ice_suv.yaml").read_text())
    data["/**"]["ros__parameters"]["effects"]["blow_up"] = {"plugin": str(plugin), "enabled": True, "t_fail": 0.5}
    vehicle = tmp_path / "broken.yaml"
    vehicle.write_text(yaml.safe_dump(data, sort_keys=False))
    sc = _short_scenario(tmp_path)
    rc = main(["simulate", "--vehicle", str(vehicle), "--scenario", str(sc), "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 1 and "chassis state '" in err and ("is nan" in err or "is inf" in err) and "at t = 0.51" in err
    partial = load_csv(tmp_path / "ice_slalom_4wd.csv")
    dt = load_scenario(sc).cosim_step
    assert 0.5 - dt <= partial.t.iloc[-1] <= 0.5 + dt
    full = simulate(load_vehicle(PARAMS / "ice_suv.yaml"), load_scenario(sc)).table
    assert partial.equals(full.iloc[: len(partial)])  # every row written is a correct row (the effect acted 0)
