"""Theodorsen flap constants against the reference values and thin-airfoil theory."""

import math

import pytest
from scipy.integrate import quad

from fmu_rotor.theodorsen import flap_constants

E = 0.05 / 0.325


def test_reference_values():
    f = flap_constants(E)
    # reference-formulas.md, to the 4 decimals given there
    assert f.c_h == pytest.approx(0.692, abs=5e-4)
    for name, ref in (("T1", -0.0383), ("T4", -0.3064), ("T5", -0.3649), ("T10", 1.5275),
                      ("T11", 0.6333), ("T12", 0.0205)):
        assert getattr(f, name) == pytest.approx(ref, abs=6e-4), name
    assert f.dCl_ddelta == pytest.approx(3.055, abs=1e-3)
    assert f.dCm_c4_ddelta == pytest.approx(-0.611, abs=1e-3)
    assert f.dCh_ddelta == pytest.approx(-0.0214, abs=1e-4)


@pytest.mark.parametrize("ratio", [0.05, E, 0.25, 0.4])
def test_against_numerical_thin_airfoil(ratio):
    """Glauert's thin-airfoil integrals of the flap camber line, integrated numerically.

    Camber slope dz/dx = -delta aft of the hinge (x = c(1 - E)); with x = c(1 - cos t)/2:
    A0 = -(1/pi) int dz/dx dt, An = (2/pi) int dz/dx cos(n t) dt,
    Cl = pi (2 A0 + A1), Cm_c/4 = pi (A2 - A1) / 4.  quad is accurate to ~1e-12 here.
    """
    th_h = math.acos(1.0 - 2.0 * (1.0 - ratio))

    def slope(t):
        return -1.0 if t > th_h else 0.0

    A0 = -quad(slope, 0, math.pi, points=[th_h])[0] / math.pi
    A1 = 2 / math.pi * quad(lambda t: slope(t) * math.cos(t), 0, math.pi, points=[th_h])[0]
    A2 = 2 / math.pi * quad(lambda t: slope(t) * math.cos(2 * t), 0, math.pi, points=[th_h])[0]
    f = flap_constants(ratio)
    assert f.dCl_ddelta == pytest.approx(math.pi * (2 * A0 + A1), rel=1e-9)
    assert f.dCm_c4_ddelta == pytest.approx(math.pi * (A2 - A1) / 4, rel=1e-9)


def test_bad_ratio():
    with pytest.raises(ValueError, match="flap_chord_ratio"):
        flap_constants(1.2)
