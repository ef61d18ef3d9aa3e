"""The README's effect plug-in recipe runs as written: its python, yaml and sh blocks, extracted and executed."""

from __future__ import annotations

import re
import shlex
import shutil
import textwrap
from pathlib import Path

import pandas as pd
import pytest
import yaml

from awd_sim import cli

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.usefixtures("catalogue_restored")


def recipe_blocks() -> dict[str, str]:
    """The fenced blocks of the README's plug-in section, by language (dedented)."""
    text = (ROOT / "README.md").read_text()
    start = text.index("### Add the effect you learned is missing (plug-in)")
    section = text[start : text.index("A torque on a differential carrier", start)]
    blocks = re.findall(r"^( *)```(\w+)\n(.*?)^\1```$", section, flags=re.S | re.M)
    return {lang: textwrap.dedent(body) for _, lang, body in blocks}


def test_readme_plugin_recipe_runs_as_written_and_the_wind_moves_the_car(tmp_path, monkeypatch, capsys):
    blocks = recipe_blocks()
    assert set(blocks) == {"python", "yaml", "sh"}
    plugin = tmp_path / "examples" / "effects" / "side_wind.py"
    plugin.parent.mkdir(parents=True)
    plugin.write_text(blocks["python"])
    vehicle = yaml.safe_load((ROOT / "params" / "ice_suv.yaml").read_text())
    vehicle["/**"]["ros__parameters"]["effects"].update(yaml.safe_load(blocks["yaml"]))
    (tmp_path / "params").mkdir()
    (tmp_path / "params" / "ice_suv_wind.yaml").write_text(yaml.safe_dump(vehicle, sort_keys=False))
    shutil.copytree(ROOT / "params" / "scenarios", tmp_path / "params" / "scenarios")
    argv = shlex.split(blocks["sh"])
    assert argv[0] == "awd-sim"
    monkeypatch.chdir(tmp_path)
    assert cli.main([*argv[1:], "--quiet"]) == 0, capsys.readouterr().err
    out = Path(argv[argv.index("--out") + 1])
    table = pd.read_csv(next(out.glob("*.csv")))
    assert table["y"].abs().iloc[-1] > 0.05  # a straight launch drifts left under the 300 N side wind
