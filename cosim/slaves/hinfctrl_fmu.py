"""pythonfmu slave of the H-infinity vibration controller (FMI 2.0 co-simulation).

Reads the paper-sign controller u = K y (y: Fz_4c, Fz_4s in N; u: eta_4c, eta_4s in rad) from
its bundled ``hinfctrl_controller.json`` and implements it exactly for a held input:
x_{k+1} = Ad x_k + Bd y_k, u_{k+1} = C x_{k+1} + D y_k (ZOH discretisation at the communication
step, computed on the first step and whenever the step changes), so there is no direct
feedthrough.  Before ``engage_time`` the state is at rest and the outputs are zero; engagement
starts from rest, so the command is continuous (bumpless).  The flap amplitude
sqrt(eta_4c^2 + eta_4s^2) is limited to ``flap_limit``; when the limit acts, the state is scaled
back onto it (anti-windup: the state never asks for more than the actuator gives).
"""

from __future__ import annotations

import copy
import math

import numpy as np
from pythonfmu import DefaultExperiment, Fmi2Slave
from scipy.linalg import expm

try:  # inside the FMU: modules bundled under names unique to this FMU
    import hinfctrl_support as fmi
except ImportError:  # from the source tree
    from cosim.slaves import fmi_support as fmi

C = fmi.Fmi2Causality
V = fmi.Fmi2Variability
I = fmi.Fmi2Initial  # noqa: E741
DATA_FILE = "hinfctrl_controller.json"
CONVENTION = "u = K y, S = (I - G K)^-1"


def zoh(A, B, h):
    """Exact zero-order-hold discretisation (Ad, Bd) of x' = A x + B u at step h."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A * h
    M[:n, n:] = B * h
    E = expm(M)
    return E[:n, :n], E[:n, n:]


class HinfController(Fmi2Slave):
    author = "obc-hinf"
    description = ("Mixed-sensitivity H-infinity controller of the 4/rev vertical hub force with "
                   "4/rev trailing-edge flaps (paper eqs. 13-14), u = K y; exact ZOH "
                   "discretisation, engagement at engage_time, flap limit with anti-windup.")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.failed = None
        self.bad_inputs = set()
        data = fmi.load_resource_json(self.resources, DATA_FILE, __file__)
        self._data = data
        fmi.add_controller_interface(self, engage_doc="time at which the controller starts "
                                     "acting (outputs zero and state at rest before)")
        self.order = 0 if data is None else len(data["A"])
        fmi.add_integer(self, "order", causality=C.calculatedParameter, variability=V.fixed,
                        description="number of controller states", getter=lambda: self.order)
        self.gamma = 0.0 if data is None else float(data["gamma"])
        fmi.add_real(self, "gamma", causality=C.calculatedParameter, variability=V.fixed,
                     description="verified H-infinity norm of [Wp S; Wu K S] of the design",
                     getter=fmi.getter(self, "gamma"))
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=20.0,
                                                    step_size=0.019561815336463225)
        self._x = None
        self._t_now = 0.0
        self._disc_h = None
        self._Ad = self._Bd = None

    # ---------------------------------------------------------------- FMI entry points
    setup_experiment = fmi.setup_experiment
    exit_initialization_mode = fmi.exit_initialization_mode
    do_step = fmi.do_step

    def _setup(self, start_time):
        self._t_now = float(start_time)

    def _initialize(self):
        if self.bad_inputs:
            raise ValueError(f"non-finite value set for {sorted(self.bad_inputs)}")
        if self._data is None:
            raise ValueError(f"controller data {DATA_FILE} missing from the FMU resources")
        if self._data.get("convention") != CONVENTION:
            raise ValueError(f"controller data must use the convention {CONVENTION!r}")
        if not self.flap_limit > 0.0:
            raise ValueError(f"flap_limit: must be > 0 rad, got {self.flap_limit!r}")
        if not self.engage_time >= 0.0:
            raise ValueError(f"engage_time: must be >= 0 s, got {self.engage_time!r}")
        self._A = np.array(self._data["A"], dtype=float)
        self._B = np.array(self._data["B"], dtype=float)
        self._C = np.array(self._data["C"], dtype=float)
        self._D = np.array(self._data["D"], dtype=float)
        self._x = np.zeros(self._A.shape[0])
        self.eta_4c = self.eta_4s = 0.0
        self.engaged = False
        self.saturated = False

    def _do_step(self, current_time, step_size):
        started = fmi.begin_step(self, current_time, step_size)
        if started is None:
            return False
        t, h = started
        if not self.enabled or t < self.engage_time - 1e-9 * max(1.0, h):
            self.eta_4c = self.eta_4s = 0.0
            return True
        if not self.engaged:
            self.engaged = True
            self.log(f"engaged at t = {t:.4f} s", fmi.Fmi2Status.ok)
        if self._disc_h != h:
            self._Ad, self._Bd = zoh(self._A, self._B, h)
            self._disc_h = h
        y = np.array([self.Fz_4c, self.Fz_4s])
        x = self._Ad @ self._x + self._Bd @ y
        u = self._C @ x + self._D @ y
        amp = math.hypot(u[0], u[1])
        sat = amp > self.flap_limit
        if sat:
            scale = self.flap_limit / amp
            u = u * scale
            if not np.any(self._D):  # u = C x: scaling the state puts it on the limit
                x = x * scale
            if not self.saturated:
                self.log(f"flap command {math.degrees(amp):.3f} deg limited to "
                         f"{math.degrees(self.flap_limit):.3f} deg", fmi.Fmi2Status.warning)
        self.saturated = sat
        self._x = x
        self.eta_4c, self.eta_4s = float(u[0]), float(u[1])
        return True

    # ---------------------------------------------------------------- FMU state
    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state["__internal__"] = {
            "x": None if self._x is None else self._x.tolist(), "t_now": self._t_now,
            "eta": [self.eta_4c, self.eta_4s], "engaged": self.engaged,
            "saturated": self.saturated, "failed": self.failed,
            "bad_inputs": sorted(self.bad_inputs)}
        return copy.deepcopy(state)

    def _set_fmu_state(self, state):
        state = copy.deepcopy(state)
        internal = state.pop("__internal__")
        super()._set_fmu_state(state)
        self._x = None if internal["x"] is None else np.array(internal["x"])
        self._t_now = internal["t_now"]
        self.eta_4c, self.eta_4s = internal["eta"]
        self.engaged = internal["engaged"]
        self.saturated = internal["saturated"]
        self.failed = internal["failed"]
        self.bad_inputs = set(internal["bad_inputs"])
