"""Continuous-time transfer-function estimation from step data (output-error, like tfest).

Model of one element: ``G(s) = (b3 s^3 + b2 s^2 + b1 s + b0) / den(s)`` with
``den(s) = (s^2 + 2 z1 w1 s + w1^2)(s^2 + 2 z2 w2 s + w2^2)``: four poles, three zeros, as MATLAB's
``tfest(data, 4)`` by default.  The poles are parametrised by two natural frequencies and damping
ratios, bounded to what the record can resolve (so they are always stable); for fixed poles the
simulated output is linear in the numerator, which is solved by least squares (variable
projection).  The remaining four pole parameters are found by bounded nonlinear least squares on
the output error from several starting points.  The input is held between samples (zero-order
hold), so the simulation of the model at the sample instants is exact.

Plain numpy/scipy: no FMI imports.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm
from scipy.optimize import least_squares
from scipy.signal import lfilter


@dataclass
class TFFit:
    """One identified element.

    ``num``/``den`` in descending powers of s; ``fit_percent`` is the NRMSE fit
    ``100 (1 - |y - y_hat| / |y - mean(y)|)`` on the estimation data.
    """

    num: np.ndarray
    den: np.ndarray
    fit_percent: float
    y_hat: np.ndarray = field(repr=False)

    @property
    def poles(self) -> np.ndarray:
        return np.roots(self.den)

    @property
    def zeros(self) -> np.ndarray:
        return np.roots(np.trim_zeros(self.num, "f")) if np.any(self.num) else np.array([])

    @property
    def dc_gain(self) -> float:
        return float(self.num[-1] / self.den[-1])

    def damping(self) -> np.ndarray:
        """Damping ratio of each pole (1 for real poles)."""
        p = self.poles
        return np.where(np.abs(p.imag) > 1e-12 * np.abs(p), -p.real / np.abs(p), 1.0)

    def time_constants(self) -> np.ndarray:
        """Time constant 1 / |Re p| of each pole, s."""
        return 1.0 / np.abs(self.poles.real)

    def to_json(self) -> dict:
        p = self.poles
        return {"num": self.num.tolist(), "den": self.den.tolist(),
                "fit_percent": self.fit_percent, "dc_gain": self.dc_gain,
                "poles": [[float(z.real), float(z.imag)] for z in p],
                "damping": self.damping().tolist(),
                "time_constants_s": self.time_constants().tolist()}


def _den(theta) -> np.ndarray:
    w1, z1, w2, z2 = theta
    return np.polymul([1.0, 2 * z1 * w1, w1 * w1], [1.0, 2 * z2 * w2, w2 * w2])


def _basis(den: np.ndarray, u: np.ndarray, Ts: float) -> np.ndarray:
    """States of 1/den(s) (v and its first three derivatives) at the samples for the
    ZOH input u, x_0 = 0.

    The exact ZOH discretisation (Ad, Bd) becomes one rational filter per state
    (adjugate by the Faddeev-LeVerrier recursion), run by ``lfilter``.
    """
    n = len(den) - 1
    A = np.zeros((n, n))
    A[:-1, 1:] = np.eye(n - 1)
    A[-1, :] = -den[::-1][:-1]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A * Ts
    M[n - 1, n] = Ts
    E = expm(M)
    Ad, Bd = E[:n, :n], E[:n, n]
    # discrete transfer function from u to state j: e_j^T (zI - Ad)^-1 Bd, one sample delay
    a = np.poly(Ad).real
    X = np.empty((u.size, n))
    # numerators by the Faddeev-LeVerrier adjugate recursion
    N = [np.eye(n)]
    for k in range(1, n):
        N.append(Ad @ N[-1] + a[k] * np.eye(n))
    numer = np.array([Nk @ Bd for Nk in N]).T  # (n states, n coefficients of z^{-1..-n})
    for j in range(n):
        b = np.concatenate([[0.0], numer[j]])
        X[:, j] = lfilter(b, a, u)
    return X


def simulate_tf(num, den, u: np.ndarray, Ts: float) -> np.ndarray:
    """Exact sampled response of ``num/den`` (proper, strictly for deg num < deg den) to ZOH u."""
    den = np.asarray(den, float)
    num = np.asarray(num, float) / den[0]
    den = den / den[0]
    n = len(den) - 1
    b = np.zeros(n)
    b[n - len(num):] = num
    X = _basis(den, np.asarray(u, float), Ts)
    return X @ b[::-1]


def nrmse_fit(y: np.ndarray, y_hat: np.ndarray) -> float:
    """MATLAB's fit: 100 (1 - |y - y_hat| / |y - mean(y)|), percent."""
    return float(100.0 * (1.0 - np.linalg.norm(y - y_hat) / np.linalg.norm(y - np.mean(y))))


def _project(theta, u, y, Ts):
    den = _den(theta)
    X = _basis(den, u, Ts)
    scale = np.linalg.norm(X, axis=0)
    scale[scale == 0] = 1.0
    b, *_ = np.linalg.lstsq(X / scale, y, rcond=None)
    b = b / scale
    return den, b, X @ b


def default_starts(w_bounds) -> list[tuple[float, float, float, float]]:
    """A small grid of starting points (w1, z1, w2, z2) over the frequency bounds."""
    ws = np.geomspace(max(w_bounds[0] * 2, 1.0), w_bounds[1] / 3, 3)
    return [(w1, z1, w2, z2) for w1, w2 in itertools.combinations(ws, 2)
            for z1, z2 in ((0.5, 0.9), (0.9, 1.5))]


def pole_parameters(den) -> tuple[float, float, float, float]:
    """(w1, z1, w2, z2) of a quartic denominator, for warm starts (pairs the roots)."""
    p = np.roots(den)
    p = p[np.argsort(np.abs(p))]
    out = []
    for a, b in ((p[0], p[1]), (p[2], p[3])):
        w = math.sqrt(abs(a * b))
        z = float(-(a + b).real / (2 * w)) if w > 0 else 1.0
        out += [w, z]
    return tuple(out)


def fit_tf4(u: np.ndarray, y: np.ndarray, Ts: float, *, w_bounds=None,
            z_bounds=(0.05, 3.0), starts=None) -> TFFit:
    """Fit a 4-pole, 3-zero continuous-time model to sampled input/output data.

    Parameters
    ----------
    u, y : arrays (K,)
        Input (held between samples) and output samples, both unbiased (zero before the step).
    Ts : float
        Sample time, s.
    w_bounds : (float, float), optional
        Natural-frequency bounds in rad/s; default from the record: ``[2 pi / (K Ts),
        pi / (2 Ts)]`` (a period within the record, half the Nyquist frequency).
    z_bounds : (float, float)
        Damping-ratio bounds; above 1 a section has two real poles.
    starts : list of 4-tuples, optional
        Starting points (w1, z1, w2, z2); default a small grid over the bounds.

    Returns
    -------
    TFFit
    """
    u = np.asarray(u, float)
    y = np.asarray(y, float)
    if u.shape != y.shape or u.ndim != 1:
        raise ValueError("u and y must be 1-D arrays of the same length")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise ValueError("u and y must be finite")
    K = u.size
    if w_bounds is None:
        w_bounds = (2 * math.pi / (K * Ts), math.pi / (2 * Ts))
    lo = np.array([w_bounds[0], z_bounds[0], w_bounds[0], z_bounds[0]])
    hi = np.array([w_bounds[1], z_bounds[1], w_bounds[1], z_bounds[1]])
    grid = default_starts(w_bounds)
    starts = grid if starts is None else list(starts)

    def resid(th):
        return _project(th, u, y, Ts)[2] - y

    best = None
    for s0 in starts:
        x0 = np.clip(np.asarray(s0, float), lo * (1 + 1e-9), hi * (1 - 1e-9))
        r = least_squares(resid, x0, bounds=(lo, hi), x_scale="jac", xtol=1e-12, ftol=1e-12,
                          gtol=1e-12, max_nfev=400)
        if best is None or r.cost < best.cost:
            best = r
    den, b, y_hat = _project(best.x, u, y, Ts)
    num = b[::-1]  # descending powers: b3 s^3 + b2 s^2 + b1 s + b0
    return TFFit(num=num, den=den, fit_percent=nrmse_fit(y, y_hat), y_hat=y_hat)


@dataclass
class MimoModel:
    """2x2 transfer matrix identified at one flight condition (element [row][col])."""

    speed_kt: float
    elements: list[list[TFFit]]

    def freqresp(self, w: np.ndarray) -> np.ndarray:
        """Complex frequency response (len(w), 2, 2)."""
        s = 1j * np.asarray(w)
        G = np.empty((s.size, 2, 2), complex)
        for i in range(2):
            for j in range(2):
                e = self.elements[i][j]
                G[:, i, j] = np.polyval(e.num, s) / np.polyval(e.den, s)
        return G

    def singular_values(self, w: np.ndarray) -> np.ndarray:
        """Singular values (len(w), 2)."""
        return np.linalg.svd(self.freqresp(w), compute_uv=False)

    def bandwidth(self, w: np.ndarray | None = None) -> float:
        """Frequency (rad/s) where the largest singular value first falls 3 dB below DC."""
        w = np.logspace(-2, 3, 2000) if w is None else w
        sv = self.singular_values(w)[:, 0]
        below = np.flatnonzero(sv < sv[0] / math.sqrt(2))
        return float(w[below[0]]) if below.size else float("inf")

    def peak(self, w: np.ndarray | None = None) -> tuple[float, float]:
        """(frequency rad/s, value) of the peak of the largest singular value."""
        w = np.logspace(-2, 3, 2000) if w is None else w
        sv = self.singular_values(w)[:, 0]
        i = int(np.argmax(sv))
        return float(w[i]), float(sv[i])
