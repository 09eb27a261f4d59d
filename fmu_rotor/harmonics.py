"""Harmonic analysis of rotor loads over one revolution.

With ``N`` samples equally spaced in azimuth over one whole revolution, the rectangle rule
``f_nc = (2/N) sum f_k cos(n psi_k)`` is exact for every harmonic below ``N - n`` of a periodic
signal (discrete orthogonality), so the sliding window below returns the Fourier coefficients of
eq. (11) of the paper exactly once the response is periodic.
"""

from __future__ import annotations

import numpy as np


def window_harmonics(samples: np.ndarray, psi: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Fourier coefficients of order ``n`` of samples covering one whole revolution.

    Parameters
    ----------
    samples : array (N, ...)
        Signal values at azimuths ``psi`` (rad), equally spaced over one revolution.
    psi : array (N,)
    n : int
        Harmonic order (0 gives the mean in the first output and zeros in the second).

    Returns
    -------
    (cos, sin) coefficients, shaped like ``samples[0]``.
    """
    samples = np.asarray(samples, dtype=float)
    N = samples.shape[0]
    if n == 0:
        return samples.mean(axis=0), np.zeros(samples.shape[1:])
    c = np.cos(n * psi).reshape((N,) + (1,) * (samples.ndim - 1))
    s = np.sin(n * psi).reshape((N,) + (1,) * (samples.ndim - 1))
    return 2.0 / N * (samples * c).sum(axis=0), 2.0 / N * (samples * s).sum(axis=0)


def ripple_filter_length(samples_per_rev: int) -> int:
    """Samples of the 1/8-revolution moving average that follows the one-revolution analysis.

    Demodulating a *transient* 4/rev signal with cos/sin(4 psi) leaves an 8/rev ripple that a
    one-revolution window does not cancel (it does for periodic signals); a moving average over
    exactly 1/8 revolution has its zeros at 8/rev and its multiples and removes it, at the cost
    of 1/16 revolution of delay.  Periodic signals are unaffected.
    """
    return max(1, int(samples_per_rev) // 8)


def sliding_harmonics(signal: np.ndarray, psi: np.ndarray, n: int,
                      samples_per_rev: int, smoothing: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Sliding one-revolution harmonic analysis of a sampled history.

    Element ``k`` uses samples ``k - N + 1 .. k`` (``N = samples_per_rev``), followed by a
    moving average over the last ``smoothing`` results (1: none; the rotor outputs use
    :func:`ripple_filter_length`).  Elements without enough samples are NaN.

    Parameters
    ----------
    signal, psi : array (L,)
        Samples and the reference-blade azimuth (rad), equally spaced in time.
    n : int
        Harmonic order; 0 gives the running mean.
    samples_per_rev : int

    Returns
    -------
    (cos, sin) : arrays (L,)
    """
    signal = np.asarray(signal, dtype=float)
    N = int(samples_per_rev)
    L = signal.shape[0]
    out_c = np.full(L, np.nan)
    out_s = np.full(L, np.nan)
    if L < N:
        return out_c, out_s
    box = np.ones(N)
    M = int(smoothing)
    if M < 1:
        raise ValueError(f"smoothing: must be >= 1, got {smoothing!r}")
    if L < N + M - 1:
        return out_c, out_s
    # cascade of the N-sample and M-sample boxcars: a trapezoid of N + M - 1 samples
    box = np.convolve(box, np.ones(M)) / M
    if n == 0:
        out_c[N + M - 2:] = np.convolve(signal, box, "valid") / N
        out_s[N + M - 2:] = 0.0
    else:
        out_c[N + M - 2:] = 2.0 / N * np.convolve(signal * np.cos(n * psi), box, "valid")
        out_s[N + M - 2:] = 2.0 / N * np.convolve(signal * np.sin(n * psi), box, "valid")
    return out_c, out_s
