"""Shared fixtures: the default rotor model, its trims and the FMUs (once per session)."""

import json

import pytest

from cosim.fmu_build import build_fmus
from fmu_rotor.model import RotorModel
from fmu_rotor.trim import TRIM_SPEEDS_KT, trim_all


@pytest.fixture(scope="session")
def model():
    return RotorModel()


@pytest.fixture(scope="session")
def trims(model):
    return {t.speed_kt: t for t in trim_all(model, TRIM_SPEEDS_KT)}


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory, trims):
    d = tmp_path_factory.mktemp("fmus")
    trim_path = d / "trim.json"
    model = RotorModel()
    trim_path.write_text(json.dumps({"steps_per_rev": model.steps_per_rev,
                                     "conditions": [trims[v].to_json() for v in sorted(trims)]}))
    build_fmus(d, trim_path)
    return d


@pytest.fixture(scope="session")
def rotor_fmu(fmu_dir):
    return fmu_dir / "EC145Rotor.fmu"
