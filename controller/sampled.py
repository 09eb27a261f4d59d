"""The loop as the co-simulation runs it: identified plant and controller at the samples.

The master exchanges the harmonics once per communication step ``Ts``: the controller FMU runs
the exact zero-order-hold discretisation of its continuous controller, and the rotor's
harmonics are sampled at the ends of the steps.  :func:`sampled_plant` realises an identified
2x2 plant so at the samples, exactly: for the elements fitted behind the one-revolution window
(:func:`controller.highorder.fit_tf`) the ZOH response of G(s)/s differenced over the window
(no Pade approximation), otherwise the ZOH of ``num/den``.  :func:`actuator_set_growth` closes
the loop with a flap actuator error ``g R(phi)`` (gain ``g``, phase lag ``phi`` of the harmonic
pair, as :class:`cosim.sim.master.Actuator`) and returns the fastest growth rate of its
modes: negative is stable.

Plain numpy/scipy/python-control: no FMI imports.
"""

from __future__ import annotations

import math

import control
import numpy as np

from .identification import MimoModel


def _difference(n: int, Ts: float) -> control.StateSpace:
    """``(1 - z^-n) / (n Ts)``: the window's average from the running integral."""
    A = np.eye(n, k=-1)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = np.zeros((1, n))
    C[0, -1] = -1.0 / (n * Ts)
    return control.ss(A, B, C, np.array([[1.0 / (n * Ts)]]), Ts)


def sampled_element(fit, Ts: float) -> control.StateSpace:
    """One element at the samples of the held input (exact; minimal)."""
    form = fit.form or {}
    if "g_num" in form:
        integral = control.c2d(control.ss(control.tf(
            list(form["g_num"]), list(np.polymul(form["g_den"], [1.0, 0.0])))), Ts, "zoh")
        # the integrator's pole at z = 1 cancels against the difference's zero there
        return control.minreal(integral * _difference(int(form["window_samples"]), Ts),
                               tol=1e-7, verbose=False)
    return control.c2d(control.ss(control.tf(list(fit.num), list(fit.den))), Ts, "zoh")


def sampled_plant(model: MimoModel, Ts: float) -> control.StateSpace:
    """The 2x2 identified plant at the samples, inputs (eta_4c, eta_4s), outputs (Fz_4c,
    Fz_4s)."""
    E = [sampled_element(model.elements[i][j], Ts) for i in range(2) for j in range(2)]
    big = control.append(*E)
    into = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [0.0, 1.0]])
    out = np.array([[1.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0]])
    return control.ss(big.A, big.B @ into, out @ big.C, out @ big.D @ into, Ts)


def actuator_set_growth(G: control.StateSpace, K: control.StateSpace, gain: float,
                        phase_rad: float) -> float:
    """Fastest growth rate [1/s] of the sampled loop ``y = G g R(phi) u``, ``u = K y``.

    Parameters
    ----------
    G : control.StateSpace
        Sampled plant (:func:`sampled_plant`), time step ``Ts``.
    K : control.StateSpace
        Paper-sign continuous controller (u = K y, :mod:`controller.hinf`), run as its ZOH
        discretisation at ``Ts`` (what the controller FMU does).
    gain, phase_rad : float
        Actuator gain and phase lag.

    Returns
    -------
    float
        ``max ln|z| / Ts`` over the closed loop's poles (negative: stable).  Poles within 1e-7
        of z = 1 left by an exact pole-zero cancellation of the plant's realisation are not
        closed-loop modes and are skipped.
    """
    Ts = G.dt
    c, s = math.cos(phase_rad), math.sin(phase_rad)
    R = control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)),
                   gain * np.array([[c, -s], [s, c]]), Ts)
    Kd = control.c2d(K, Ts, "zoh")
    p = control.feedback(G * R * Kd, np.eye(2), sign=+1).poles()
    p = p[np.abs(p - 1.0) > 1e-7]
    return float(np.max(np.log(np.abs(p))) / Ts)
