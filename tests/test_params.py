import math

import pytest

from fmu_rotor.params import PARAM_INDEX, RotorParams


def test_defaults_are_table1():
    p = RotorParams()
    table1 = {"R_m": 5.5, "R1_m": 0.718 * 5.5, "R2_m": 0.827 * 5.5, "e_beta_m": 0.65,
              "e_zeta_m": 0.8, "e_theta_m": 0.8, "e_air_m": 0.8, "y_c_m": 2.2, "x_c_m": -0.038,
              "x_aero_m": -0.03, "chord_m": 0.325, "flap_chord_m": 0.05, "h_hub_m": 1.5,
              "m_blade_kg": 37.0, "M_h_kg": 3000.0, "K_beta_Nm_rad": 20000.0,
              "C_beta_Nms_rad": 0.0, "K_zeta_Nm_rad": 13000.0, "C_zeta_Nms_rad": 280.0,
              "K_theta_Nm_rad": 5000.0, "C_theta_Nms_rad": 4.75, "I_b_kgm2": 71.0,
              "I_theta_kgm2": 0.25, "rho_kg_m3": 1.225, "lift_slope_rad": 5.73, "Cd0": 0.0079,
              "Cd2": 0.4, "Cm0": -0.02, "g_m_s2": 9.81}
    for k, v in table1.items():
        assert getattr(p, k) == pytest.approx(v, rel=1e-15), k
    # Table 1 gives Omega in Hz
    assert p.omega_rad_s == pytest.approx(2 * math.pi * 6.39)


def test_derived_figures_match_reference_note():
    p = RotorParams()
    assert p.tip_speed_m_s == pytest.approx(220.8, abs=0.05)
    assert p.solidity == pytest.approx(0.0752, abs=5e-5)
    assert p.weight_N == pytest.approx(29430.0)


@pytest.mark.parametrize("name,value", [
    ("R_m", -1.0), ("chord_m", 0.0), ("m_blade_kg", float("nan")), ("K_beta_Nm_rad", -5.0),
    ("R1_m", 5.0), ("e_air_m", 4.0), ("flap_chord_m", 0.4), ("rho_kg_m3", float("inf")),
    ("e_zeta_m", 0.5), ("twist_rad", 1.0)])
def test_invalid_value_names_the_field(name, value):
    with pytest.raises(ValueError, match=name):
        RotorParams(**{name: value})


def test_packed_layout_follows_field_order():
    p = RotorParams(R_m=6.0, R1_m=4.0, R2_m=5.0)
    arr = p.as_array()
    assert arr[PARAM_INDEX["R_m"]] == 6.0
    assert arr[PARAM_INDEX["R2_m"]] == 5.0
    assert len(arr) == len(RotorParams.describe())
    assert all(row["doc"] and row["unit"] for row in RotorParams.describe())
