"""Frequency-response validation: the sine phasor, the models' sampled responses, the
errors, and the rotor FMU's sine experiments against its identified plant."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from controller.frequency import (
    FrequencyRecord,
    element_response,
    frequency_errors,
    model_response,
    plant_error,
    sine_response,
)
from controller.identification import MimoModel, TFFit

TS = 2 * math.pi / 40.15 / 16  # the rotor's communication step, 1/16 rev


def _ztf(b, a, omega):
    z = np.exp(1j * omega * TS)
    return np.polyval(b[::-1], 1 / z) / np.polyval(a[::-1], 1 / z)


def test_sine_response_is_the_sampled_system_response():
    """y = B(z)/A(z) u, a sine held over each step: the phasor is B/A at exp(j w Ts).  The
    transient (poles at |z| <= 0.9) has decayed below 1e-12 after the 600 samples dropped;
    the tolerance is that and round-off."""
    b, a = np.array([0.0, 0.3, -0.1]), np.array([1.0, -1.2, 0.5])
    for w in (0.7, 5.0, 31.0, 150.0):
        k = np.arange(3000)
        u = 0.01 * np.sin(w * TS * k)
        y = lfilter(b, a, u)
        H = sine_response(u, np.column_stack([y, -2 * y]), w, TS, settle=600)
        assert H[0] == pytest.approx(_ztf(b, a, w), rel=1e-9)
        assert H[1] == pytest.approx(-2 * _ztf(b, a, w), rel=1e-9)


def test_sine_response_refuses_frequencies_above_nyquist():
    u = np.zeros(100)
    with pytest.raises(ValueError, match="pi/Ts"):
        sine_response(u, u, math.pi / TS, TS, 10)


def _windowed_fit(num, den, window=16):
    form = {"poles": len(den) - 1, "window_samples": window, "g_num": list(num),
            "g_den": list(den), "sample_time_s": TS}
    return TFFit(num=np.array(num), den=np.array(den), fit_percent=100.0,
                 y_hat=np.zeros(1), form=form)


def _windowed_response(num, den, u, window=16):
    """G's response through the one-period window, by the identification's own basis."""
    from controller.highorder import continuous_window
    from controller.identification import zoh_basis

    X = continuous_window(zoh_basis(np.array(den), u, TS), np.array(den), u, TS, window)
    b = np.zeros(X.shape[1])
    b[:len(num)] = np.asarray(num, float)[::-1]
    return X @ b


def test_element_response_of_a_windowed_fit_is_the_windowed_simulation():
    """Two ways to the same sampled response: the frequency response of ZOH(G/s) differenced
    over one period, and the time-domain basis of the fits (running integrals) driven by a
    sine.  Exact (1e-9: the sine estimator's transient and round-off)."""
    num, den = [30.0, 400.0], [1.0, 4.0, 500.0]
    fit = _windowed_fit(num, den)
    for w in (2.0, 20.0, 40.15 * 1.5):
        u = np.sin(w * TS * np.arange(4000))
        y = _windowed_response(num, den, u)
        assert element_response(fit, [w], TS)[0] == pytest.approx(
            sine_response(u, y, w, TS, 2000), rel=1e-9)
    # the window's notch at 1/rev: the average over exactly one period of a 1/rev sine
    omega = 2 * math.pi / (16 * TS)
    assert abs(element_response(fit, [omega], TS)[0]) < 1e-12 * abs(
        element_response(fit, [1.0], TS)[0])


def test_continuous_window_against_its_pade_form():
    """The exact windowed step response against the rational G W with W's delay by its
    (12, 12) Pade approximation, simulated as one transfer function: within 1e-3 of the peak
    (the approximation's error above 100 rad/s)."""
    from controller.highorder import window_tf
    from controller.identification import simulate_tf

    num, den = np.array([30.0, 400.0]), np.array([1.0, 4.0, 500.0])
    u = np.where(np.arange(400) >= 20, 1.0, 0.0)
    exact = _windowed_response(num, den, u)
    wn, wd = window_tf(16 * TS)
    rational = simulate_tf(np.polymul(num, wn), np.polymul(den, wd), u, TS)
    assert np.max(np.abs(exact - rational)) < 1e-3 * np.max(np.abs(exact))
    assert np.max(np.abs(exact - rational)) > 0.0  # two computations, not one


def _model(scale=1.0):
    els = [[TFFit(np.array([0, 0, 0, scale * k * 1e3]), np.array([1.0, 3.0, 30.0, 20.0]), 99.0,
                  np.zeros(1)) for k in (1.0, 0.1)] for _ in range(2)]
    return MimoModel(60.0, els)


def test_errors_zero_for_the_model_itself_and_the_size_of_a_gain_error():
    w = np.array([0.5, 2.0, 8.0, 30.0])
    rec = FrequencyRecord(60.0, w, model_response(_model(), w, TS), TS, 0.0035,
                          ("eta_4c", "eta_4s"), ("Fz_4c", "Fz_4s"))
    assert max(e.error_percent for e in frequency_errors(_model(), rec)) < 1e-10
    assert plant_error(_model(), rec)[0] < 1e-10
    # twice the gain: every element's gain ratio is 2, and the plant's error is its size
    errs = frequency_errors(_model(2.0), rec)
    assert all(e.gain_ratio_range == pytest.approx((2.0, 2.0)) for e in errs)
    assert plant_error(_model(2.0), rec)[0] == pytest.approx(100.0)
    assert max(e.error_percent for e in errs) < 100.0  # each element is less than the plant
    with pytest.raises(ValueError, match="no measured frequency"):
        frequency_errors(_model(), rec, (100.0, 200.0))


def test_windowed_high_order_fit_recovers_g():
    """Noise-free data of the fits' own form (2 poles behind the window): the poles, G and
    the rational form are recovered."""
    from controller.highorder import fit_tf

    num, den = [30.0, 400.0], [1.0, 4.0, 500.0]
    u = np.where(np.arange(400) >= 20, 1.0, 0.0)
    fit = fit_tf(u, _windowed_response(num, den, u), TS, n_poles=2, window=16)
    assert fit.fit_percent > 99.99
    assert np.sort_complex(np.roots(fit.form["g_den"])) == pytest.approx(
        np.sort_complex(np.roots(den)), rel=1e-6)
    assert fit.form["g_num"][-1] / fit.form["g_den"][-1] == pytest.approx(400 / 500, rel=1e-6)
    assert fit.form["rational_fit_percent"] > 99.9  # the Pade form, as the test above


def test_paper_rotor_sines_agree_with_its_identified_plant(rotor_fmu, rotor_models):
    """The paper model at 60 kt, 1-20 rad/s: its 4-pole step fits (98-99 %) are within 5 % of
    the plant's largest gain of the rotor's sine responses (measured 2.4 %).  Not closer: the
    small diagonal elements (8 % of the couplings) of the step fits differ between 4c and 4s
    by up to 30 % of themselves at 8-20 rad/s, while the sines give equal diagonals (to five
    digits, for 0.05-1 deg) and the steps do not depend on when in the revolution they come;
    the cause is not identified here (docs/model.md)."""
    from cosim.sim.experiments import run_sines

    m = next(m for m in rotor_models if m.speed_kt == 60.0)
    fr = run_sines(rotor_fmu, 60.0, (1.0, 3.0, 8.0, 20.0))
    assert fr.H.shape == (4, 2, 2) and fr.metric == "eq10"
    assert max(e.error_percent for e in frequency_errors(m, fr)) < 5.0
    assert plant_error(m, fr)[0] < 5.0
    # the couplings (the plant's large elements) agree to 2 % of themselves (1.5 % at 20 rad/s)
    for e in frequency_errors(m, fr):
        if e.output[-1] != e.input[-1]:
            assert 0.98 < e.gain_ratio_range[0] and e.gain_ratio_range[1] < 1.02


def test_validation_study_document_table_and_figure(rotor_fmu, tmp_path):
    """cosim.studies.validation on the paper model at one speed and three frequencies: the
    document's numbers are those of the library functions, the table has a line per form and
    the figure is written."""
    import json

    from cosim.studies import validation

    lines_seen = []
    doc = validation.run(rotor_fmu, [60.0], tmp_path / "v.json", model="paper",
                         omegas_rad_s=(1.0, 8.0, 30.0), figures=tmp_path,
                         progress=lines_seen.append, forms=("4-pole",))  # 8 poles: above
    saved = json.loads((tmp_path / "v.json").read_text())
    assert saved["speeds"] == doc["speeds"] and saved["metric"] == "eq10"
    forms = doc["speeds"][0]["forms"]
    assert set(forms) == {"4-pole"}
    for f in forms.values():
        assert len(f["fit_percent"]) == 4 and min(f["fit_percent"]) > 90.0
        assert f["plant_loop_band"][0] < 5.0  # as the test above, in 0-12 rad/s
        assert f["plant_loop_band"][0] >= max(e["error_percent"] for e in f["loop_band"]) / 2
    table = validation.lines(doc)
    assert len(table) == 2 + len(forms) and all("60" in row for row in table[2:])
    assert (tmp_path / "plant_frequency_paper_60kt.png").stat().st_size > 10_000
    assert len(lines_seen) == 1 and "60 kt" in lines_seen[0]


@pytest.mark.parametrize("speeds, words", [([], "at least one"), ([300.0], "0..200 kt"),
                                           ([20.0, 20.0], "only once")])
def test_validate_plants_refuses_bad_speeds_before_building(tmp_path, speeds, words):
    import cosim

    with pytest.raises(cosim.UsageError, match=words):
        cosim.validate_plants(speeds, build=tmp_path / "build")
    assert not (tmp_path / "build").exists()
