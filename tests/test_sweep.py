"""``awd-sim sweep``: a full-factorial grid, one row of summary figures per point (awd_sim.sweep, issue 18)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pandas as pd
import pytest

from awd_sim.cli import main
from awd_sim.executor import DaskExecutor, SerialExecutor
from awd_sim.simulation import simulate, summary
from awd_sim.sweep import parse_grid, sweep
from tests.conftest import PARAMS, scenario


def _with(v, mass: float, mu: float):
    return dataclasses.replace(
        v, body=dataclasses.replace(v.body, mass=mass), tire=dataclasses.replace(v.tire, peak_friction=mu)
    )


def _figures_equal(row, expected: dict) -> bool:
    """Every figure of ``expected`` (a summary(); None = undefined) equals the row's exactly (NaN for None)."""
    for k, x in expected.items():
        got = getattr(row, k)
        if x is None:
            if not math.isnan(got):
                return False
        elif got != x:
            return False
    return True


def test_two_by_two_grid_gives_four_rows_equal_to_single_runs(ice):
    sc = scenario("ice_slalom_4wd", duration=2.0)
    table = sweep(ice, sc, parse_grid("body.mass=1800:2000:2, tire.peak_friction=0.9:1.0:2", ice), 2)
    assert len(table) == 4 and list(table.columns[:2]) == ["body.mass", "tire.peak_friction"]
    grid = [(1800, 0.9), (1800, 1.0), (2000, 0.9), (2000, 1.0)]  # the first item varies slowest
    peaks = set()
    for row, (m, mu) in zip(table.itertuples(index=False), grid, strict=True):
        assert (row[0], row[1]) == (m, mu) and row.error == ""
        assert _figures_equal(row, summary(simulate(_with(ice, m, mu), sc).table, sc))
        peaks.add(row.peak_yaw_rate_radps)
    assert len(peaks) == 4  # the points differ: the grid reached the vehicles


def test_scenario_axis_sets_the_scenario_of_each_point(vf8):
    sc = scenario("vf8_0_100_50_50", duration=2.0)
    table = sweep(vf8, sc, parse_grid("scenario.torque_split_front=0.2:0.8:2,scenario.throttle=0.5:1:2", vf8, sc), 1)
    assert table[["scenario.torque_split_front", "scenario.throttle"]].values.tolist() == [
        [0.2, 0.5], [0.2, 1.0], [0.8, 0.5], [0.8, 1.0]]  # fmt: skip
    for row in table.itertuples(index=False):
        point = dataclasses.replace(sc, torque_split_front=row[0], throttle=row[1])
        assert row.error == "" and _figures_equal(row, summary(simulate(vf8, point).table, point))
    assert table["final_speed_mps"].iloc[1] > table["final_speed_mps"].iloc[0]  # full throttle, faster


def test_swept_effect_parameter_switches_the_effect_on(ice):
    sc = scenario("ice_acceleration_4wd", duration=2.0)
    off = dataclasses.replace(ice, effects={**ice.effects, "aero_drag": dataclasses.replace(
        ice.effects["aero_drag"], enabled=False)})  # fmt: skip
    table = sweep(off, sc, parse_grid("effects.aero_drag.drag_coefficient=0.1:1.5:2", off), 1)
    assert table["final_speed_mps"].iloc[0] > table["final_speed_mps"].iloc[1]  # more drag, slower


def test_sweep_on_a_dask_local_cluster_equals_the_serial_sweep(ice):
    pytest.importorskip("dask.distributed")
    sc = scenario("ice_slalom_4wd", duration=1.0)
    axes = parse_grid("body.mass=1800:2200:3,scenario.target_speed=12:16:2", ice, sc)
    serial = sweep(ice, sc, axes, SerialExecutor())
    with DaskExecutor(local_workers=2) as ex:
        dask = sweep(ice, sc, axes, ex)
    pd.testing.assert_frame_equal(dask, serial, check_exact=True)


def _short_scenario(tmp_path: Path) -> Path:
    text = (PARAMS / "scenarios" / "ice_slalom_4wd.yaml").read_text().replace("duration: 12.0", "duration: 1.0")
    f = tmp_path / "short.yaml"
    f.write_text(text)
    return f


def test_sweep_command_writes_one_parquet_row_per_point(tmp_path, capsys):
    out = tmp_path / "grid.parquet"
    argv = ["sweep", "--vehicle", str(PARAMS / "ice_suv.yaml"), "--scenario", str(_short_scenario(tmp_path)),
            "--grid", "body.mass=1800:2200:3,tire.peak_friction=1.0", "--out", str(out), "--quiet"]  # fmt: skip
    assert main(argv) == 0
    table = pd.read_parquet(out)
    assert table["body.mass"].tolist() == [1800.0, 2000.0, 2200.0] and (table["tire.peak_friction"] == 1.0).all()
    assert (table["error"] == "").all() and table["peak_ay_mps2"].notna().all()
    assert "3 points (0 failed)" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("grid", "named"),
    [("body.mas=1:2:3", "'body.mas'"), ("body.mass=1800:2000", "'body.mass=1800:2000'"),
     ("body.mass=x:2:2", "'x'"), ("effects.nope.k=1:2:2", "'effects.nope.k'"),
     ("body.mass=1800:2000:0", "N = '0'"), ("body.mass=1:2:2,body.mass=3", "'body.mass' appears twice"),
     ("scenario.nope=1:2:2", "'scenario.nope'"), ("scenario.kind=1", "'scenario.kind': expected a float"),
     ("body.mass=1:inf:2", "'inf'"), ("", "expected PATH=LOW:HIGH:N")],
)  # fmt: skip
def test_bad_grid_is_one_line_naming_it_with_exit_2(tmp_path, capsys, grid, named):
    argv = ["sweep", "--vehicle", str(PARAMS / "ice_suv.yaml"), "--scenario", str(_short_scenario(tmp_path)),
            "--grid", grid, "--out", str(tmp_path / "g.csv")]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: ") and named in err and "Traceback" not in err
    assert not (tmp_path / "g.csv").exists()


def test_bad_output_suffix_is_exit_2(tmp_path, capsys):
    argv = ["sweep", "--vehicle", str(PARAMS / "ice_suv.yaml"), "--scenario", str(_short_scenario(tmp_path)),
            "--grid", "body.mass=1800", "--out", str(tmp_path / "g.xlsx")]  # fmt: skip
    assert main(argv) == 2
    assert "g.xlsx" in capsys.readouterr().err


def test_sweep_command_on_a_scheduler_address_equals_the_serial_command(tmp_path):
    dd = pytest.importorskip("dask.distributed")
    base = ["sweep", "--vehicle", str(PARAMS / "ice_suv.yaml"), "--scenario", str(_short_scenario(tmp_path)),
            "--grid", "body.mass=1800:2200:3", "--quiet"]  # fmt: skip
    with dd.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        assert main([*base, "--out", str(tmp_path / "d.parquet"), "--scheduler", cluster.scheduler_address]) == 0
    assert main([*base, "--out", str(tmp_path / "s.parquet"), "--processes", "1"]) == 0
    got, want = pd.read_parquet(tmp_path / "d.parquet"), pd.read_parquet(tmp_path / "s.parquet")
    pd.testing.assert_frame_equal(got, want, check_exact=True)
