"""Linear and steady-state analyses of the rotor: blade frequencies and flap authority."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import kernel
from .model import OperatingPoint, RotorModel
from .trim import TrimResult, periodic_orbit

DOF_NAMES = ("flap", "lag", "torsion")


def _blade_accel(model_K, psi, s6, u, op):
    out = kernel.blade_eval(psi, s6[0], s6[1], s6[2], s6[3], s6[4], s6[5], u, op, model_K)
    return np.array([s6[3], s6[4], s6[5], out[0], out[1], out[2]])


def blade_jacobian(K: np.ndarray, s6: np.ndarray, u: np.ndarray, op: np.ndarray,
                   psi: float = 0.0, h: float = 1e-6) -> np.ndarray:
    """6x6 Jacobian of one blade's first-order dynamics (central differences)."""
    J = np.zeros((6, 6))
    for j in range(6):
        d = np.zeros(6)
        d[j] = h
        J[:, j] = (_blade_accel(K, psi, s6 + d, u, op)
                   - _blade_accel(K, psi, s6 - d, u, op)) / (2 * h)
    return J


def _equilibrium(K, s6, u, op):
    """Rates zero, accelerations zero (hover / in vacuo: a time-invariant equilibrium)."""
    q = np.array(s6[:3], dtype=float)
    for _ in range(50):
        f = _blade_accel(K, 0.0, np.r_[q, 0, 0, 0], u, op)[3:]
        if np.max(np.abs(f)) < 1e-10:
            return np.r_[q, 0.0, 0.0, 0.0]
        J = blade_jacobian(K, np.r_[q, 0, 0, 0], u, op)[3:, :3]
        q = q - np.linalg.solve(J, f)
    raise RuntimeError("blade equilibrium did not converge")


@dataclass
class BladeMode:
    """One blade mode in the rotating frame."""

    dof: str
    frequency_per_rev: float  #: damped frequency / Omega
    natural_per_rev: float  #: |lambda| / Omega
    damping_ratio: float


def blade_modes(model: RotorModel, u: np.ndarray, op: OperatingPoint, *,
                in_vacuo: bool = False) -> list[BladeMode]:
    """Modes of one blade linearised about its hover equilibrium.

    Parameters
    ----------
    model : RotorModel
    u, op
        Hover trim inputs (cyclic zero) and operating point; with ``in_vacuo`` the air density
        is set to zero and the equilibrium recomputed.

    Returns
    -------
    list of BladeMode, ordered flap, lag, torsion (classified by the largest eigenvector share).
    """
    K = np.array(model.K)
    if in_vacuo:
        K[kernel.RHO_] = 0.0
    u = np.asarray(u, dtype=float)
    opa = op.as_array() if isinstance(op, OperatingPoint) else np.asarray(op, float)
    s0 = model.initial_state()[:6]
    s0[2] = 0.0
    eq = _equilibrium(K, s0, u, opa)
    lam, vec = np.linalg.eig(blade_jacobian(K, eq, u, opa))
    om = model.omega
    # scale the angle part of each eigenvector to compare DOFs by their rotations
    modes = {}
    for i in np.argsort(-np.abs(lam.imag)):
        if lam[i].imag < 0:
            continue
        share = np.abs(vec[:3, i])
        dof = DOF_NAMES[int(np.argmax(share))]
        if dof in modes:
            continue
        wn = abs(lam[i])
        modes[dof] = BladeMode(dof, lam[i].imag / om, wn / om, -lam[i].real / wn)
    return [modes[d] for d in DOF_NAMES if d in modes]


def table1_frequency_estimates(model: RotorModel) -> dict[str, float]:
    """Uncoupled in-vacuo estimates (per rev) from the diagonal terms of eqs. (1)-(3).

    Flap: [K_b + O^2 (I_b - I_t + m y_c (y_c - e_b))] / [I_b + m (y_c - e_b)^2];
    lag: [K_z + m O^2 e_z (y_c - e_z)] / [I_b + m (y_c - e_z)^2 + m x_c^2];
    torsion: [K_t + m x_c^2 O^2] / (I_t + m x_c^2) (propeller moment of the offset mass).
    """
    p = model.params
    O = p.omega_rad_s
    m = p.m_blade_kg
    fl = ((p.K_beta_Nm_rad + O**2 * (p.I_b_kgm2 - p.I_theta_kgm2 + m * p.y_c_m
                                     * (p.y_c_m - p.e_beta_m)))
          / (p.I_b_kgm2 + m * (p.y_c_m - p.e_beta_m) ** 2))
    lg = ((p.K_zeta_Nm_rad + m * O**2 * p.e_zeta_m * (p.y_c_m - p.e_zeta_m))
          / (p.I_b_kgm2 + m * (p.y_c_m - p.e_zeta_m) ** 2 + m * p.x_c_m**2))
    to = (p.K_theta_Nm_rad + m * p.x_c_m**2 * O**2) / (p.I_theta_kgm2 + m * p.x_c_m**2)
    return {"flap": math.sqrt(fl) / O, "lag": math.sqrt(lg) / O, "torsion": math.sqrt(to) / O}


@dataclass
class FlapStep:
    """Steady change of the 4/rev vertical force for a 1 deg flap step at one speed."""

    speed_kt: float
    input: str  #: "eta_4c" or "eta_4s"
    dFz4c_N: float
    dFz4s_N: float

    @property
    def magnitude_N(self) -> float:
        """|delta Fz_4| in N per degree."""
        return math.hypot(self.dFz4c_N, self.dFz4s_N)


def flap_steps(model: RotorModel, trim_result: TrimResult,
               amplitude_rad: float = math.radians(1.0)) -> list[FlapStep]:
    """Steady 4/rev Fz change for a step in eta_4c and, separately, eta_4s.

    Computed on the periodic orbit with the flap input held, so it is the final value of the
    step response, free of transients.
    """
    op = trim_result.operating_point(model)
    base = trim_result.orbit
    if base is None:
        base = periodic_orbit(model, trim_result.u, op)
    c0, s0 = base.harmonic("Fz", 4)
    out = []
    for j, name in ((3, "eta_4c"), (4, "eta_4s")):
        u = trim_result.u.copy()
        u[j] = amplitude_rad
        orb = periodic_orbit(model, u, op, base.x0)
        c, s = orb.harmonic("Fz", 4)
        out.append(FlapStep(trim_result.speed_kt, name, c - c0, s - s0))
    return out
