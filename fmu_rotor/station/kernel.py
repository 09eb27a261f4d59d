"""Station-based rotor kernel: the assembling step of the ``vibration`` model family (numba).

One blade evaluation combines

* the structure: the rigid hinge chain of the ``paper`` kernel (exact kinematics, Kane's
  equations, :func:`fmu_rotor.kernel.rigid_blade_dynamics`);
* the airloads at fixed span stations (:func:`fmu_rotor.airloads.sections.station_loads`:
  quasi-steady or indicial, incompressible or Prandtl-Glauert), integrated with Gauss-Legendre
  weights on the pieces [e_air, R1], [R1, R2] (the flap), [R2, R];
* the inflow at those stations (:mod:`fmu_rotor.inflow.field`): uniform, Pitt-Peters or
  Peters-He states driven by the blades' own airloads (instantaneous, or averaged over the last
  blade passage), plus the prescribed tip-vortex wake table.

With every option off it is the ``paper`` model evaluated with station quadrature instead of
the paper kernel's exact piecewise-polynomial integration (``tests/test_station_kernel.py`` compares
them).  No state is kept between calls: the continuous state is

``x = [4 s blade states | 2 lag states x n_st stations x 4 blades | inflow states]``

with s states per blade (``StationModel.nb``): 6 for the rigid blade (beta, zeta, theta and
their rates), 6 + 2 n for the elastic blade with n modes (the modal coordinates and rates after)

and the prescribed wake's discrete state (tip-vortex strengths of the last revolution ``G``,
with the blade-passage forcing also the finite-state forcing samples, and the inflow table
``wtab`` computed from them) is passed in and updated by :func:`rk4_run_v`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..airloads.quasi_steady import aero_line_flow
from ..airloads.sections import station_loads
from ..inflow.field import (
    add_forcing,
    dynamic_inflow_at_stations,
    harmonics,
    project_out,
    remove_harmonics,
    table_position,
)
from ..inflow.wake import wake_inflow_table
from ..kernel import add_blade_loads, blade_row, gather_packed, geometry
from ..layout import LOAD_NAMES, N_LOADS, OM_, R_, RHO_
from ..structure.elastic import elastic_blade_dynamics, station_kinematics
from ..structure.rigid import blade_rates, rigid_blade_dynamics
from ..vec import add, axpy, cross, dot, scale

# configuration vector
CF_UNSTEADY = 0  #: 1: indicial circulatory lag states and pitch-rate apparent mass
CF_COMPRESS = 1  #: 1: Prandtl-Glauert lift slope and time scale
CF_DYNAMIC = 2  #: 1: inflow from the Pitt-Peters / Peters-He states (else uniform op[2])
CF_WAKE = 3  #: 1: add the prescribed-wake table
CF_ASOUND = 4  #: speed of sound, m/s
#: 1: the finite-state inflow is forced by the blade loads averaged over the last blade passage
#: (a quarter revolution, from the samples in the wake state ``G``)
CF_PASSAGE = 5
#: inner radius (m) of the span over which the bound circulation is averaged for the tip-vortex
#: strength (0: half the radius, the first version's choice)
CF_GAMMA_R = 6
#: wake-table updates per revolution (1, 2 or 4; 4: at every blade passage)
CF_WAKE_UPDATES = 7
N_CF = 8

# loads: the paper kernel's, then these
L_GAM = N_LOADS  #: 4 channels: tip-vortex strength of each blade, Gamma / (Omega R^2)
L_LAM = N_LOADS + 4  #: disc-mean induced inflow ratio seen by the stations (area weighted)
N_LOADS_V = N_LOADS + 5
LOAD_NAMES_V = LOAD_NAMES + ("Gamma_1", "Gamma_2", "Gamma_3", "Gamma_4", "lambda_mean")

N_BLADE_STATE = 6
MMAX = 12  #: highest inflow harmonic the kernel supports


def n_state(n_st: int, n_inflow: int, n_modes: int = 0) -> int:
    """Length of the continuous state for ``n_st`` stations, ``n_inflow`` inflow states and
    ``n_modes`` elastic modes per blade."""
    return 4 * (N_BLADE_STATE + 2 * n_modes) + 8 * n_st + n_inflow


@njit(cache=True, fastmath=True)
def blade_eval_v(cps, sps, c4, s4, x, j0, xdot, j1, lam, fdisc, u, op, K, cfg, rs, ws, fl, E, S,
                 scr, disp, vel, a_dd):
    """State derivative and hub loads of one blade (rigid, or elastic with ``S.shape[2]`` modes).

    Blade state ``x[j0:j0+nb]``, ``nb = 6 + 2n``: beta, zeta, theta and their rates, then the
    modal coordinates a_1..a_n and their rates; its derivative goes to ``xdot`` at the same
    place, the lag-state rates (states at ``x[j1:j1+2 n_st]``) likewise.  ``lam`` (n_st,) is the
    induced inflow at the stations; ``fdisc`` (n_st,) receives the section force normal to the
    disc (up) / (rho Omega^2 R^3).  ``E``, ``S``: the elastic blade's invariants and station
    shape table (:func:`fmu_rotor.structure.modal.elastic_constants`; empty for the rigid
    blade).  ``scr`` (8, n_st), ``disp``, ``vel`` (n_st, 3) and ``a_dd`` (n) are scratch space.

    Returns the force and moment on the hub (shaft frame, 6), the vertical aerodynamic force,
    eta, Theta and the tip-vortex strength / (Omega R^2): the bound circulation averaged over
    the outer half of the span.  (Beddoes takes the peak bound circulation; with the peak, one
    station under a close blade-vortex passage (0.2 chord at 60 kt) sets the next revolution's
    vortex strength, its upwash raises that station's circulation further and the loop runs
    away: measured, the strength grew nine-fold in eight revolutions at 60 kt.  The outer-half
    mean is 0.8-0.9 of the peak for the smooth loadings of trimmed flight.)
    """
    om = K[OM_]
    R = K[R_]
    nm = S.shape[2]
    beta, zeta, theta = x[j0], x[j0 + 1], x[j0 + 2]
    bd, zd, thd = x[j0 + 3], x[j0 + 4], x[j0 + 5]
    geo = geometry(cps, sps, c4, s4, beta, zeta, theta, u, K)
    g1, g2, g3, ex, ez, PF, PL, PP, Th, vth_d, vth_dd, eta, eta_d, eta_dd = geo
    Thd, w_rel, w_tot = blade_rates(g1, g2, g3, bd, zd, thd, vth_d, K)
    om_span = dot(w_tot, g3)
    om_rel = dot(w_rel, g3)
    nst = rs.shape[0]
    elastic = nm > 0
    if elastic:
        a = x[j0 + 6:j0 + 6 + nm]
        ad = x[j0 + 6 + nm:j0 + 6 + 2 * nm]
        station_kinematics(ex, g3, ez, w_tot, a, ad, S, K, E, disp, vel, scr[0], scr[1])
    p0, r0_PF, r0_PL, r0_PP, wx0, wz0, wx1, wz1 = aero_line_flow(
        sps, cps, g1, g2, g3, ex, ez, PF, PL, PP, bd, zd, Thd, w_tot, op[0], op[1], 0.0, K)
    unsteady = cfg[CF_UNSTEADY] != 0.0
    compressible = cfg[CF_COMPRESS] != 0.0
    a_sound = cfg[CF_ASOUND]
    fscale = 1.0 / (K[RHO_] * om * om * R * R * R)
    sfx = 0.0
    sfz = 0.0
    srfx = 0.0
    srfz = 0.0
    smy = 0.0
    gsum = 0.0
    gw = 0.0
    r_gam = cfg[CF_GAMMA_R] if cfg[CF_GAMMA_R] > 0.0 else 0.5 * R
    for i in range(nst):
        r = rs[i]
        vi = lam[i] * om * R  # induced velocity, down
        wx = wx0 + r * wx1 - ex[2] * vi
        wz = wz0 + r * wz1 - ez[2] * vi
        dtw = 0.0
        dtwd = 0.0
        if elastic:
            wx -= vel[i, 0]
            wz -= vel[i, 2]
            dtw = scr[0, i]
            dtwd = scr[1, i]
        fx, fz, my, gam, dy1, dy2 = station_loads(r, wx, wz, om_span + dtwd, om_rel + dtwd, eta,
                                                  eta_d, eta_dd, fl[i] != 0.0, x[j1 + 2 * i],
                                                  x[j1 + 2 * i + 1], unsteady, compressible,
                                                  a_sound, K, dtw)
        xdot[j1 + 2 * i] = dy1
        xdot[j1 + 2 * i + 1] = dy2
        scr[2, i] = fx
        scr[3, i] = fz
        scr[4, i] = my
        wgt = ws[i]
        sfx += wgt * fx
        sfz += wgt * fz
        srfx += wgt * r * fx
        srfz += wgt * r * fz
        smy += wgt * my
        fdisc[i] = (fx * ex[2] + fz * ez[2]) * fscale
        if r > r_gam:
            gsum += wgt * gam
            gw += wgt
    F0 = axpy(sfx, ex, scale(sfz, ez))
    xdot[j0] = bd
    xdot[j0 + 1] = zd
    xdot[j0 + 2] = thd
    if elastic:
        a1, a2, a3, Fh, Mh = elastic_blade_dynamics(g1, g2, g3, ex, ez, PF, PL, PP, beta, zeta,
                                                    theta, bd, zd, thd, Thd, w_rel, w_tot, a, ad,
                                                    rs, ws, scr[2], scr[3], scr[4], K, E, S,
                                                    a_dd)
        for k in range(nm):
            xdot[j0 + 6 + k] = ad[k]
            xdot[j0 + 6 + nm + k] = a_dd[k]
    else:
        F1 = axpy(srfx, ex, scale(srfz, ez))
        Mt = scale(smy, g3)
        Qa1 = dot(cross(g1, r0_PF), F0) + dot(cross(g1, g3), F1) + dot(g1, Mt)
        Qa2 = dot(cross(g2, r0_PL), F0) + dot(cross(g2, g3), F1) + dot(g2, Mt)
        Qa3 = dot(cross(g3, r0_PP), F0) + dot(g3, Mt)
        Ma = add(add(cross(p0, F0), cross(g3, F1)), Mt)
        a1, a2, a3, Fh, Mh = rigid_blade_dynamics(g1, g2, g3, ex, PF, PL, PP, beta, zeta, theta,
                                                  bd, zd, thd, Thd, w_rel, w_tot, Qa1, Qa2, Qa3,
                                                  F0, Ma, K)
    xdot[j0 + 3] = a1
    xdot[j0 + 4] = a2
    xdot[j0 + 5] = a3 - vth_dd
    return (Fh[0] * sps + Fh[1] * cps, -Fh[0] * cps + Fh[1] * sps, Fh[2],
            Mh[0] * sps + Mh[1] * cps, -Mh[0] * cps + Mh[1] * sps, Mh[2],
            F0[2], eta, Th, gsum / (gw * om * R * R))


@njit(cache=True, fastmath=True)
def rotor_eval_v(t, x, u, op, K, cfg, rs, ws, fl, E, S, ph_D, ph_Minv, ph_m, ph_sin, ph_c, ph_phi,
                 wtab, xdot, loads, G, col, wcol):
    """Derivative of the full state and the loads (``N_LOADS_V``) at time ``t``.

    ``E``, ``S``: elastic-blade invariants and station shapes (empty: rigid blades), ``ph_*``:
    Peters-He arrays (:class:`fmu_rotor.inflow.peters_he.PetersHeArrays`; empty for uniform
    inflow), ``wtab`` (4, n_st, Na): prescribed-wake inflow table indexed by blade 0's azimuth
    (used when ``cfg[CF_WAKE]``).  ``u``: common 1-D inputs or per-blade rows, as in
    :func:`fmu_rotor.kernel.rotor_eval`.

    With ``cfg[CF_PASSAGE]`` (``G`` of shape (4 + n_inflow, Na)) the instantaneous
    finite-state forcing is stored in ``G[4 + j, col]`` when ``col >= 0``, and
    the inflow states are driven by the mean of the ``Na / 4`` samples up to column ``wcol``
    (one blade passage): the rotor-average disc loading of the actuator-disc theory, without
    the blade-passage harmonics (the fixed-frame multiples of 4/rev) that the vortex wake and
    the section theory hold.  Otherwise ``G``, ``col`` and ``wcol`` are not used.
    """
    om = K[OM_]
    R = K[R_]
    nst = rs.shape[0]
    nph = ph_m.shape[0]
    nb = N_BLADE_STATE + 2 * S.shape[2]
    dynamic = cfg[CF_DYNAMIC] != 0.0 and nph > 0
    wake = cfg[CF_WAKE] != 0.0
    jy = 4 * nb
    ja = jy + 8 * nst
    for i in range(loads.shape[0]):
        loads[i] = 0.0
    lam = np.empty(nst)
    fdisc = np.empty(nst)
    scr = np.empty((8, nst))
    disp = np.empty((nst, 3))
    vel = np.empty((nst, 3))
    a_dd = np.empty(S.shape[2])
    cm = np.empty(MMAX + 1)
    sm = np.empty(MMAX + 1)
    tau = np.zeros(nph)
    wsb = np.empty(nst)
    for i in range(nst):
        wsb[i] = ws[i] / R
    mmax = 0
    for j in range(nph):
        if ph_m[j] > mmax:
            mmax = ph_m[j]
    psi0 = om * t
    c, s = math.cos(psi0), math.sin(psi0)
    c4, s4 = math.cos(4.0 * psi0), math.sin(4.0 * psi0)
    kw = 0
    fw = 0.0
    na = wtab.shape[2]
    if wake:
        kw, fw = table_position(psi0, na)
    kw1 = kw + 1 if kw + 1 < na else 0
    aw = 0.0
    for i in range(nst):
        aw += ws[i] * rs[i]
    lam_mean = 0.0
    for b in range(4):
        if dynamic:
            harmonics(c, s, mmax, cm, sm)
            dynamic_inflow_at_stations(x[ja:ja + nph], ph_m, ph_sin, ph_phi, cm, sm, lam)
        else:
            for i in range(nst):
                lam[i] = op[2]
        if wake:
            for i in range(nst):
                lam[i] += (1.0 - fw) * wtab[b, i, kw] + fw * wtab[b, i, kw1]
        for i in range(nst):
            lam_mean += ws[i] * rs[i] * lam[i]
        out = blade_eval_v(c, s, c4, s4, x, nb * b, xdot, jy + 2 * nst * b, lam, fdisc,
                           blade_row(u, b), op, K, cfg, rs, ws, fl, E, S, scr, disp, vel, a_dd)
        if dynamic:
            add_forcing(fdisc, wsb, ph_m, ph_sin, ph_phi, ph_c, cm, sm, tau)
        c, s = -s, c  # next blade, a quarter turn ahead
        add_blade_loads(loads, b, out[0], out[1], out[2], out[3], out[4], out[5], out[6], out[7],
                        out[8])
        loads[L_GAM + b] = out[9]
    loads[L_LAM] = lam_mean / (4.0 * aw)
    if dynamic and cfg[CF_PASSAGE] != 0.0:
        # blade-passage average of the forcing (samples every 2 pi / Na of rotation)
        nq = na // 4
        for j in range(nph):
            if col >= 0:
                G[4 + j, col] = tau[j]
            acc = 0.0
            for q in range(nq):
                acc += G[4 + j, (wcol - q) % na]
            tau[j] = acc / nq
    # inflow states: d a / dt = Omega (-D a + Minv tau); static when the inflow is uniform
    for j in range(nph):
        if dynamic:
            acc = ph_Minv[j] * tau[j]
            for k in range(nph):
                acc -= ph_D[j, k] * x[ja + k]
            xdot[ja + j] = om * acc
        else:
            xdot[ja + j] = 0.0
    if not cfg[CF_UNSTEADY] != 0.0:
        for i in range(jy, ja):
            xdot[i] = 0.0


@njit(cache=True)
def update_wake_table(infl, G, wtab, proj, basis):
    """Inflow table for the next revolution from the tip-vortex strengths ``G[:4]`` (4, Na).

    ``basis`` (n_st Na, nb), ``proj`` of :func:`fmu_rotor.inflow.field.smooth_basis` (the
    ``shapes`` split): the wake's inflow minus its weighted least-squares fit by the smooth
    model's functions.  ``basis`` (Na, 2N + 1), ``proj`` of
    :func:`fmu_rotor.inflow.field.harmonic_basis` (the ``harmonics`` split): the wake's inflow
    without its blade-frame harmonics 0..N at every station, which the smooth model supplies
    instead (the finite-state model forced by the blade-passage average has no others on the
    periodic orbit, :func:`rotor_eval_v`).
    """
    wake_inflow_table(infl, G, wtab)
    if basis.shape[0] == wtab.shape[2]:
        remove_harmonics(wtab, proj, basis)
    else:
        project_out(wtab, proj, basis)


@njit(cache=True, fastmath=True)
def rk4_run_v(t0, x, u, op, K, cfg, rs, ws, fl, E, S, ph_D, ph_Minv, ph_m, ph_sin, ph_c, ph_phi,
              infl, G, wtab, proj, basis, k0, steps_per_rev, dt, nsteps, loads_hist, x_hist):
    """Advance ``x`` in place by ``nsteps`` RK4 steps of ``dt`` from grid index ``k0`` (time t0).

    Like :func:`fmu_rotor.kernel.rk4_run` (rows of ``loads_hist``/``x_hist`` at t0 + k dt), and
    with the wake on (``cfg[CF_WAKE]``) or the blade-passage forcing (``cfg[CF_PASSAGE]``): at
    every wake azimuth (every ``steps_per_rev / Na`` grid steps) the blades' tip-vortex
    strengths (and the finite-state forcing) are stored in ``G``; with the wake on, every
    ``steps_per_rev / cfg[CF_WAKE_UPDATES]`` grid steps (at every blade passage by default)
    the table ``wtab`` is recomputed from ``G`` (the strengths of the last revolution, the
    newest at every azimuth) before the step.
    """
    n = x.shape[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    xt = np.empty(n)
    scratch = np.empty(loads_hist.shape[1])
    wake = cfg[CF_WAKE] != 0.0
    sample = wake or cfg[CF_PASSAGE] != 0.0
    na = G.shape[1]
    ratio = steps_per_rev // na if na > 0 else 1
    updates = int(cfg[CF_WAKE_UPDATES])
    period = steps_per_rev // updates if updates > 0 else steps_per_rev
    for st in range(nsteps):
        t = t0 + st * dt
        kg = k0 + st
        if wake and kg % period == 0 and kg > 0:
            update_wake_table(infl, G, wtab, proj, basis)
        x_hist[st, :] = x
        col = (kg // ratio) % na if sample and kg % ratio == 0 else -1
        wcol = (kg // ratio) % na
        rotor_eval_v(t, x, u, op, K, cfg, rs, ws, fl, E, S, ph_D, ph_Minv, ph_m, ph_sin, ph_c,
                     ph_phi, wtab, k1, loads_hist[st], G, col, wcol)
        if col >= 0:
            for b in range(4):
                G[b, col] = loads_hist[st, L_GAM + b]
        for i in range(n):
            xt[i] = x[i] + 0.5 * dt * k1[i]
        rotor_eval_v(t + 0.5 * dt, xt, u, op, K, cfg, rs, ws, fl, E, S, ph_D, ph_Minv, ph_m, ph_sin,
                     ph_c, ph_phi, wtab, k2, scratch, G, -1, wcol)
        for i in range(n):
            xt[i] = x[i] + 0.5 * dt * k2[i]
        rotor_eval_v(t + 0.5 * dt, xt, u, op, K, cfg, rs, ws, fl, E, S, ph_D, ph_Minv, ph_m, ph_sin,
                     ph_c, ph_phi, wtab, k3, scratch, G, -1, wcol)
        for i in range(n):
            xt[i] = x[i] + dt * k3[i]
        rotor_eval_v(t + dt, xt, u, op, K, cfg, rs, ws, fl, E, S, ph_D, ph_Minv, ph_m, ph_sin, ph_c,
                     ph_phi, wtab, k4, scratch, G, -1, wcol)
        for i in range(n):
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    x_hist[nsteps, :] = x
    rotor_eval_v(t0 + nsteps * dt, x, u, op, K, cfg, rs, ws, fl, E, S, ph_D, ph_Minv, ph_m, ph_sin,
                 ph_c, ph_phi, wtab, k1, loads_hist[nsteps], G, -1,
                 ((k0 + nsteps) // ratio) % na)



@njit(cache=True)
def _write_window(loads_hist, nsteps, k0, win, channels):
    N = win.shape[0]
    first = 1 if nsteps <= N else nsteps + 1 - N
    for s in range(first, nsteps + 1):
        row = (k0 + s) % N
        for c in range(channels.shape[0]):
            win[row, c] = loads_hist[s, channels[c]]


@njit(cache=True)
def advance_and_gather_v(t0, x, u, op, K, cfg, rs, ws, fl, E, S, ph_D, ph_Minv, ph_m, ph_sin, ph_c,
                         ph_phi, infl, G, wtab, proj, basis, k0, steps_per_rev, dt, nsteps,
                         loads_hist, x_hist, win, channels, y, c4, s4, w, idx, gather):
    """:func:`rk4_run_v` plus the one-revolution load window (as
    :func:`fmu_rotor.kernel.rk4_run_window`) and, with ``gather``, the packed outputs of
    :func:`fmu_rotor.kernel.gather_packed` at grid index ``k0 + nsteps``."""
    if nsteps > 0:
        rk4_run_v(t0, x, u, op, K, cfg, rs, ws, fl, E, S, ph_D, ph_Minv, ph_m, ph_sin, ph_c, ph_phi,
                  infl, G, wtab, proj, basis, k0, steps_per_rev, dt, nsteps, loads_hist, x_hist)
        _write_window(loads_hist, nsteps, k0, win, channels)
    else:
        rotor_eval_v(t0, x, u, op, K, cfg, rs, ws, fl, E, S, ph_D, ph_Minv, ph_m, ph_sin, ph_c,
                     ph_phi, wtab, x_hist[0], loads_hist[0], G, -1,
                     (k0 // (steps_per_rev // G.shape[1])) % G.shape[1])
    if gather:
        last = loads_hist[nsteps] if nsteps > 0 else loads_hist[0]
        gather_packed(y, last, x, win, c4, s4, w, k0 + nsteps, idx)
