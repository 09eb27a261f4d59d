"""Rotor physics against analytic references: hover, symmetry, harmonics, convergence."""

import math

import numpy as np
import pytest

from fmu_rotor import kernel
from fmu_rotor.analysis import blade_modes, flap_steps, table1_frequency_estimates
from fmu_rotor.harmonics import sliding_harmonics, window_harmonics
from fmu_rotor.model import RotorModel
from fmu_rotor.params import RotorParams
from fmu_rotor.trim import periodic_orbit, trim


def test_hover_is_axisymmetric(model, trims):
    """In hover every blade sits still in the rotating frame and Fz is constant."""
    orb = trims[0.0].orbit
    x = orb.states
    for b in range(1, 4):
        assert np.allclose(x[:, 6 * b:6 * b + 6], x[:, 0:6], atol=1e-10)
    assert np.max(np.abs(x[:, 3:6])) < 1e-9  # rates
    fz = orb.loads[:, kernel.L_FZ]
    assert np.ptp(fz) < 1e-9 * fz.mean()
    assert abs(orb.mean("Mx")) < 1e-6 and abs(orb.mean("My")) < 1e-6


def _bemt_thrust(p, Theta, lam):
    """Blade-element-momentum closed form with root cut-out x0 = e_air / R.

    C_T = (sigma a / 2) [Theta (1 - x0^3) / 3 - lambda (1 - x0^2) / 2].
    """
    x0 = p.e_air_m / p.R_m
    CT = p.solidity * p.lift_slope_rad / 2 * (Theta * (1 - x0**3) / 3
                                               - lam * (1 - x0**2) / 2)
    return CT * p.rho_kg_m3 * p.disc_area_m2 * p.tip_speed_m_s**2


def test_hover_thrust_matches_blade_element_momentum():
    """Hover trim of a stiff blade (Theta = theta_0) vs the closed form, within 1 %.

    Stiff hinges keep beta, zeta and the elastic pitch below 0.2 deg, so the closed form's
    assumptions hold; what remains is the Cd0 share of the normal force (0.14 %) and the
    small-angle lift (measured 0.12 % in all).  The flexible default blade deviates by 3 %
    because its coning (4.9 deg) and lag (-3.0 deg) ahead of the pitch bearing raise the
    chord's pitch to the hub plane by 0.26 deg: a real kinematic coupling, not a defect.
    """
    p = RotorParams(K_beta_Nm_rad=1e7, K_zeta_Nm_rad=1e7, K_theta_Nm_rad=1e5, precone_rad=0.0)
    stiff = RotorModel(p, steps_per_rev=256)  # fine step for the stiff modes
    tr = trim(stiff, 0.0)
    Theta = tr.orbit.loads[0, kernel.L_THETA]
    assert abs(Theta - tr.theta_0) < math.radians(0.1)
    assert tr.Fz_mean == pytest.approx(_bemt_thrust(p, Theta, tr.lambda_i), rel=0.01)
    # and the hover inflow is the momentum value sqrt(C_T / 2) for the weight
    CT_w = p.weight_N / (p.rho_kg_m3 * p.disc_area_m2 * p.tip_speed_m_s**2)
    assert tr.lambda_i == pytest.approx(math.sqrt(CT_w / 2), rel=1e-9)


def test_hover_4rev_is_negligible(trims):
    assert trims[0.0].Fz4_amplitude < 0.01 * trims[100.0].Fz4_amplitude


def test_identical_blades_pass_only_multiples_of_4rev(trims):
    """Harmonics of the total Fz that are not multiples of 4/rev cancel between blades."""
    orb = trims[100.0].orbit
    mean = orb.mean("Fz")
    for n in (1, 2, 3, 5, 6, 7, 9, 10, 11):
        c, s = orb.harmonic("Fz", n)
        assert math.hypot(c, s) < 1e-6 * mean, n
    c, s = orb.harmonic("Fz", 4)
    assert math.hypot(c, s) > 1e-3 * mean  # the 4/rev itself is there


def test_window_harmonics_exact_for_periodic_signal():
    N = 64
    psi = 2 * math.pi * np.arange(N) / N + 0.3
    f = 5 + 2 * np.cos(psi) - 3 * np.sin(4 * psi) + 0.5 * np.cos(4 * psi) + 0.7 * np.sin(9 * psi)
    c0, _ = window_harmonics(f, psi, 0)
    c4, s4 = window_harmonics(f, psi, 4)
    assert c0 == pytest.approx(5.0, abs=1e-13)
    assert c4 == pytest.approx(0.5, abs=1e-13) and s4 == pytest.approx(-3.0, abs=1e-13)
    # the sliding version agrees with it once a revolution is in
    L = 3 * N
    psi_l = 2 * math.pi * np.arange(L) / N
    f_l = 5 + 0.5 * np.cos(4 * psi_l) - 3 * np.sin(4 * psi_l)
    sc, ss = sliding_harmonics(f_l, psi_l, 4, N)
    assert np.isnan(sc[N - 2]) and np.allclose(sc[N - 1:], 0.5) and np.allclose(ss[N - 1:], -3)
    # the ripple filter leaves periodic signals unchanged
    sc8, ss8 = sliding_harmonics(f_l, psi_l, 4, N, smoothing=8)
    assert np.isnan(sc8[N + 5]) and np.allclose(sc8[N + 6:], 0.5) and np.allclose(ss8[N + 6:], -3)


def test_trim_all_speeds(trims, model):
    """Converged at all six speeds with plausible trends."""
    v = sorted(trims)
    assert v == [0.0, 20.0, 40.0, 60.0, 80.0, 100.0]
    for t in trims.values():
        assert t.residual < 1e-6
        assert t.Fz_mean == pytest.approx(model.params.weight_N, rel=0.01)
    th0 = [trims[s].theta_0 for s in v]
    # power bucket: collective falls from hover to a minimum at mid speed, then rises
    i_min = int(np.argmin(th0))
    assert 0 < i_min < 5 and th0[-1] > th0[i_min]
    # longitudinal cyclic (forward stick, negative theta_1s) and shaft tilt grow with speed
    assert all(np.diff([trims[s].theta_1s for s in v]) < 0)
    assert all(np.diff([trims[s].alpha_shaft for s in v]) > 0)
    assert all(np.diff([trims[s].Fz4_amplitude for s in v]) > 0)
    assert 5 < math.degrees(trims[0.0].theta_0) < 16


def test_trim_failure_names_the_speed(model):
    from fmu_rotor.trim import TrimError

    with pytest.raises(TrimError, match="100 kt"):
        trim(model, 100.0, maxiter=1)


def test_step_halving_changes_4rev_below_half_percent(trims):
    """Halving the default RK4 step changes the trimmed 4/rev Fz by < 0.5 % (the issue)."""
    fine = RotorModel(steps_per_rev=2 * RotorModel().steps_per_rev)
    base = trims[100.0]
    tf = trim(fine, 100.0, guess=None)
    rel = abs(tf.Fz4_amplitude - base.Fz4_amplitude) / base.Fz4_amplitude
    assert rel < 0.005
    # and with a flap step applied
    s_coarse = flap_steps(RotorModel(), base)[0].magnitude_N
    s_fine = flap_steps(fine, tf)[0].magnitude_N
    assert abs(s_fine - s_coarse) / s_fine < 0.005


def test_blade_frequencies(model, trims):
    """Linearised hover frequencies vs the Table-1 uncoupled estimates.

    In vacuo, flap and lag are the uncoupled estimates (1 %: only the weak inertial couplings
    differ).  Torsion is stiffened by the flap-torsion inertia coupling -m (y_c - e_beta) x_c
    (estimate 3.22/rev, coupled 3.38/rev); in air the aerodynamic flap-torsion coupling
    raises it further (towards 4/rev), and the flap mode gets its large aerodynamic damping.
    """
    tr = trims[0.0]
    op = tr.operating_point(model)
    est = table1_frequency_estimates(model)
    vac = {m.dof: m for m in blade_modes(model, tr.u, op, in_vacuo=True)}
    air = {m.dof: m for m in blade_modes(model, tr.u, op)}
    assert est["flap"] == pytest.approx(1.14, abs=0.01)
    assert est["lag"] == pytest.approx(0.59, abs=0.01)
    assert vac["flap"].frequency_per_rev == pytest.approx(est["flap"], rel=0.01)
    assert vac["lag"].frequency_per_rev == pytest.approx(est["lag"], rel=0.01)
    assert 3.2 < vac["torsion"].frequency_per_rev < 3.6
    assert air["flap"].damping_ratio > 0.3  # Lock number ~ 13
    assert 3.3 < air["torsion"].frequency_per_rev < 4.0


def test_flap_authority(model, trims):
    """1 deg flap steps: linear, rotationally symmetric, and in the paper's 4000-6000 N range."""
    for v, tr in trims.items():
        sc, ss = flap_steps(model, tr)
        assert 4000 < sc.magnitude_N < 6000, v
        # a 4/rev flap on four identical blades: eta_4s acts like eta_4c rotated by 90 deg
        assert sc.dFz4c_N == pytest.approx(ss.dFz4s_N, rel=2e-3, abs=1.0)
        assert sc.dFz4s_N == pytest.approx(-ss.dFz4c_N, rel=2e-3, abs=1.0)
    neg = flap_steps(model, trims[100.0], amplitude_rad=-math.radians(1.0))[0]
    pos = flap_steps(model, trims[100.0])[0]
    assert neg.magnitude_N == pytest.approx(pos.magnitude_N, rel=0.02)  # near-linear


def test_periodic_orbit_is_periodic(model, trims):
    tr = trims[60.0]
    orb = periodic_orbit(model, tr.u, tr.operating_point(model), tr.orbit.x0)
    assert orb.defect < 1e-10
    assert np.allclose(orb.states[-1], orb.states[0], atol=1e-10)
