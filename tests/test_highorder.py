"""Higher-order element fits behind the one-revolution window (controller/highorder.py)."""

import math

import numpy as np
import pytest

from controller.highorder import continuous_window, fit_tf, window_tf
from controller.identification import zoh_basis

TS = 0.009780907668231613  # 1/16 revolution, as the identification experiments
WIN = 16


def _through_window(num, den, u):
    """num/den's response to the held input u, averaged over the 16-sample period."""
    den = np.asarray(den, float)
    X = continuous_window(zoh_basis(den, u, TS), den, u, TS, WIN)
    b = np.zeros(X.shape[1])
    num = np.trim_zeros(np.asarray(num, float), "f")
    b[:num.size] = num[::-1]
    return X @ b


def test_window_approximation():
    """W(0) = 1, and the (12, 12) Pade form follows (1 - exp(-jwT))/(jwT) within 1e-12 up to
    1/rev (measured 2.3e-13 at its notch) and within 1e-4 up to 2.5/rev (8.6e-5): the band of
    the identified modes."""
    T = WIN * TS
    num, den = window_tf(T)
    assert np.polyval(num, 0.0) / np.polyval(den, 0.0) == pytest.approx(1.0, abs=1e-12)
    omega = 2 * math.pi / T
    for w in np.linspace(0.05, 2.5, 25) * omega:
        exact = (1 - np.exp(-1j * w * T)) / (1j * w * T)
        approx = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
        tol = 1e-12 if w <= omega else 1e-4
        assert abs(approx - exact) < tol, (w / omega, abs(approx - exact))


def test_recovers_a_six_pole_system_behind_the_window():
    """Synthetic data: a 6-pole rotor response seen through the one-period window.  fit_tf
    with 6 poles reproduces it (fit 99.99 %, its DC gain to 1e-6); its stored rational form
    (the window's delay by Pade) carries the same DC gain and fits as well (> 99.9 %)."""
    den = np.polymul(np.polymul([1, 2 * 0.3 * 9.0, 81.0], [1, 2 * 0.1 * 25.0, 625.0]),
                     [1, 2 * 0.05 * 45.0, 2025.0])
    num = np.array([0.0, 0.0, 300.0, -2e3, 5e4, 1e6])
    u = np.where(np.arange(410) >= 20, math.radians(1.0), 0.0)
    y = _through_window(num, den, u)
    f = fit_tf(u, y, TS, n_poles=6, window=WIN)
    assert f.fit_percent > 99.99
    assert f.dc_gain == pytest.approx(num[-1] / den[-1], rel=1e-6)
    assert f.form["poles"] == 6 and f.form["window_samples"] == WIN
    assert len(f.den) - 1 == 6 + 12  # G and the (12, 12) Pade window
    assert len(f.form["g_den"]) - 1 == 6
    assert f.form["rational_fit_percent"] > 99.9
    with pytest.raises(ValueError, match="even"):
        fit_tf(u, y, TS, n_poles=5, window=WIN)


def test_plants_identify_takes_the_higher_order_form():
    """controller.plants.identify(records, n_poles=..., window=...) fits every element so, and
    the plants document records the form of each (the 4-pole default path is untouched)."""
    from controller.plants import StepRecord, identify, plants_json

    den = np.polymul([1, 2 * 0.3 * 9.0, 81.0], [1, 2 * 0.2 * 30.0, 900.0])
    time = TS * np.arange(410)
    u = np.where(np.arange(410) >= 20, math.radians(1.0), 0.0)
    gains = {("eta_4c", "Fz_4c"): 5e5, ("eta_4c", "Fz_4s"): 1e5, ("eta_4s", "Fz_4c"): -1e5,
             ("eta_4s", "Fz_4s"): 5e5}
    y = {a: {o: _through_window([10.0, 1.0 * g], den, u)
             for o in ("Fz_4c", "Fz_4s") for (a2, o2), g in gains.items() if (a2, o2) == (a, o)}
         for a in ("eta_4c", "eta_4s")}
    rec = StepRecord(60.0, time, u, y, math.radians(1.0), 20 * TS, TS)
    m = identify([rec], n_poles=4, window=WIN)[0]
    for i, o in enumerate(("Fz_4c", "Fz_4s")):
        for j, a in enumerate(("eta_4c", "eta_4s")):
            e = m.elements[i][j]
            assert e.fit_percent > 99.9 and e.form["window_samples"] == WIN
            assert e.dc_gain == pytest.approx(gains[(a, o)] / (81.0 * 900.0), rel=1e-6)
    doc = plants_json([m], [rec])
    assert all(el["form"]["poles"] == 4 for el in doc["conditions"][0]["elements"])
