"""Frequency-response validation of identified plants: what a step fit does not see.

An identified element is fitted to a step response, whose energy falls off as 1/omega: a
model can fit the step at 95-99 % and still be wrong where the step carries little energy.
The closed loop cares about the band around and above crossover, so the models are checked
here against sine experiments on the rotor: one harmonic input at a time,
``u_k = a sin(omega t_k)`` held over each communication step, the steady output's phasor
taken by least squares (:func:`sine_response`), and compared with the model's *sampled*
response at ``z = exp(j omega Ts)`` (:func:`element_response`: the exact zero-order-hold
response of the element, and for the higher-order fits the harmonic analysis' one-revolution
window on top, as the samples see it).

Plain numpy/scipy/python-control: no FMI imports.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .identification import MimoModel, TFFit


@dataclass
class FrequencyRecord:
    """Sine experiments at one speed.

    ``H[k, i, j]`` is the measured response of output ``outputs[i]`` to input ``inputs[j]``
    at ``omega_rad_s[k]`` (N/rad or N.m/rad), as a sampled system: ``y_k = H u_k`` for the
    phasor of the samples.
    """

    speed_kt: float
    omega_rad_s: np.ndarray
    H: np.ndarray
    sample_time: float
    amplitude_rad: float
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    metric: str | None = None

    def to_json(self) -> dict:
        return {"speed_kt": self.speed_kt, "omega_rad_s": self.omega_rad_s.tolist(),
                "H_re": self.H.real.tolist(), "H_im": self.H.imag.tolist(),
                "sample_time_s": self.sample_time, "amplitude_rad": self.amplitude_rad,
                "inputs": list(self.inputs), "outputs": list(self.outputs),
                "metric": self.metric}


def sine_response(u: np.ndarray, y: np.ndarray, omega: float, Ts: float,
                  settle: int) -> np.ndarray:
    """The phasor ``H`` of ``y`` against ``u`` at ``omega`` from the samples after ``settle``.

    ``u`` (K,) and ``y`` (K, p) are samples at ``t_k = k Ts``: ``u_k`` is applied over
    ``[t_k, t_k+1)`` and ``y_k`` is the output at ``t_k``.  ``y`` is regressed on
    ``sin(omega t_k)``, ``cos(omega t_k)`` and a constant, and so is ``u``; ``H`` is the ratio
    of the complex amplitudes (p,), the response of the sampled system at
    ``z = exp(j omega Ts)``.

    Parameters
    ----------
    u, y : arrays
        Input (K,) and outputs (K,) or (K, p).
    omega : float
        rad/s, ``0 < omega < pi / Ts``.
    Ts : float
        Sample time [s].
    settle : int
        Samples dropped at the start (the transient).
    """
    u = np.asarray(u, float)
    y = np.asarray(y, float)
    if not 0.0 < omega * Ts < math.pi:
        raise ValueError(f"omega: must be in (0, pi/Ts) = (0, {math.pi / Ts:.4g}) rad/s, "
                         f"got {omega!r}")
    if y.ndim == 1:
        y = y[:, None]
    if u.shape[0] != y.shape[0] or not 0 <= settle < u.shape[0] - 3:
        raise ValueError("u and y need the same number of samples, more than settle + 3")
    t = Ts * np.arange(u.shape[0])[settle:]
    X = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    cu, *_ = np.linalg.lstsq(X, u[settle:], rcond=None)
    cy, *_ = np.linalg.lstsq(X, y[settle:], rcond=None)
    # x(t) = a sin + b cos = Im((a + j b) e^{j omega t})
    return (cy[0] + 1j * cy[1]) / (cu[0] + 1j * cu[1])


def element_response(fit: TFFit, omega, Ts: float) -> np.ndarray:
    """The sampled response of one identified element at ``z = exp(j omega Ts)``: that of its
    exact sampled realisation (:func:`controller.sampled.sampled_element`: for a higher-order
    fit behind the harmonic analysis' window, the ZOH response of G(s)/s differenced over the
    window's samples; for any other element, the 4-pole fits that absorb the window in their
    poles, the ZOH of ``num/den``)."""
    from .sampled import sampled_element

    E = sampled_element(fit, Ts)
    z = np.exp(1j * np.asarray(omega, float) * Ts)
    return np.asarray(E(z), complex).reshape(-1)


def model_response(model: MimoModel, omega, Ts: float) -> np.ndarray:
    """``H[k, i, j]`` of every element of ``model`` (:func:`element_response`)."""
    p, m = model.shape
    omega = np.atleast_1d(np.asarray(omega, float))
    H = np.empty((omega.size, p, m), complex)
    for i in range(p):
        for j in range(m):
            H[:, i, j] = element_response(model.elements[i][j], omega, Ts)
    return H


@dataclass
class ElementError:
    """Model against sine experiments for one element, over one band."""

    output: str
    input: str
    band_rad_s: tuple[float, float]
    #: max over the band of |H_model - H_measured| / max sigma_max(H_measured) [%]
    error_percent: float
    #: the frequency of that maximum [rad/s]
    at_rad_s: float
    #: min and max over the band of |H_model| / |H_measured|
    gain_ratio_range: tuple[float, float]


def _band(model: MimoModel, rec: FrequencyRecord, band_rad_s):
    lo, hi = band_rad_s
    k = (rec.omega_rad_s >= lo) & (rec.omega_rad_s <= hi)
    if not np.any(k):
        raise ValueError(f"no measured frequency in the band {band_rad_s} rad/s")
    w = rec.omega_rad_s[k]
    meas = rec.H[k]
    scale = float(np.max(np.linalg.svd(meas, compute_uv=False)))
    return w, meas, model_response(model, w, rec.sample_time), scale


def frequency_errors(model: MimoModel, rec: FrequencyRecord,
                     band_rad_s=(0.0, math.inf)) -> list[ElementError]:
    """Per-element error of ``model`` against ``rec`` in ``band_rad_s``.

    Each element's error is normalised by the plant's largest measured gain in the band
    (the largest singular value): a small coupling is judged by what it adds to the plant,
    and the window's notches (zeros at multiples of 1/rev, where the measured gains pass
    through zero) do not turn a small absolute error into an infinite relative one.
    """
    w, meas, mod, scale = _band(model, rec, band_rad_s)
    out = []
    for i, o in enumerate(rec.outputs):
        for j, a in enumerate(rec.inputs):
            e = np.abs(mod[:, i, j] - meas[:, i, j]) / scale
            ratio = np.abs(mod[:, i, j]) / np.maximum(np.abs(meas[:, i, j]), 1e-300)
            n = int(np.argmax(e))
            out.append(ElementError(o, a, (float(w[0]), float(w[-1])), float(100 * e[n]),
                                    float(w[n]), (float(ratio.min()), float(ratio.max()))))
    return out


def plant_error(model: MimoModel, rec: FrequencyRecord,
                band_rad_s=(0.0, math.inf)) -> tuple[float, float]:
    """The whole plant's error in ``band_rad_s``: max over the band of
    ``sigma_max(H_model - H_measured)`` over the band's largest ``sigma_max(H_measured)``
    [%], and the frequency of that maximum [rad/s] (an additive uncertainty a robust design
    would have to cover, relative to the plant's size)."""
    w, meas, mod, scale = _band(model, rec, band_rad_s)
    sv = np.linalg.svd(mod - meas, compute_uv=False)[:, 0]
    n = int(np.argmax(sv))
    return float(100 * sv[n] / scale), float(w[n])
