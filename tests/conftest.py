"""Shared fixtures: the reference params files."""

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


@pytest.fixture
def catalogue_restored():
    """Effect plug-ins register in the process-wide catalogue; a test that loads one restores it afterwards."""
    from awd_sim.effects import CATALOGUE

    before = dict(CATALOGUE)
    yield
    CATALOGUE.clear()
    CATALOGUE.update(before)
