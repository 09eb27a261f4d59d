"""Mixsed-sensitivity H-infinity design (paper eqs. 13-14) and its linear evaluation.

Sign convention: the paper writes u = K y and S = (I - G K)^-1; python-control / SLICOT design
u = -K_c y with S = (I + G K_c)^-1.  This module returns and stores ``K = -K_c`` (the paper's).

Plain numpy/scipy/python-control: no FMI imports.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass

import control
import numpy as np

from .blas import single_threaded
from .identification import MimoModel

CONVENTION = "u = K y, S = (I - G K)^-1"


@dataclass(frozen=True)
class Weights:
    """Weights of eq. (14): Wp_i(s) = (s/M + wB) / (s + wB A), Wu constant (u in rad)."""

    M: float = 1.5
    wB_rad_s: float = 0.1
    A: float = 0.4
    Wu: float = 1e5

    def __post_init__(self):
        for k, v in asdict(self).items():
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{k}: must be finite and > 0, got {v!r}")

    def wp(self) -> control.TransferFunction:
        return control.tf([1.0 / self.M, self.wB_rad_s], [1.0, self.wB_rad_s * self.A])

    def Wp(self) -> control.StateSpace:
        w = control.ss(self.wp())
        return control.append(w, w)

    def Wu_ss(self) -> control.StateSpace:
        # a scalar weight crashes augw: a 2x2 static StateSpace
        return control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)),
                          self.Wu * np.eye(2))


#: Named weight sets of ``obc design --preset``.
#:
#: * ``paper``: eq. (14) as published (M = 1.5, wB = 0.1 rad/s, A = 0.4, Wu = 1e5 1/rad).  A
#:   bounds the steady sensitivity |S(0)| <= gamma A (about 75 % reduction at best) and wB = 0.1
#:   rad/s gives a 10 s loop.
#: * ``tuned``: chosen on the identified models for speed and phase robustness together:
#:   wB = 1 rad/s (crossover about 1.5 rad/s: a 90 % time of about 1.5 s; the one-revolution
#:   Fourier window of the measured harmonics is a 0.08 s delay, so a faster loop loses the
#:   phase margin that a flap actuator error eats), A = 0.05 (|S(0)| about 0.034: 96.6 %),
#:   M = 1.5 (the paper's peak bound) and Wu = 3e3 1/rad, low enough that the effort weight
#:   does not shape the loop (the flaps move hundredths of a degree).  Linear scan on the six
#:   identified models: stable for an actuator phase error up to 91 / 89 / 87 deg at gain
#:   0.5 / 1 / 2 (the paper's weights, on the 100 kt model: 125 / 105 / 95 deg, converging in
#:   about 14 s).  docs/robust.md has the nonlinear figures.
PRESETS = {"paper": Weights(),
           "tuned": Weights(M=1.5, wB_rad_s=1.0, A=0.05, Wu=3e3)}


def plant(model: MimoModel) -> control.StateSpace:
    """State-space realisation of an identified 2x2 model (N/rad), minimal.

    Elements fitted behind the harmonic analysis' one-revolution window
    (:func:`controller.highorder.fit_tf`, all with the same window) are realised as G(s) W(s)
    I with G from their ``g_num``/``g_den`` and one balanced realisation of the window's Pade
    form per input: the same transfer functions as their ``num``/``den``, with the window's
    states once per input instead of once per element.
    """
    def realise(num_of, den_of) -> control.StateSpace:
        num = [[list(num_of(model.elements[i][j])) for j in range(2)] for i in range(2)]
        den = [[list(den_of(model.elements[i][j])) for j in range(2)] for i in range(2)]
        return control.minreal(control.ss(control.tf(num, den)), tol=1e-9, verbose=False)

    forms = [e.form or {} for row in model.elements for e in row]
    windows = {(f.get("window_s"), f.get("window_pade_order")) for f in forms}
    if all("g_num" in f for f in forms) and len(windows) == 1:
        from .highorder import window_tf

        G = realise(lambda e: e.form["g_num"], lambda e: e.form["g_den"])
        T, order = windows.pop()
        W = control.balred(control.ss(control.tf(*window_tf(T, order))), order)
        return G * control.append(W, W)
    return realise(lambda e: e.num, lambda e: e.den)


@dataclass
class Design:
    """Result of :func:`design`; ``K`` is the paper-sign controller (u = K y)."""

    K: control.StateSpace
    gamma: float  #: verified ||[Wp S; Wu K S]||_inf of the implemented controller
    gamma_opt: float  #: SLICOT's optimal gamma estimate
    gamma_factor: float
    weights: Weights
    design_speed_kt: float
    plant_order: int
    preset: str | None = None

    @property
    def order(self) -> int:
        return self.K.nstates

    def to_json(self) -> dict:
        return {"A": self.K.A.tolist(), "B": self.K.B.tolist(), "C": self.K.C.tolist(),
                "D": self.K.D.tolist(), "convention": CONVENTION,
                "units": {"input": "N (Fz_4c, Fz_4s)", "output": "rad (eta_4c, eta_4s)"},
                "gamma": self.gamma, "gamma_opt": self.gamma_opt,
                "gamma_factor": self.gamma_factor, "order": self.order,
                "plant_order": self.plant_order, "weights": asdict(self.weights),
                "preset": self.preset, "design_speed_kt": self.design_speed_kt}


def generalized_plant(G: control.StateSpace, w: Weights) -> control.StateSpace:
    """augw: inputs [w (2), u (2)], outputs [Wp v (2), Wu u (2), v (2)], v = w - G u."""
    with warnings.catch_warnings():
        # python-control's own augw calls its deprecated connect(): nothing for our users
        warnings.filterwarnings("ignore", message=r"connect\(\) is deprecated",
                                category=FutureWarning)
        return control.augw(G, w.Wp(), w.Wu_ss())


@single_threaded
def design(model: MimoModel, weights: Weights = Weights(), gamma_factor: float = 1.02
           ) -> Design:
    """Mixed-sensitivity design on one identified model.

    SLICOT sb10ad first estimates the optimal gamma (job 1), then builds the central
    controller at ``gamma_factor`` times it (job 4): slightly suboptimal, which avoids the
    near-singular optimal controller (a pole towards -1e6 rad/s).  The achieved norm is then
    measured independently on the closed loop with ``control.linfnorm``.
    """
    from slycot import sb10ad

    if not gamma_factor >= 1.0:
        raise ValueError(f"gamma_factor: must be >= 1, got {gamma_factor!r}")
    G = plant(model)
    P = generalized_plant(G, weights)
    n, m, p = P.nstates, P.ninputs, P.noutputs
    g_opt = sb10ad(n, m, p, 2, 2, 1e8, P.A, P.B, P.C, P.D, job=1)[0]
    out = sb10ad(n, m, p, 2, 2, gamma_factor * g_opt, P.A, P.B, P.C, P.D, job=4)
    Kc = control.ss(out[1], out[2], out[3], out[4])
    gamma = float(control.linfnorm(P.lft(Kc))[0])
    return Design(K=-Kc, gamma=gamma, gamma_opt=float(g_opt), gamma_factor=gamma_factor,
                  weights=weights, design_speed_kt=model.speed_kt, plant_order=G.nstates)


def load_controller(doc: dict) -> control.StateSpace:
    """The paper-sign controller from a ``controller.json`` document."""
    if doc.get("convention") != CONVENTION:
        raise ValueError(f"controller convention must be {CONVENTION!r}")
    return control.ss(np.array(doc["A"]), np.array(doc["B"]), np.array(doc["C"]),
                      np.array(doc["D"]))


@dataclass
class LoopEvaluation:
    """Linear closed loop of the paper-sign controller K on one identified model."""

    speed_kt: float
    stable: bool
    max_closed_loop_pole_real: float
    S0: np.ndarray  #: S(0), 2x2
    baseline: np.ndarray  #: (Fz_4c, Fz_4s) trimmed, N
    reduction_percent: float  #: 100 (1 - |S(0) d| / |d|), d = baseline
    S_peak: float
    T_peak: float
    disk_margin: float  #: alpha = 1 / ||S||_inf
    gain_margin_db: tuple[float, float]
    phase_margin_deg: float


def loops(G: control.StateSpace, K: control.StateSpace):
    """S, T, L = G K and K S for the paper-sign K (S = (I - G K)^-1)."""
    I2 = control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), np.eye(2))
    L = G * K
    S = control.feedback(I2, -L)  # (I - L)^-1
    T = I2 - S
    KS = K * S
    return S, T, L, KS


@single_threaded
def evaluate(model: MimoModel, K: control.StateSpace, baseline) -> LoopEvaluation:
    """Stability, steady-state reduction and margins of K on ``model``."""
    G = plant(model)
    S, T, L, KS = loops(G, K)
    cl_poles = S.poles()
    S0 = np.real(S(0))
    d = np.asarray(baseline, float)
    red = 100.0 * (1.0 - np.linalg.norm(S0 @ d) / np.linalg.norm(d))
    s_peak = float(control.linfnorm(S)[0])
    t_peak = float(control.linfnorm(T)[0])
    a = 1.0 / s_peak
    gm = (20 * math.log10(1 / (1 + a)), 20 * math.log10(1 / (1 - a)) if a < 1 else math.inf)
    pm = math.degrees(2 * math.asin(min(a / 2, 1.0)))
    return LoopEvaluation(model.speed_kt, bool(np.all(cl_poles.real < 0)),
                          float(np.max(cl_poles.real)), S0, d, red, s_peak, t_peak, a, gm, pm)
