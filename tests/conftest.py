"""Shared fixtures: the reference params files; a truthsim case diagnosed through the CLI."""

from __future__ import annotations

from pathlib import Path

import pytest

from awd_sim.params import load_scenario, load_vehicle

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / "params"


@pytest.fixture(scope="session")
def ice():
    return load_vehicle(PARAMS / "ice_suv.yaml")


@pytest.fixture(scope="session")
def vf8():
    return load_vehicle(PARAMS / "vf8.yaml")


def scenario(name: str, **changes):
    import dataclasses

    sc = load_scenario(PARAMS / "scenarios" / f"{name}.yaml")
    return dataclasses.replace(sc, **changes) if changes else sc


def diagnose_truth_case(tmp_path: Path, case: str, *extra: str, short: bool = True) -> tuple[int, dict]:
    """The independent-truth ``case`` (``truthsim.make_cases``, ``--short`` unless ``short`` is False) written to
    ``tmp_path`` and diagnosed as a user would, ``awd-sim diagnose LOG --vehicle V --quiet --json OUT`` with
    ``extra`` options: (exit code, the JSON)."""
    import json

    from awd_sim.cli import main
    from truthsim.make_cases import main as make

    make([str(tmp_path), *(["--short"] if short else []), "--only", case])
    out = tmp_path / "d.json"
    log, veh = tmp_path / f"{case}.csv", tmp_path / f"{case}.vehicle.yaml"
    code = main(["diagnose", str(log), "--vehicle", str(veh), *extra, "--quiet", "--json", str(out)])
    return code, json.loads(out.read_text())


@pytest.fixture
def catalogue_restored():
    """Effect plug-ins register in the process-wide catalogue; a test that loads one restores it afterwards."""
    from awd_sim.effects import CATALOGUE

    before = dict(CATALOGUE)
    yield
    CATALOGUE.clear()
    CATALOGUE.update(before)
