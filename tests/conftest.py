"""Shared fixtures: the default rotor model and its trims (computed once per session)."""

import pytest

from fmu_rotor.model import RotorModel
from fmu_rotor.trim import TRIM_SPEEDS_KT, trim_all


@pytest.fixture(scope="session")
def model():
    return RotorModel()


@pytest.fixture(scope="session")
def trims(model):
    return {t.speed_kt: t for t in trim_all(model, TRIM_SPEEDS_KT)}
