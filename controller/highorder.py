"""Higher-order element fits with the harmonic analysis' one-revolution window.

The rotor FMU measures its 4/rev harmonics by a Fourier analysis over the last revolution,
sampled at every integration step: in the harmonics' own time, a moving average over one
period T, W(s) = (1 - exp(-sT)) / (sT).  The paper model's responses are fitted well by 4
poles that absorb that window (:func:`controller.identification.fit_tf4`).  The vibration
model's are not (its elastic blade and finite-state inflow add lightly damped modes): at 60 kt
the couplings of its hub-Fz plant fit at 82-95 % with 4 poles.  Here an element is identified
as

    y = W G(s) u,   G(s) = b(s) / prod_k (s^2 + 2 z_k w_k s + w_k^2),

G the rotor's continuous dynamics and W the continuous window, both exact at the samples of
the zero-order-held input (:func:`continuous_window`: the window's average of each basis
response from its running integral), by the same variable projection, the order of G raised
one pole pair at a time from the previous optimum (each stage at least as good as the one
before): ``fit_percent``.  For the design the element is also stored as one rational transfer
function, G(s) W(s) with W's delay by its (12, 12) Pade approximation (:func:`window_tf`,
within 1e-4 of the window up to 100 rad/s), whose own fit to the data is
``form["rational_fit_percent"]``; G itself is kept in ``form`` (``g_num``, ``g_den``).

Plain numpy/scipy: no FMI imports.
"""

from __future__ import annotations

import math

import numpy as np

from .identification import TFFit, default_starts, multistart, nrmse_fit, simulate_tf, zoh_basis

#: order of the Pade approximation of the window's delay in the stored transfer function (12:
#: within 1e-4 of the window up to 100 rad/s, 2.5e-2 at 150; 4 was 0.16 at 80 rad/s)
WINDOW_PADE_ORDER = 12


def _den(theta) -> np.ndarray:
    den = np.array([1.0])
    for k in range(0, len(theta), 2):
        w, z = theta[k], theta[k + 1]
        den = np.polymul(den, [1.0, 2.0 * z * w, w * w])
    return den


def continuous_window(X: np.ndarray, den: np.ndarray, u: np.ndarray, Ts: float,
                      window: int) -> np.ndarray:
    """The one-period moving average ``(1/T) int_{t-T}^t`` of each basis response, exactly.

    ``X`` (K, n) holds the responses c_i of s^i / den(s) (i = 0..n-1, ``den`` monic of degree n)
    to the ZOH input ``u`` at the samples (:func:`controller.identification.zoh_basis`);
    ``T = window Ts``.  The running integral of c_i is c_(i-1) for i >= 1, and of c_0, from
    den(s) c_0 = u integrated once, ``(int u - c_(n-1) - sum_(j=1)^(n-1) a_j c_(j-1)) / a_0``
    (``int u`` exact for the held input); the average is the integral's difference over
    ``window`` samples, zero before the start.
    """
    n = X.shape[1]
    a = np.asarray(den, float)[::-1]
    if a[0] == 0.0:
        raise ValueError("den: a pole at s = 0 has no finite window integral here")
    U = Ts * np.concatenate([[0.0], np.cumsum(u)[:-1]])
    integral = np.empty_like(X)
    integral[:, 1:] = X[:, :-1]
    integral[:, 0] = (U - X[:, n - 1] - X[:, :n - 1] @ a[1:n]) / a[0]
    before = np.zeros_like(integral)
    before[window:] = integral[:-window]
    return (integral - before) / (window * Ts)


def _states(theta, u, Ts, window):
    """The basis of b(s) / den(s) for the poles ``theta`` (exact ZOH response), through the
    harmonic analysis' one-period window (``window`` samples) when ``window`` > 1."""
    den = _den(theta)
    X = zoh_basis(den, u, Ts)
    if window > 1:
        X = continuous_window(X, den, u, Ts, window)
    return den, X


def _project(theta, u, y, Ts, window):
    den, X = _states(theta, u, Ts, window)
    scale = np.linalg.norm(X, axis=0)
    scale[scale == 0] = 1.0
    b, *_ = np.linalg.lstsq(X / scale, y, rcond=None)
    b = b / scale
    return den, b, X @ b


def window_tf(T: float, order: int = WINDOW_PADE_ORDER) -> tuple[np.ndarray, np.ndarray]:
    """(num, den) of a rational W(s) ~ (1 - exp(-sT)) / (sT), the one-period moving average:
    exp(-sT) by its (order, order) Pade approximation p(s)/q(s), then W = (q - p) / (s T q)
    (q - p vanishes at s = 0, so the division by s is exact; W(0) = 1)."""
    import control

    p, q = control.pade(T, order)
    p = np.asarray(p, float)
    q = np.asarray(q, float)
    p = np.concatenate([np.zeros(len(q) - len(p)), p])
    r = q - p
    if abs(r[-1]) > 1e-9 * np.max(np.abs(r)):
        raise ValueError("Pade approximation: q(0) != p(0)")
    num = r[:-1] / (T * q[0])
    return num, q / q[0]


def fit_tf(u: np.ndarray, y: np.ndarray, Ts: float, *, n_poles: int = 8, window: int = 16,
           w_bounds=None, z_bounds=(0.02, 3.0)) -> TFFit:
    """Fit ``n_poles`` poles (even), ``n_poles - 1`` zeros and the one-period window of
    ``window`` samples to one step response.

    Parameters
    ----------
    u, y : arrays (K,)
        Input (held between samples) and output samples, unbiased.
    Ts : float
        Sample time [s].
    n_poles : int
        Even, >= 2.
    window : int
        Samples in the measurement's one-period window (one revolution; 1 or 0: none).
    w_bounds : (float, float), optional
        Natural-frequency bounds [rad/s]; default ``[2 pi / (K Ts), pi / (2 Ts)]``.
    z_bounds : (float, float)
        Damping-ratio bounds.

    Returns
    -------
    TFFit
        ``num``/``den``: G(s) times :func:`window_tf` (``T = window Ts``); ``fit_percent`` and
        ``y_hat`` of the fitted sampled model; ``form`` the poles of G and the window [s], and
        with a window G's own ``g_num``/``g_den`` and the ``sample_time_s`` of the fit.
    """
    u = np.asarray(u, float)
    y = np.asarray(y, float)
    if u.shape != y.shape or u.ndim != 1:
        raise ValueError("u and y must be 1-D arrays of the same length")
    if n_poles < 2 or n_poles % 2:
        raise ValueError(f"n_poles: an even number >= 2, got {n_poles!r}")
    K = u.size
    if w_bounds is None:
        w_bounds = (2 * math.pi / (K * Ts), math.pi / (2 * Ts))
    ws = np.geomspace(max(w_bounds[0] * 2, 1.0), w_bounds[1] / 2, 6)
    best = None
    first = min(2, n_poles // 2)  # 4 poles from the grid of fit_tf4, then one pair at a time
    for ns in range(first, n_poles // 2 + 1):
        lo = np.array([w_bounds[0], z_bounds[0]] * ns)
        hi = np.array([w_bounds[1], z_bounds[1]] * ns)
        if best is None:
            starts = ([list(s) for s in default_starts(w_bounds)] if ns == 2
                      else [[w, z] for w in ws for z in (0.3, 0.9)])
        else:  # the previous optimum and one more pair
            starts = [list(best.x) + [w, 0.2] for w in ws]
        best = multistart(lambda th: _project(th, u, y, Ts, window)[2] - y, starts, lo, hi)
    den, b, y_hat = _project(best.x, u, y, Ts, window)
    num = b[::-1]
    form = {"poles": n_poles, "window_samples": int(window) if window > 1 else 0}
    if window > 1:  # the stored rational model: G(s) W(s), its own fit said beside
        # G itself, for the exact sampled form (controller.sampled.sampled_element)
        form.update(g_num=num.tolist(), g_den=den.tolist(), sample_time_s=Ts,
                    window_kind="continuous")
        wn, wd = window_tf(window * Ts)
        num, den = np.polymul(num, wn), np.polymul(den, wd)
        form.update(window_s=window * Ts, window_pade_order=WINDOW_PADE_ORDER,
                    rational_fit_percent=nrmse_fit(y, simulate_tf(num, den, u, Ts)))
    return TFFit(num=num, den=den, fit_percent=nrmse_fit(y, y_hat), y_hat=y_hat, form=form)
