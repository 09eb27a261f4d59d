"""Python face of the station-based rotor kernel: stepper, flight-condition context and trim.

:class:`StationRotorModel` is the counterpart of :class:`fmu_rotor.model.RotorModel` for every
:class:`~fmu_rotor.config.ModelConfig` other than ``paper``.  Nothing here keeps state between
calls: the caller owns the continuous state ``x`` and the wake's discrete state
:class:`WakeState` (tip-vortex strengths of the last revolution and the inflow table made from
them); :class:`AeroContext` holds what depends on the flight condition only (Peters-He matrices,
prescribed-wake influence coefficients).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import VIBRATION, ModelConfig
from ..harmonics import window_harmonics
from ..inflow import field, induced_inflow, peters_he, thrust_coefficient, wake
from ..kernel import per_blade_inputs
from ..model import (
    DEFAULT_STEPS_PER_REV,
    OperatingPoint,
    RotorGrid,
    RotorModel,
    as_inputs,
)
from ..params import RotorParams
from ..quadrature import span_stations  # noqa: F401  (re-exported: the model's stations)
from ..structure import beam  # noqa: F401  (used by elastic; imported here, see below)
from ..structure.blade import ElasticBladeProperties
from ..structure.modal import elastic_constants
from ..trim import KNOT, TrimError, requirements, trim
from . import kernel as vkernel  # noqa: I001

# Every submodule the station models use is imported here, at import time: inside an FMU the
# package is the FMU's bundled copy, and a lazy import after the first instance's extraction
# folder is gone fails (measured: "No module named 'ec145rotor_core.structure.blade'" in the
# second instance of a process).

#: Speed of sound (m/s), ISA sea level, for the compressibility option.
SPEED_OF_SOUND_M_S = 340.3


@dataclass
class AeroContext:
    """Flight-condition data of the kernel: operating point, inflow matrices, wake influence."""

    op: np.ndarray  #: (V, alpha_shaft, lambda_i)
    mu: float
    lam_total: float  #: mean inflow ratio through the disc used for the matrices
    CT: float
    ph: tuple  #: (D, Minv, m, is_sin, c, phi) Peters-He arrays (empty for uniform inflow)
    infl: np.ndarray  #: (n_st, Na, 4, n_age) wake influence (zeros when the wake is off)
    proj: np.ndarray
    basis: np.ndarray
    wake_lam_total: float = 0.0  #: mean inflow the wake geometry was built at
    #: pitch offsets of the four blades (rad; :class:`fmu_rotor.model.OperatingPoint`)
    blade_pitch_offsets: tuple = (0.0, 0.0, 0.0, 0.0)

    def key(self) -> tuple:
        """What the context is a function of (with the model): op, inflows, C_T, and the
        blade pitch offsets."""
        return (tuple(float(v) for v in self.op), float(self.lam_total), float(self.CT),
                float(self.wake_lam_total), tuple(float(v) for v in self.blade_pitch_offsets))

    def inputs(self, u) -> np.ndarray:
        """Kernel inputs for ``u`` (9 or 5 entries) with this context's pitch offsets
        (:func:`fmu_rotor.kernel.per_blade_inputs`)."""
        return per_blade_inputs(as_inputs(u), self.blade_pitch_offsets)


@dataclass
class WakeState:
    """Discrete state of the prescribed wake, table ``wtab`` (4, n_st, Na) and ``G``.

    ``G`` (4, Na): the tip-vortex strengths of the last revolution; with the blade-passage
    forcing (``ModelConfig.inflow_forcing``) (4 + n_inflow, Na): rows 4 + j also hold the
    finite-state forcing of the last revolution, whose blade-passage average drives the
    inflow states (:func:`fmu_rotor.station.kernel.rotor_eval_v`).
    """

    G: np.ndarray
    wtab: np.ndarray

    def copy(self) -> WakeState:
        """Deep copy."""
        return WakeState(self.G.copy(), self.wtab.copy())


#: largest omega h of the stiffest elastic mode (clamped frequency) for the RK4 step: its
#: stability limit on the imaginary axis is 2 sqrt 2 = 2.83, less a margin for the centrifugal
#: stiffening and the couplings; measured at 100 kt and 64 steps/rev: 5/2/1 modes (omega h =
#: 1.54) trim, 4/2/2 (2.36) and 5/3/2 (2.64) diverge (a ZeroDivisionError deep in the kernel)
RK4_OMEGA_H_MAX = 2.0


def _check_rk4_step(E: np.ndarray, omega_rad_s: float, steps_per_rev: int, modes) -> None:
    """ValueError naming the steps per revolution the stiffest kept mode needs."""
    from fmu_rotor.structure.modal import block_offsets

    n = int(round(E[0]))
    if n == 0:
        return
    o_w = block_offsets(n)[4]
    per_rev = float(E[o_w:o_w + n].max()) / omega_rad_s
    need = math.ceil(2.0 * math.pi * per_rev / RK4_OMEGA_H_MAX)
    if steps_per_rev < need:
        raise ValueError(f"elastic_modes {tuple(modes)}: the stiffest mode ({per_rev:.2f}/rev "
                         f"clamped) needs at least {need} RK4 steps per revolution for a stable "
                         f"step (omega h <= {RK4_OMEGA_H_MAX}), got {steps_per_rev}; keep "
                         "fewer modes or take more steps")


class StationRotorModel(RotorGrid):
    """Rotor model on span stations with the sub-models of ``config`` switched on.

    Parameters
    ----------
    params : RotorParams, optional
    config : ModelConfig, optional
        Default: the ``vibration`` model.
    steps_per_rev : int, optional
    blade_props : ElasticBladeProperties, optional
        Property set of the elastic blade (default: the EC-145-like blade).
    """

    def __init__(self, params: RotorParams | None = None, config: ModelConfig = VIBRATION,
                 steps_per_rev: int = DEFAULT_STEPS_PER_REV, blade_props=None):
        super().__init__(params, steps_per_rev)
        self.config = config
        passage = config.inflow != "uniform" and config.inflow_forcing == "passage"
        na = config.wake_azimuths if config.wake or passage else 4
        if (config.wake or passage) and self.steps_per_rev % na:
            raise ValueError(f"steps_per_rev: must be a multiple of wake_azimuths={na}, got "
                             f"{self.steps_per_rev}")
        self.n_azimuth = na
        self.rs, self.ws, self.fl = span_stations(self.params, config.stations)
        self.cfg = np.zeros(vkernel.N_CF)
        self.cfg[vkernel.CF_UNSTEADY] = float(config.unsteady)
        self.cfg[vkernel.CF_COMPRESS] = float(config.compressible)
        self.cfg[vkernel.CF_DYNAMIC] = float(config.inflow != "uniform")
        self.cfg[vkernel.CF_WAKE] = float(config.wake)
        self.cfg[vkernel.CF_ASOUND] = SPEED_OF_SOUND_M_S
        self.cfg[vkernel.CF_GAMMA_R] = (self.params.R1_m if config.wake_strength_span
                                        == "outboard" else 0.0)
        self.cfg[vkernel.CF_PASSAGE] = float(passage)
        self.cfg[vkernel.CF_WAKE_UPDATES] = float(config.wake_updates_per_rev)
        if config.inflow == "uniform":
            self.ph_basis = None
            self.n_inflow = 0
        else:
            self.ph_basis = (peters_he.basis(1, 1) if config.inflow == "pitt-peters"
                             else peters_he.basis(config.inflow_harmonics,
                                                  config.inflow_radial_power))
            self.n_inflow = self.ph_basis.n_states
        if config.blade == "elastic":
            props = blade_props if blade_props is not None else ElasticBladeProperties()
            E, _names, shapes = elastic_constants(props, self.params,
                                                  *config.elastic_modes,
                                                  rbar_stations=self.rs / self.params.R_m)
            self.E = np.ascontiguousarray(E, dtype=float)
            self.S = np.ascontiguousarray(shapes["table"], dtype=float)
            self.mode_names = tuple(shapes["mode_names"])
            tip = elastic_constants(props, self.params, *config.elastic_modes,
                                    rbar_stations=[props.r_tip_m / self.params.R_m])[2]
            #: (3, n): flap (up, m), lag (lead, m) and twist (nose up, rad) at the tip per mode
            self.tip_shapes = np.array([tip["w"][0], tip["v"][0], tip["phi"][0]])
            _check_rk4_step(self.E, self.params.omega_rad_s, steps_per_rev,
                            config.elastic_modes)
        else:
            self.E = np.zeros(0)
            self.S = np.zeros((5, self.rs.size, 0))
            self.mode_names = ()
            self.tip_shapes = np.zeros((3, 0))
        self.n_modes = self.S.shape[2]
        self.nb = vkernel.N_BLADE_STATE + 2 * self.n_modes  #: states per blade
        self.n_state = vkernel.n_state(self.rs.size, self.n_inflow, self.n_modes)

    # ------------------------------------------------------------------ basics
    @property
    def inflow_slice(self) -> slice:
        """Position of the inflow states in ``x``."""
        return slice(self.n_state - self.n_inflow, self.n_state)

    def defect_scale(self) -> np.ndarray:
        """Weights that make a state change comparable across states, for periodicity tests:
        angles (rad) and modal coordinates as they are, their rates per radian of rotation
        (times 1/Omega), the lag states (m/s) per tip speed."""
        scale = np.ones(self.n_state)
        nb, nm = self.nb, self.n_modes
        for b in range(4):
            scale[nb * b + 3:nb * b + 6] = 1.0 / self.omega
            scale[nb * b + 6 + nm:nb * b + 6 + 2 * nm] = 1.0 / self.omega
        scale[4 * nb:4 * nb + 8 * self.rs.size] = 1.0 / self.params.tip_speed_m_s
        return scale

    def tip_deflections(self, x: np.ndarray) -> np.ndarray:
        """(4, 3): tip flap deflection (m, up), lag deflection (m, lead) and elastic twist
        (rad, nose up) of each blade relative to its rigid hinge-chain position."""
        out = np.zeros((4, 3))
        nm = self.n_modes
        for b in range(4):
            a = x[self.nb * b + 6:self.nb * b + 6 + nm]
            out[b] = self.tip_shapes @ a
        return out

    def initial_state(self) -> np.ndarray:
        """Blades at the precone angle at rest, lag and inflow states zero."""
        x = np.zeros(self.n_state)
        x[0:4 * self.nb:self.nb] = self.params.precone_rad
        return x

    def context(self, op: OperatingPoint, CT: float | None = None,
                lam_total: float | None = None,
                wake_influence: np.ndarray | None = None,
                wake_lam_total: float | None = None) -> AeroContext:
        """Flight-condition arrays at ``op`` (and thrust coefficient ``CT``).

        ``lam_total`` (mean inflow through the disc for the Peters-He mass flow and wake skew)
        defaults to ``mu tan(alpha) + op.lambda_i``; ``CT`` to the weight's.  A given
        ``wake_influence`` (built at ``wake_lam_total``) is reused instead of rebuilding the
        wake geometry; without it the wake is built at ``wake_lam_total`` (default
        ``lam_total``).
        """
        p = self.params
        mu = op.speed_m_s * math.cos(op.alpha_shaft_rad) / p.tip_speed_m_s
        if CT is None:
            CT = thrust_coefficient(p.weight_N, p)
        if lam_total is None:
            lam_total = mu * math.tan(op.alpha_shaft_rad) + op.lambda_i
        lam_ind = lam_total - mu * math.tan(op.alpha_shaft_rad)
        wake_lam = lam_total if wake_lam_total is None else float(wake_lam_total)
        rbar = self.rs / p.R_m
        nst = self.rs.size
        if self.ph_basis is not None:
            if self.config.inflow == "pitt-peters":  # the published 3-state model
                a = peters_he.pitt_peters_arrays(mu, lam_total, lam_ind, rbar)
            else:
                a = peters_he.kernel_arrays(self.ph_basis, mu, lam_total, lam_ind, rbar)
            ph = (np.ascontiguousarray(a.D, dtype=float), np.ascontiguousarray(a.Minv, float),
                  np.ascontiguousarray(a.m, np.int64), np.ascontiguousarray(a.is_sin, np.int64),
                  np.ascontiguousarray(a.forcing_coef, float),
                  np.ascontiguousarray(a.phi, float))
            basis, proj = field.smooth_basis(rbar, self.ws, self.n_azimuth, a.m, a.is_sin, a.phi)
        else:
            ph = (np.zeros((0, 0)), np.zeros(0), np.zeros(0, np.int64), np.zeros(0, np.int64),
                  np.zeros(0), np.zeros((0, nst)))
            basis, proj = field.smooth_basis(rbar, self.ws, self.n_azimuth)
        if self.config.wake and self.config.wake_split == "harmonics":
            basis, proj = field.harmonic_basis(self.n_azimuth, self.config.split_harmonic)
        if self.config.wake and wake_influence is not None:
            infl = wake_influence
        elif self.config.wake:
            settings = wake.WakeSettings(
                n_turns=self.config.wake_turns, release_rbar=self.config.wake_release_rbar,
                core_radius_chords=self.config.wake_core_chords,
                near_wake_cutoff_rad=self.config.wake_near_cutoff_rad)
            w = wake.prescribed_wake(rbar, mu, wake_lam, CT, p.chord_m / p.R_m,
                                     n_azimuth=self.n_azimuth, settings=settings).fold()
            infl = np.ascontiguousarray(w.influence, dtype=float)
        else:
            infl = np.zeros((nst, self.n_azimuth, 4, 1))
        return AeroContext(op.as_array(), mu, lam_total, CT, ph, infl, proj, basis, wake_lam,
                           op.blade_pitch_offsets_rad)

    @property
    def passage_forcing(self) -> bool:
        """True when the finite-state inflow is forced by the blade-passage average."""
        return bool(self.cfg[vkernel.CF_PASSAGE])

    @property
    def wake_rows(self) -> int:
        """Rows of the wake state ``G``: 4, plus the finite-state forcing samples of the
        blade-passage forcing (``n_inflow``)."""
        return 4 + (self.n_inflow if self.passage_forcing else 0)

    def new_wake_state(self) -> WakeState:
        """Zero tip-vortex strengths, forcing samples and table."""
        return WakeState(np.zeros((self.wake_rows, self.n_azimuth)),
                         np.zeros((4, self.rs.size, self.n_azimuth)))

    def wake_state(self, G: np.ndarray, ctx: AeroContext) -> WakeState:
        """Wake state with ``G`` (:class:`WakeState`) and the inflow table made from it."""
        G = np.array(G, dtype=float)
        if G.shape != (self.wake_rows, self.n_azimuth):
            raise ValueError(f"G: must have shape {(self.wake_rows, self.n_azimuth)}, got "
                             f"{G.shape}")
        ws = WakeState(G, np.zeros((4, self.rs.size, self.n_azimuth)))
        if self.config.wake:
            vkernel.update_wake_table(ctx.infl, ws.G, ws.wtab, ctx.proj, ctx.basis)
        return ws

    # ------------------------------------------------------------------ evaluation
    def derivatives(self, t: float, x: np.ndarray, u: np.ndarray, ctx: AeroContext,
                    ws: WakeState | None = None) -> tuple[np.ndarray, np.ndarray]:
        """State derivative and loads (``vkernel.LOAD_NAMES_V``) at ``(t, x, u)``; ``u`` as
        :func:`fmu_rotor.model.as_inputs` (9 or 5 entries), the blades' pitch offsets from
        ``ctx``."""
        ws = ws if ws is not None else self.new_wake_state()
        xdot = np.empty(self.n_state)
        loads = np.empty(vkernel.N_LOADS_V)
        na = ws.G.shape[1]
        wcol = int(math.floor(self.omega * float(t) / (2.0 * math.pi) * na + 1e-9)) % na
        vkernel.rotor_eval_v(float(t), np.ascontiguousarray(x, float),
                             ctx.inputs(u), ctx.op, self.K, self.cfg, self.rs,
                             self.ws, self.fl, self.E, self.S, *ctx.ph, ws.wtab, xdot, loads,
                             ws.G, -1, wcol)
        return xdot, loads

    def step(self, k0: int, x: np.ndarray, u: np.ndarray, ctx: AeroContext, ws: WakeState,
             nsteps: int, t0: float | None = None):
        """Integrate ``nsteps`` grid steps from grid index ``k0``; inputs are not modified.

        Returns ``x_end``, ``loads`` (nsteps + 1, N_LOADS_V), ``states`` (nsteps + 1, n) and the
        updated :class:`WakeState`.  ``t0`` defaults to ``k0 dt``.
        """
        xs = np.array(x, dtype=float)
        w = ws.copy()
        n = int(nsteps)
        L = np.empty((n + 1, vkernel.N_LOADS_V))
        X = np.empty((n + 1, self.n_state))
        t0 = k0 * self.dt if t0 is None else float(t0)
        vkernel.rk4_run_v(t0, xs, ctx.inputs(u), ctx.op, self.K, self.cfg,
                          self.rs, self.ws, self.fl, self.E, self.S, *ctx.ph, ctx.infl, w.G,
                          w.wtab, ctx.proj,
                          ctx.basis, int(k0), self.steps_per_rev, self.dt, n, L, X)
        return xs, L, X, w


# ---------------------------------------------------------------------- trim
@dataclass
class StationOrbit:
    """One revolution of the (converged) response, from psi = 0."""

    x0: np.ndarray
    wake: WakeState
    loads: np.ndarray  # (N + 1, N_LOADS_V)
    states: np.ndarray
    psi: np.ndarray
    defect: float

    def mean(self, name: str) -> float:
        """Mean of a load over the revolution."""
        return float(self.loads[:-1, vkernel.LOAD_NAMES_V.index(name)].mean())

    def harmonic(self, name: str, n: int) -> tuple[float, float]:
        """cos/sin Fourier coefficients of order n of a load over the revolution."""
        c, s = window_harmonics(self.loads[:-1, vkernel.LOAD_NAMES_V.index(name)],
                                self.psi[:-1], n)
        return float(c), float(s)


@dataclass
class StationTrim:
    """Trim of a station model; angles in rad, forces in N."""

    speed_kt: float
    theta_0: float
    theta_1c: float
    theta_1s: float
    alpha_shaft: float
    lambda_i: float  #: uniform induced inflow of the operating point (Glauert at the thrust)
    lambda_mean: float  #: disc-mean induced inflow the stations see (all inflow models)
    residual: float
    defect: float
    revolutions: int
    orbit: StationOrbit
    ctx: AeroContext

    @property
    def u(self) -> np.ndarray:
        """Kernel inputs (``fmu_rotor.model.INPUT_NAMES``) with zero flap."""
        return as_inputs([self.theta_0, self.theta_1c, self.theta_1s, 0.0, 0.0])

    def operating_point(self) -> OperatingPoint:
        """Operating point (the uniform ``lambda_i`` is used only by uniform inflow)."""
        return OperatingPoint(self.speed_kt * KNOT, self.alpha_shaft, self.lambda_i)

    def to_json(self) -> dict:
        """Trim record (radians, SI), with the full state and wake strengths at psi = 0."""
        o = self.orbit
        c, s = o.harmonic("Fz", 4)
        return {"speed_kt": self.speed_kt, "theta_0": self.theta_0, "theta_1c": self.theta_1c,
                "theta_1s": self.theta_1s, "alpha_shaft": self.alpha_shaft,
                "lambda_i": self.lambda_i, "lambda_mean": self.lambda_mean,
                "Fz_mean": o.mean("Fz"), "residual": self.residual,
                "defect": self.defect, "revolutions": self.revolutions, "Fz4c": c, "Fz4s": s,
                "Fz4_amplitude": math.hypot(c, s), "x0": o.x0.tolist(),
                "wake_G": o.wake.G.tolist(), "lam_total": self.ctx.lam_total}


def _residual(model, orbit_loads, V, alpha):
    p = model.params
    W = p.weight_N
    T_req, H_req = requirements(model, V, alpha)
    names = vkernel.LOAD_NAMES_V
    m = orbit_loads[:-1].mean(axis=0)
    r = np.array([m[names.index("Fz")] - T_req, m[names.index("Fx")] - H_req,
                  m[names.index("Mx")], m[names.index("My")]])
    return r / np.array([W, W, W * p.R_m, W * p.R_m]), T_req


def trim_station(model: StationRotorModel, speed_kt: float, *, start=None, tol: float = 1e-7,
                 defect_tol: float = 1e-7, max_revs: int = 600) -> StationTrim:
    """Propulsive moment trim of a station model by marching the full state to periodicity.

    The trim conditions are those of :func:`fmu_rotor.trim.trim` (mean thrust and propulsive
    force for the fuselage drag, zero mean hub roll and pitch moments).  The rotor is marched
    revolution by revolution with the full state (blades, lag states, inflow states, wake
    strengths); between revolutions the controls and shaft tilt take a Newton step on the
    residual of the last revolution (finite-difference Jacobian, refreshed when convergence
    stalls), the uniform inflow follows the thrust (Glauert) and the inflow matrices follow the
    mean inflow.  Converged when the relative residual is below ``tol`` and the state repeats
    over a revolution to ``defect_tol`` (weighted by :meth:`StationRotorModel.defect_scale`).

    Parameters
    ----------
    start : TrimResult, optional
        Starting point (default: the ``paper`` trim at this speed).

    Raises
    ------
    fmu_rotor.trim.TrimError
    """
    if not (math.isfinite(speed_kt) and speed_kt >= 0.0):
        raise ValueError(f"speed_kt: must be finite and >= 0, got {speed_kt!r}")
    p = model.params
    N = model.steps_per_rev
    V = speed_kt * KNOT
    if start is None:
        start = trim(RotorModel(p, N), speed_kt)
    z = np.array([start.theta_0, start.theta_1c, start.theta_1s, start.alpha_shaft])
    lam_i = start.lambda_i
    op = OperatingPoint(V, float(z[3]), lam_i)
    ctx = model.context(op)
    x = model.initial_state()
    if start.orbit is not None:
        for b in range(4):
            x[model.nb * b:model.nb * b + 6] = start.orbit.x0[6 * b:6 * b + 6]
    if model.n_inflow:
        # start the (0,1) state at the uniform inflow
        a0 = np.zeros(model.n_inflow)
        a0[0] = 1.0
        x[model.inflow_slice] = a0 * lam_i / peters_he.mean_inflow(model.ph_basis, a0)
    ws = model.new_wake_state()
    k = 0
    revs = 0
    dscale = model.defect_scale()

    def march(xv, wsv, zv, nrev, kv):
        u = as_inputs([zv[0], zv[1], zv[2], 0.0, 0.0])
        xe, L, X, we = model.step(kv, xv, u, ctx, wsv, nrev * N)
        return xe, L[-(N + 1):], X[-(N + 1):], we

    def refresh_context(zv, L):
        nonlocal ctx, lam_i
        T_req = _residual(model, L, V, zv[3])[1]
        lam_i = induced_inflow(V, float(zv[3]), max(T_req, 0.0), p)
        mu = V * math.cos(zv[3]) / p.tip_speed_m_s
        lam_tot = mu * math.tan(zv[3]) + (lam_i if model.n_inflow == 0 else
                                          float(L[:-1, vkernel.L_LAM].mean()))
        # the wake geometry is rebuilt only when the mean inflow moved by more than 5 %
        keep = abs(lam_tot - ctx.wake_lam_total) <= 0.05 * abs(ctx.wake_lam_total)
        ctx = model.context(OperatingPoint(V, float(zv[3]), lam_i), lam_total=lam_tot,
                            wake_influence=ctx.infl if keep else None,
                            wake_lam_total=ctx.wake_lam_total if keep else None)

    x, L, X, ws = march(x, ws, z, 3, k)
    k += 3 * N
    revs += 3
    J = None
    history = []
    r = _residual(model, L, V, z[3])[0]
    defect = np.inf
    while revs < max_revs:
        rn = float(np.linalg.norm(r))
        defect = float(np.max(np.abs((X[-1] - X[0]) * dscale)))
        if rn < tol and defect < defect_tol:
            break
        history.append(rn)
        stalled = len(history) > 4 and history[-1] > 0.5 * history[-4] and rn > 10 * tol
        if rn > 0.1 * tol:
            if J is None or stalled:
                # responses over one revolution from the same state: transients cancel
                J = np.zeros((4, 4))
                _, Lb, _, _ = march(x, ws, z, 1, k)
                rb = _residual(model, Lb, V, z[3])[0]
                for j in range(4):
                    dz = np.zeros(4)
                    dz[j] = 1e-4
                    _, Lp, _, _ = march(x, ws, z + dz, 1, k)
                    J[:, j] = (_residual(model, Lp, V, z[3] + dz[3])[0] - rb) / 1e-4
                revs += 5
                history.clear()
            try:
                dzs = np.linalg.solve(J, -r)
            except np.linalg.LinAlgError as exc:
                raise TrimError(f"trim at {speed_kt:g} kt failed: singular Jacobian") from exc
            lim = math.radians(1.0)
            if np.max(np.abs(dzs)) > lim:
                dzs *= lim / np.max(np.abs(dzs))
            z = z + dzs
            refresh_context(z, L)
        x, L, X, ws = march(x, ws, z, 1, k)
        k += N
        revs += 1
        r = _residual(model, L, V, z[3])[0]
        if not np.all(np.isfinite(x)):
            raise TrimError(f"trim at {speed_kt:g} kt failed: the state became non-finite")
    else:
        raise TrimError(f"trim at {speed_kt:g} kt did not converge in {max_revs} revolutions: "
                        f"relative residual {float(np.linalg.norm(r)):.3g} (tolerance {tol:g}), "
                        f"periodicity defect {defect:.3g} (tolerance {defect_tol:g})")
    psi = 2 * math.pi * np.arange(N + 1) / N
    lam_mean = float(L[:-1, vkernel.L_LAM].mean())
    orbit = StationOrbit(X[0].copy(), model.wake_state(ws.G, ctx), L, X, psi, defect)
    return StationTrim(speed_kt, float(z[0]), float(z[1]), float(z[2]), float(z[3]),
                       float(ctx.op[2]), lam_mean, float(np.linalg.norm(r)), defect, revs,
                       orbit, ctx)
