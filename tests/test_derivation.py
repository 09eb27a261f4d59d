"""Blade equations: kernel (Kane) vs symbolic Lagrange, and vs the seed's legible terms."""

import math

import numpy as np
import pytest

sp = pytest.importorskip("sympy")

from fmu_rotor import kernel  # noqa: E402
from fmu_rotor.derivation import lagrange_equations, seed_term_checks  # noqa: E402
from fmu_rotor.params import RotorParams  # noqa: E402


def _numeric_equations(p: RotorParams):
    d = lagrange_equations()
    P = d["params"]
    vals = {P["m"]: p.m_blade_kg, P["I_b"]: p.I_b_kgm2, P["I_theta"]: p.I_theta_kgm2,
            P["x_c"]: p.x_c_m, P["y_c"]: p.y_c_m, P["e_beta"]: p.e_beta_m,
            P["e_zeta"]: p.e_zeta_m, P["e_theta"]: p.e_theta_m, P["Omega"]: p.omega_rad_s,
            P["K_beta"]: p.K_beta_Nm_rad, P["K_zeta"]: p.K_zeta_Nm_rad,
            P["K_theta"]: p.K_theta_Nm_rad, P["C_beta"]: p.C_beta_Nms_rad,
            P["C_zeta"]: p.C_zeta_Nms_rad, P["C_theta"]: p.C_theta_Nms_rad,
            P["beta_p"]: p.precone_rad}
    syms = [*d["q"], *d["qd"], *d["qdd"], d["th"], d["thd"]]
    return sp.lambdify(syms, [e.subs(vals) for e in d["eqs"]], "numpy")


@pytest.mark.parametrize("params", [
    RotorParams(),
    # unequal hinge offsets exercise every link of the chain
    RotorParams(e_beta_m=0.3, e_zeta_m=0.6, e_theta_m=0.9, x_c_m=0.05, C_beta_Nms_rad=50.0),
])
def test_kernel_equals_lagrange_in_vacuo(params):
    """With zero air density, the kernel's accelerations satisfy Lagrange's equations.

    Tolerance: the equation terms are O(1e4) N m; 1e-8 relative is rounding in both forms.
    """
    f = _numeric_equations(params)
    K = kernel.kernel_constants(params).copy()
    K[kernel.RHO_] = 0.0
    rng = np.random.default_rng(7)
    om = params.omega_rad_s
    for _ in range(20):
        beta, zeta, theta = rng.uniform(-0.4, 0.4, 3)
        bd, zd, thd = rng.uniform(-3.0, 3.0, 3)
        u = np.r_[rng.uniform(-0.3, 0.3, 3), 0.0, 0.0]
        psi = rng.uniform(0, 2 * math.pi)
        out = kernel.blade_eval(psi, beta, zeta, theta, bd, zd, thd, u, np.zeros(3), K)
        c, s = math.cos(psi), math.sin(psi)
        vth = u[0] + u[1] * c + u[2] * s
        vd = om * (-u[1] * s + u[2] * c)
        vdd = -om * om * (u[1] * c + u[2] * s)
        res = f(beta, zeta, theta + vth, bd, zd, thd + vd, out[0], out[1], out[2] + vdd,
                theta, thd)
        scale = params.K_beta_Nm_rad + params.K_zeta_Nm_rad
        assert np.max(np.abs(res)) < 1e-8 * scale


@pytest.mark.parametrize("row", seed_term_checks(), ids=lambda r: r["name"])
def test_seed_legible_terms(row):
    """Each legible seed term agrees with the derivation, or differs by the documented amount."""
    diff = sp.simplify(sp.expand_trig(row["derived"] - row["seed"] - row["deviation"]))
    assert diff == 0
    if row["deviation"] != 0:
        assert row["note"], "every deviation from the seed is documented"


def test_most_seed_terms_agree_exactly():
    rows = seed_term_checks()
    agree = [r for r in rows if r["deviation"] == 0]
    assert len(rows) >= 25 and len(agree) >= 19
