"""The raw RAV4 CAN log (../shared/realdata, not part of the repo; CI has it, so a missing file fails), decoded with
the Toyota DBC through params/channels/rav4_2017_can.yaml, reproduces the shipped canonical CSV (made by
to_canonical.py with hand-written bit layouts) to the CAN resolution, and every workbench path accepts the raw log."""

from __future__ import annotations

import math

import cantools
import numpy as np
import pandas as pd
import pytest

from awd_sim.bag.importer import bag_to_table
from awd_sim.cli import main
from awd_sim.table import load_csv
from awd_sim.workbench.cli_io import load_any_measurement
from awd_sim.workbench.estimators.lateral import log_steer_ratio
from awd_sim.workbench.formats import load_log_table
from tests.conftest import PARAMS, ROOT

REALDATA = ROOT.parent / "shared" / "realdata" / "comma2k19"  # = Path(__file__).resolve().parents[2] / "shared/..."
LOG = REALDATA / "rav4_2017_seg40.candump.log"
DBC = REALDATA / "dbc" / "toyota_2017.dbc"
CANONICAL = REALDATA / "rav4_2017_seg40_canonical.csv"
MAP = PARAMS / "channels" / "rav4_2017_can.yaml"
EXTRA_DBC = PARAMS / "channels" / "rav4_2017_extra.dbc"

# SI value per unit of the DBC signal, written out here (not taken from the code under test):
KMH, DEG, RPM, RADIUS, RATIO = 1 / 3.6, math.pi / 180, 2 * math.pi / 60, 0.35, 16.88
#: canonical signal -> (DBC message, signal, SI per DBC unit): one DBC step (its factor) in SI is the resolution
RESOLUTION_OF = {
    "throttle": ("GAS_PEDAL", "GAS_PEDAL", 1.0),
    "brake": ("BRAKE_MODULE", "BRAKE_PRESSED", 1.0),
    "steer": ("STEER_ANGLE_SENSOR", "STEER_FRACTION", DEG / RATIO),
    "vx": ("WHEEL_SPEEDS", "WHEEL_SPEED_FL", KMH),
    "ax": ("KINEMATICS", "ACCEL_X", 1.0),
    "ay": ("KINEMATICS", "ACCEL_Y", 1.0),
    "yaw_rate": ("KINEMATICS", "YAW_RATE", DEG),
    **{
        f"wheel_speed_{w}": ("WHEEL_SPEEDS", f"WHEEL_SPEED_{w.upper()}", KMH / RADIUS) for w in ("fl", "fr", "rl", "rr")
    },
    "engine_speed": ("ENGINE_RPM", "RPM", RPM),
}


def test_the_raw_log_and_its_dbc_are_present():
    assert LOG.is_file() and DBC.is_file(), f"{LOG}, {DBC}: the real RAV4 CAN log must be present (../shared)"


@pytest.fixture(scope="module")
def imported() -> pd.DataFrame:
    return load_log_table(LOG, MAP, [DBC])


def _resolution(name: str) -> float:
    dbs = [cantools.database.load_file(str(p), strict=False) for p in (DBC, EXTRA_DBC)]
    msg_name, sig_name, si = RESOLUTION_OF[name]
    msg = next(m for db in dbs for m in db.messages if m.name == msg_name)
    return abs(msg.get_signal_by_name(sig_name).scale) * si


def test_raw_can_reproduces_the_canonical_csv_within_half_the_can_resolution(imported):
    ref = pd.read_csv(CANONICAL)
    assert list(imported.columns) == list(ref.columns)  # every signal the CSV has, nothing it lacks
    assert len(imported) == len(ref) == 2998
    assert np.max(np.abs(imported["t"] - ref["t"])) < 1e-6  # same grid (50 Hz over the channels' overlap)
    for name in RESOLUTION_OF:
        dev = np.max(np.abs(imported[name].to_numpy() - ref[name].to_numpy()))
        # the CSV is written with 6 significant digits: allow that rounding on top of half a CAN step
        allowed = 0.5 * _resolution(name) + 5e-6 * float(np.max(np.abs(ref[name])))
        assert dev <= allowed, f"{name}: max deviation {dev:.3g} > {allowed:.3g} (resolution {_resolution(name):.3g})"
        assert np.isfinite(imported[name]).all(), name  # no gap in this log


def test_the_steer_ratio_and_rolling_radius_come_from_the_map(tmp_path, imported):
    """Change the ratio and radius in the map, not in code: steer and wheel speeds scale with them."""
    text = MAP.read_text().replace("scale: 1/16.88", "scale: 1/14.5").replace("1/(0.35 m)", "1/(0.36 m)")
    other = tmp_path / "map.yaml"
    other.write_text(text.replace("dbc: [rav4_2017_extra.dbc]", f"dbc: [{EXTRA_DBC}]"))
    t = load_log_table(LOG, other, [DBC])
    big = imported["steer"].abs() > 1e-3
    assert np.allclose(t["steer"][big] / imported["steer"][big], 16.88 / 14.5, rtol=1e-12)
    assert np.allclose(t["wheel_speed_fl"] / imported["wheel_speed_fl"], 0.35 / 0.36, rtol=1e-12)
    assert log_steer_ratio(LOG, channels=other) == pytest.approx(14.5)


def test_import_writes_the_canonical_csv_and_a_bag(tmp_path, capsys, imported):
    csv, bag = tmp_path / "rav4.csv", tmp_path / "rav4_bag"
    assert main(["import", str(LOG), "--channels", str(MAP), "--dbc", str(DBC), "--out", str(csv)]) == 0
    assert main(["import", str(LOG), "--channels", str(MAP), "--dbc", str(DBC), "--out", str(bag)]) == 0
    assert "2998 rows, 59.94 s at 50 Hz" in capsys.readouterr().out
    pd.testing.assert_frame_equal(load_csv(csv), imported, check_exact=True)
    from_bag = bag_to_table(bag)
    assert list(from_bag.columns) == list(imported.columns)
    assert np.max(np.abs(from_bag["vx"].to_numpy() - imported["vx"].to_numpy())) == 0.0


def test_a_log_without_the_dbc_naming_the_message_is_one_line_exit_2(tmp_path, capsys):
    code = main(["import", str(LOG), "--channels", str(MAP), "--out", str(tmp_path / "x.csv")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len([e for e in err if e.startswith("error:")]) == 1
    assert str(MAP) in err[0] and "STEER_ANGLE_SENSOR" in err[0] and "Traceback" not in "\n".join(err)


def test_a_signal_missing_from_the_dbc_names_the_map_and_the_signal(tmp_path, capsys):
    bad = tmp_path / "map.yaml"
    text = MAP.read_text().replace("ENGINE_RPM.RPM", "ENGINE_RPM.RPM_TYPO")
    bad.write_text(text.replace("dbc: [rav4_2017_extra.dbc]", f"dbc: [{EXTRA_DBC}]"))
    assert main(["import", str(LOG), "--channels", str(bad), "--dbc", str(DBC), "--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "signals.engine_speed" in err and "RPM_TYPO" in err


def test_the_workbench_loads_the_raw_log_like_the_canonical_csv(imported):
    raw = load_any_measurement(LOG, MAP, [DBC])
    csv = load_any_measurement(CANONICAL)
    assert raw.dt == csv.dt and len(raw.table) == len(csv.table)
    for name in ("vx", "yaw_rate", "engine_speed"):
        assert np.nanmax(np.abs(raw.table[name] - csv.table[name])) <= 0.5 * _resolution(name) + 1e-3


def test_compare_accepts_the_raw_can_log_with_channels_and_dbc(tmp_path, capsys):
    import json

    out = tmp_path / "cmp.json"
    args = ["compare", str(LOG), "--channels", str(MAP), "--dbc", str(DBC), "--vehicle", str(PARAMS / "rav4_2017.yaml")]
    main([*args, "--json", str(out), "--quiet"])
    assert "longitudinal: following measured vx" in capsys.readouterr().out
    vx = json.loads(out.read_text())["signals"]["vx"]
    assert vx["r"] > 0.99 and vx["nrmse"] < 0.03  # as with the canonical CSV (tests/test_realdata_rav4.py)
