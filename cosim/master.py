"""Co-simulation master on fmpy's FMU2Slave API: rotor FMU <-> H-infinity controller FMU.

Rotor ``Fz_4c``/``Fz_4s`` -> controller inputs; controller ``eta_4c``/``eta_4s`` -> rotor flap
inputs; both stepped at one fixed communication step, time kept as t_k = t0 + k h (no drift),
the controller engaging at its ``engage_time``.  Both FMUs are always terminated and freed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.fmi_host import Slave
from fmu_rotor.trim import KNOT

LOGGED = ("Fz", "Fz_0", "Fz_4c", "Fz_4s", "psi", "beta_1", "zeta_1", "theta_1", "eta_1")


@dataclass
class Run:
    """Logged closed-loop signals (columns as the FMU variables) at every communication point."""

    time: np.ndarray
    rotor: dict
    eta_4c: np.ndarray
    eta_4s: np.ndarray
    step: float
    engage_time: float

    def amplitude(self) -> np.ndarray:
        return np.hypot(self.rotor["Fz_4c"], self.rotor["Fz_4s"])

    def window_mean(self, t0: float, t1: float) -> float:
        """Mean 4/rev amplitude over [t0, t1]."""
        sel = (self.time >= t0) & (self.time <= t1)
        return float(self.amplitude()[sel].mean())


def run_closed_loop(rotor_fmu, controller_fmu, speed_kt: float = 100.0, duration: float = 20.0,
                    engage_time: float = 7.0, enabled: bool = True, substeps: int = 8,
                    progress=None) -> Run:
    """Run the loop; ``substeps`` rotor integration steps per communication step."""
    with Slave(rotor_fmu, "rotor") as rotor, Slave(controller_fmu, "controller") as ctrl:
        rotor.initialize(airspeed=speed_kt * KNOT)
        ctrl.initialize(engage_time=engage_time, enabled=enabled)
        h = substeps * rotor.get("integrator_step")
        n = int(math.floor(duration / h + 1e-9))
        time = h * np.arange(n + 1)
        log = {k: np.empty(n + 1) for k in LOGGED}
        e4c = np.zeros(n + 1)
        e4s = np.zeros(n + 1)

        def record(k):
            for name, v in zip(LOGGED, rotor.get_reals(LOGGED)):
                log[name][k] = v

        record(0)
        every = max(1, n // 20)
        for k in range(n):
            t = time[k]
            fz = rotor.get_reals(["Fz_4c", "Fz_4s"])
            ctrl.set_reals(["Fz_4c", "Fz_4s"], fz)
            ctrl.step(t, h)
            u = ctrl.get_reals(["eta_4c", "eta_4s"])
            e4c[k + 1], e4s[k + 1] = u
            rotor.set_reals(["eta_4c", "eta_4s"], u)
            rotor.step(t, h)
            record(k + 1)
            if progress is not None and (k + 1) % every == 0:
                progress(k + 1, n)
    return Run(time, log, e4c, e4s, h, engage_time)
