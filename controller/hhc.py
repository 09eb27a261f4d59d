"""Classical higher-harmonic control with the quasi-static T-matrix (Johnson; Patt et al. 2005).

The 4/rev response is modelled as z = z0 + T u (z: cos/sin 4/rev vertical-force coefficients, N;
u: flap harmonics, rad).  The optimum of J = z'Qz + u'Ru is u* = -(T'QT + R)^-1 T'Q z0; with an
estimate T_hat the controller updates once per period
u_{k+1} = (1 - alpha) u_k + alpha u*_k,  u*_k = -(T_hat'QT_hat + R)^-1 T_hat'Q (z_k - T_hat u_k).
T_hat is fixed (from the identified models' DC gains) or identified online by recursive least
squares on the increments dz = T du.  Plain numpy.
"""

from __future__ import annotations

import numpy as np


def t_matrix(model) -> np.ndarray:
    """T = DC gain of an identified 2x2 model (N/rad): T[i, j] = G_ij(0)."""
    return np.array([[model.elements[i][j].dc_gain for j in range(2)] for i in range(2)])


def gain(T: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """(T'QT + R)^-1 T'Q."""
    T = np.asarray(T, float)
    return np.linalg.solve(T.T @ Q @ T + R, T.T @ Q)


def optimum(T, Q, R, z0) -> np.ndarray:
    """Quasi-static optimum u* = -(T'QT + R)^-1 T'Q z0."""
    return -gain(T, Q, R) @ np.asarray(z0, float)


def update(u, z, T_hat, Q, R, alpha: float) -> np.ndarray:
    """One relaxed HHC update from the measured z at the held u."""
    u = np.asarray(u, float)
    u_star = -gain(T_hat, Q, R) @ (np.asarray(z, float) - np.asarray(T_hat, float) @ u)
    return (1.0 - alpha) * u + alpha * u_star


def spectral_radius(T_true, T_hat, Q, R, alpha: float) -> float:
    """Convergence of the update on z = z0 + T u: radius of I - alpha G_hat (T - T_hat) - alpha
    ... written as I - alpha (T_hat'QT_hat + R)^-1 (T_hat'Q T + R); < 1 converges."""
    G = np.linalg.solve(T_hat.T @ Q @ T_hat + R, T_hat.T @ Q @ T_true + R)
    return float(np.max(np.abs(np.linalg.eigvals(np.eye(2) - alpha * G))))


class RLS:
    """Recursive least squares estimate of T from increments dz = T du, with forgetting."""

    def __init__(self, T0, forgetting: float = 0.98, p0: float = 1e6):
        self.T = np.array(T0, float)
        self.P = np.eye(2) * p0
        self.lam = float(forgetting)

    def update(self, du, dz) -> np.ndarray:
        du = np.asarray(du, float)
        if np.linalg.norm(du) < 1e-12:
            return self.T
        Pu = self.P @ du
        k = Pu / (self.lam + du @ Pu)
        err = np.asarray(dz, float) - self.T @ du
        self.T = self.T + np.outer(err, k)
        self.P = (self.P - np.outer(k, Pu)) / self.lam
        return self.T
