"""The sampled loop (controller/sampled.py): exact sampled plants and the actuator-set test."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from controller.frequency import element_response
from controller.highorder import continuous_window
from controller.identification import MimoModel, TFFit, zoh_basis
from controller.sampled import actuator_set_growth, sampled_element, sampled_plant

TS = 2 * math.pi / 40.15 / 16


def _windowed(num, den):
    return TFFit(np.array(num), np.array(den), 100.0, np.zeros(1),
                 form={"poles": len(den) - 1, "window_samples": 16, "g_num": list(num),
                       "g_den": list(den), "sample_time_s": TS})


def test_sampled_element_is_the_fits_own_windowed_response():
    """The state-space form of a windowed element against the identification's time-domain
    basis (running integrals) for a step, and against its frequency response: round-off."""
    num, den = [30.0, 400.0], [1.0, 4.0, 500.0]
    E = sampled_element(_windowed(num, den), TS)
    assert E.nstates == 2 + 16  # G, and the window's 16 samples; the integrator cancelled
    u = np.where(np.arange(300) >= 10, 1.0, 0.0)
    X = continuous_window(zoh_basis(np.array(den), u, TS), np.array(den), u, TS, 16)
    want = X @ np.array([400.0, 30.0])
    got = control.forced_response(E, TS * np.arange(300), u).outputs
    assert np.max(np.abs(got - want)) < 1e-9 * np.max(np.abs(want))
    for w in (1.0, 30.0):
        z = np.exp(1j * w * TS)
        assert complex(E(z)) == pytest.approx(element_response(_windowed(num, den), [w], TS)[0],
                                              rel=1e-9)


def test_actuator_set_growth_matches_the_analytic_loop():
    """Two identical channels y = b/(z - a) u_p, u_p = g R(phi) u, an integral controller
    K = -k/s (paper sign, ZOH: -k Ts/(z - 1)): the loop's poles are the roots of
    (z - a)(z - 1) + b k Ts g e^(+-j phi) = 0."""
    a, b, k = 0.9, 0.05, 30.0
    ch = control.ss(a, 1.0, b, 0.0, TS)
    G = control.append(ch, ch)
    integ = control.ss(0.0, 1.0, -k, 0.0)
    K = control.append(integ, integ)
    for g, ph in ((1.0, 0.0), (2.0, math.radians(60)), (0.5, -math.radians(60)), (6.0, 0.0)):
        roots = np.concatenate([np.roots([1.0, -(1 + a), a + b * k * TS * g * np.exp(s * 1j * ph)])
                                for s in (1, -1)])
        want = float(np.max(np.log(np.abs(roots))) / TS)
        assert actuator_set_growth(G, K, g, ph) == pytest.approx(want, rel=1e-9, abs=1e-9)
    assert actuator_set_growth(G, K, 1.0, 0.0) < 0.0 < actuator_set_growth(G, K, 60.0, 0.0)


def test_sampled_plant_wires_rows_and_columns():
    """Element [i][j] maps input j to output i: a static-gain check of the 2x2 wiring."""
    gains = [[1.0, 2.0], [3.0, 4.0]]
    els = [[TFFit(np.array([gains[i][j] * 5.0]), np.array([1.0, 5.0]), 99.0, np.zeros(1))
            for j in range(2)] for i in range(2)]
    G = sampled_plant(MimoModel(60.0, els), TS)
    assert np.real(G(1.0)) == pytest.approx(np.array(gains), rel=1e-9)
