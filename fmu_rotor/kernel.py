"""Numba kernels of the four-blade rotor: blade dynamics, aerodynamics, hub loads, RK4.

Stateless: ``rotor_eval(t, x, u, op, K, xdot, loads)`` evaluates the state derivative and the
hub loads of the full rotor; ``rk4_run`` steps it with a fixed step.  No pythonfmu or fmpy
here, and no state is kept between calls.

Conventions (all SI, angles in rad)
-----------------------------------
* Shaft frame S: x aft (towards the tail), y starboard, z up; the rotor turns counter-clockwise
  seen from above, blade azimuth psi = 0 over the tail, psi = 90 deg advancing on starboard.
* Hub frame H of a blade (rotating): x_H = (sin psi, -cos psi, 0) aft along the chord, y_H =
  (cos psi, sin psi, 0) radially out, z_H up.
* Kinematic chain, hub to tip: flap hinge at e_beta (rotation beta about x_H, tip up positive),
  lag hinge at e_zeta (rotation zeta about the flapped z axis, lead positive), pitch bearing at
  e_theta (rotation Theta = theta + vartheta about the span axis, nose up positive).  theta is the
  elastic pitch (spring K_theta) and vartheta = theta_0 + theta_1c cos psi + theta_1s sin psi the
  swashplate input.
* Blade body frame P: x aft along the chord, y along the span, z normal to the chord.
* State of blade i (i = 0..3, azimuth psi + i pi/2): x[6i:6i+6] = beta, zeta, theta and their
  rates.  Operating point op = (V [m/s], alpha_shaft [rad, forward tilt positive], lambda_i
  [induced inflow ratio]).
* Inputs (``N_INPUT``: theta_0, theta_1c, theta_1s, eta_4c, eta_4s, eta_3c, eta_3s, eta_5c,
  eta_5s), blade i's flap eta_i = sum_n eta_nc cos n psi_i + eta_ns sin n psi_i (n = 3, 4, 5), in
  one of two forms that select the compiled code by their type:

  - ``u`` 1-D, the same for all blades: only its first five entries are read (4/rev flap; the
    paper's interface, and the arithmetic of the kernel before the 3/5-rev inputs, bit for bit);
  - ``u`` 2-D (4, ``N_INPUT``), one row per blade (:func:`per_blade_inputs`): all three flap
    harmonics, and a blade's own pitch offset (dissimilar blades) in its theta_0.

  A branch inside one function is not enough for bit identity: with fastmath, LLVM reassociates
  the flap terms with the expressions that use them, and merging the two paths changed the
  rounding of the untaken one (measured: the hub loads differed in their last bits, up to 1e-10
  N).  The type of ``u`` selects the code at compile time instead (:func:`geometry`,
  :func:`blade_row`).

The equations of motion are Kane's equations of the rigid blade with the exact kinematics above,
identical to Lagrange's equations from the kinetic and potential energies (``derivation.py``
checks this symbolically).  The aerodynamics is quasi-steady blade-element theory with
small-angle section aerodynamics, so every span integrand is a polynomial in r of degree <= 5 on
each piece of the span; three-point Gauss-Legendre per piece integrates it exactly.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.extending import overload

from .params import PARAM_INDEX, RotorParams
from .theodorsen import flap_constants

N_STATE = 24
N_INPUT = 9
#: Entries of ``u`` the 1-D (common, 4/rev-only) form reads: theta_0 .. eta_4s.
N_INPUT_4REV = 5
N_OP = 3

# ------------------------------------------------------------------ packed constants layout
_P = PARAM_INDEX
R_ = _P["R_m"]
R1_ = _P["R1_m"]
R2_ = _P["R2_m"]
EB_ = _P["e_beta_m"]
EZ_ = _P["e_zeta_m"]
ET_ = _P["e_theta_m"]
EA_ = _P["e_air_m"]
YC_ = _P["y_c_m"]
XC_ = _P["x_c_m"]
XA_ = _P["x_aero_m"]
CH_ = _P["chord_m"]
MB_ = _P["m_blade_kg"]
KB_ = _P["K_beta_Nm_rad"]
CB_ = _P["C_beta_Nms_rad"]
KZ_ = _P["K_zeta_Nm_rad"]
CZ_ = _P["C_zeta_Nms_rad"]
KT_ = _P["K_theta_Nm_rad"]
CT_ = _P["C_theta_Nms_rad"]
IB_ = _P["I_b_kgm2"]
IT_ = _P["I_theta_kgm2"]
OM_ = _P["omega_rad_s"]
RHO_ = _P["rho_kg_m3"]
A_ = _P["lift_slope_rad"]
CD0_ = _P["Cd0"]
CD2_ = _P["Cd2"]
CM0_ = _P["Cm0"]
BP_ = _P["precone_rad"]
TW_ = _P["twist_rad"]
_NP = len(_P)
FL_CL_ = _NP + 0  # circulatory steady flap lift per rad, (a / 2 pi) 2 T10
FL_T11_ = _NP + 1  # circulatory flap-rate lift, (a / 2 pi) T11
FL_T4_ = _NP + 2  # non-circulatory flap-rate lift, T4
FL_T1_ = _NP + 3  # non-circulatory flap-acceleration lift, T1
FL_CM_ = _NP + 4  # quarter-chord moment per rad, -(T4 + T10) / 2
N_K = _NP + 5

# loads layout
L_FZ = 0  # total vertical aerodynamic force (paper eq. 10 summed), N
L_FX = 1  # hub force, shaft x (aft), from blade root loads, N
L_FY = 2  # hub force, shaft y (starboard), N
L_FZHUB = 3  # hub force, shaft z (up), from root loads (aero + inertial), N
L_MX = 4  # hub moment about shaft x (positive: starboard side up), N m
L_MY = 5  # hub moment about shaft y (positive: nose up), N m
L_MZ = 6  # hub moment about shaft z (rotor torque reaction), N m
L_FZB = 7  # 7..10: vertical aerodynamic force of each blade, N
L_ETA = 11  # 11..14: flap deflection of each blade, rad
L_THETA = 15  # 15..18: total pitch Theta of each blade, rad
N_LOADS = 19

LOAD_NAMES = ("Fz", "Fx", "Fy", "Fz_hub", "Mx", "My", "Mz",
              "Fz_1", "Fz_2", "Fz_3", "Fz_4", "eta_1", "eta_2", "eta_3", "eta_4",
              "Theta_1", "Theta_2", "Theta_3", "Theta_4")

# Gauss-Legendre rules on [-1, 1]: two points (exact to degree 3: the untwisted blade) and three
# points (exact to degree 5: first-order twist adds two degrees).
_GL2_X = np.array([-1.0 / math.sqrt(3.0), 1.0 / math.sqrt(3.0), 0.0])
_GL2_W = np.array([1.0, 1.0, 0.0])
_GL3_X = np.array([-math.sqrt(0.6), 0.0, math.sqrt(0.6)])
_GL3_W = np.array([5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0])


def kernel_constants(params: RotorParams) -> np.ndarray:
    """Pack ``params`` and the derived flap constants into the array the kernels read."""
    fc = flap_constants(params.flap_chord_m / params.chord_m)
    k = params.lift_slope_rad / (2.0 * math.pi)
    extra = [k * fc.dCl_ddelta, k * fc.T11, fc.T4, fc.T1, fc.dCm_c4_ddelta]
    return np.concatenate([params.as_array(), np.array(extra)])


# ------------------------------------------------------------------ small vector helpers
@njit(cache=True, fastmath=True, inline="always")
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, fastmath=True, inline="always")
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, fastmath=True, inline="always")
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(cache=True, fastmath=True, inline="always")
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(cache=True, fastmath=True, inline="always")
def _scale(s, a):
    return (s * a[0], s * a[1], s * a[2])


@njit(cache=True, fastmath=True, inline="always")
def _axpy(s, a, b):
    """s * a + b."""
    return (s * a[0] + b[0], s * a[1] + b[1], s * a[2] + b[2])


@njit(cache=True, fastmath=True, inline="always")
def _imul(Ib, dI, e, v):
    """Inertia dyadic of the blade times v: Ib v + (I_theta - Ib) e (e . v), e = span axis."""
    return _axpy(dI * _dot(e, v), e, _scale(Ib, v))


@njit(cache=True, fastmath=True, inline="always")
def _section_flow(r, wx, wz, K):
    """Dynamic pressure per unit span and velocity over the chord q = rho c / 2, sign(wx),
    |wx|, local twist tau at r and the twisted normal velocity wz + tau wx (first order)."""
    tau = K[TW_] * (r / K[R_] - 0.75)
    return (0.5 * K[RHO_] * K[CH_], 1.0 if wx >= 0.0 else -1.0, abs(wx), tau, wz + tau * wx)


@njit(cache=True, fastmath=True, inline="always")
def _section_loads(r, wx, wz, K):
    """Quasi-steady section loads per unit span in the blade frame P, flap neutral.

    ``wx``/``wz``: air velocity relative to the section, chordwise (aft) and normal (up).
    Returns (Fx, Fz, My): chordwise force (aft), normal force (up), pitching moment about
    the span axis through the aerodynamic centre (nose up), per metre of span.
    Reverse flow (wx < 0) is handled by |wx| and sign(wx): normal force a |wx| wz, drag along the
    flow; the caller splits the span where wx changes sign, so each piece stays polynomial.
    """
    c = K[CH_]
    a = K[A_]
    q, sg, ax, tau, wzt = _section_flow(r, wx, wz, K)
    fz = q * (a + K[CD0_]) * ax * wzt
    fx = q * (K[CD0_] * ax * wx + (K[CD2_] - a) * sg * wzt * wzt) - tau * fz
    my = q * c * K[CM0_] * ax * wx
    return fx, fz, my


@njit(cache=True, fastmath=True, inline="always")
def _flap_increment(r, wx, wz, eta, eta_d, eta_dd, K):
    """What the flap adds to :func:`_section_loads` on the flap span (Theodorsen)."""
    c = K[CH_]
    q, sg, ax, tau, wzt = _section_flow(r, wx, wz, K)
    b = 0.5 * c
    # circulatory part: normal to the flow (tilted by the inflow angle)
    fz = q * (K[FL_CL_] * eta * ax * wx + K[FL_T11_] * b * eta_d * ax)
    fx = -q * (K[FL_CL_] * eta * ax * wzt + K[FL_T11_] * b * eta_d * sg * wzt)
    # non-circulatory part: normal to the chord
    fz += q * (-K[FL_T4_] * b * eta_d * ax - K[FL_T1_] * b * b * eta_dd)
    my = q * c * K[FL_CM_] * eta * ax * wx
    return fx - tau * fz, fz, my


@njit(cache=True, fastmath=True)
def _geometry(cps, sps, c4, s4, beta, zeta, theta, u, K):
    """Frames and hinge points of one blade in its hub frame H, and the prescribed inputs.

    ``cps``, ``sps``: cos and sin of the blade's azimuth psi; ``c4``, ``s4``: of 4 psi.

    Returns g1, g2, g3 (flap, lag and pitch axes; g3 is also the span axis), ex, ez (chord and
    normal axes), PF, PL, PP (flap hinge, lag hinge, pitch bearing), Theta, vartheta',
    vartheta'', eta, eta', eta''.
    """
    om = K[OM_]
    # swashplate pitch and its time derivatives (constant harmonic inputs)
    vth = u[0] + u[1] * cps + u[2] * sps
    vth_d = om * (-u[1] * sps + u[2] * cps)
    vth_dd = -om * om * (u[1] * cps + u[2] * sps)
    Th = theta + vth
    # flap deflection of this blade and its derivatives
    eta = u[3] * c4 + u[4] * s4
    eta_d = 4.0 * om * (-u[3] * s4 + u[4] * c4)
    eta_dd = -16.0 * om * om * eta

    cb, sb = math.cos(beta), math.sin(beta)
    cz, sz = math.cos(zeta), math.sin(zeta)
    cT, sT = math.cos(Th), math.sin(Th)
    g1 = (1.0, 0.0, 0.0)
    g2 = (0.0, -sb, cb)
    g3 = (-sz, cb * cz, sb * cz)
    abx = (cz, cb * sz, sb * sz)
    ex = (cT * abx[0] - sT * g2[0], cT * abx[1] - sT * g2[1], cT * abx[2] - sT * g2[2])
    ez = (sT * abx[0] + cT * g2[0], sT * abx[1] + cT * g2[1], sT * abx[2] + cT * g2[2])
    d1 = K[EZ_] - K[EB_]
    d2 = K[ET_] - K[EZ_]
    PF = (0.0, K[EB_], 0.0)
    PL = (0.0, K[EB_] + d1 * cb, d1 * sb)
    PP = _axpy(d2, g3, PL)
    return (g1, g2, g3, ex, ez, PF, PL, PP, Th, vth_d, vth_dd, eta, eta_d, eta_dd)


@njit(cache=True, fastmath=True)
def _geometry_h(cps, sps, c4, s4, beta, zeta, theta, u, K):
    """:func:`_geometry` of one blade with its own input row ``u`` (1, ``N_INPUT``): its pitch
    (its pitch offset included in theta_0) and the flap with its 3/rev, 4/rev and 5/rev
    harmonics, from 3 psi = 4 psi - psi and 5 psi = 4 psi + psi."""
    r = u[0]
    geo = _geometry(cps, sps, c4, s4, beta, zeta, theta, r, K)
    om = K[OM_]
    c3 = c4 * cps + s4 * sps
    s3 = s4 * cps - c4 * sps
    c5 = c4 * cps - s4 * sps
    s5 = s4 * cps + c4 * sps
    e4 = r[3] * c4 + r[4] * s4
    e3 = r[5] * c3 + r[6] * s3
    e5 = r[7] * c5 + r[8] * s5
    eta = e3 + e4 + e5
    eta_d = om * (3.0 * (-r[5] * s3 + r[6] * c3) + 4.0 * (-r[3] * s4 + r[4] * c4)
                  + 5.0 * (-r[7] * s5 + r[8] * c5))
    eta_dd = -om * om * (9.0 * e3 + 16.0 * e4 + 25.0 * e5)
    return (geo[0], geo[1], geo[2], geo[3], geo[4], geo[5], geo[6], geo[7], geo[8], geo[9],
            geo[10], eta, eta_d, eta_dd)


def geometry(cps, sps, c4, s4, beta, zeta, theta, u, K):
    """:func:`_geometry` (``u`` 1-D) or :func:`_geometry_h` (``u`` a blade's row (1, N_INPUT)),
    chosen at compile time by the type of ``u`` inside numba code."""
    if np.ndim(u) == 2:
        return _geometry_h(cps, sps, c4, s4, beta, zeta, theta, u, K)
    return _geometry(cps, sps, c4, s4, beta, zeta, theta, u, K)


@overload(geometry, jit_options={"fastmath": True})
def _geometry_dispatch(cps, sps, c4, s4, beta, zeta, theta, u, K):
    if isinstance(u, types.Array) and u.ndim == 2:
        def impl(cps, sps, c4, s4, beta, zeta, theta, u, K):
            return _geometry_h(cps, sps, c4, s4, beta, zeta, theta, u, K)
    else:
        def impl(cps, sps, c4, s4, beta, zeta, theta, u, K):
            return _geometry(cps, sps, c4, s4, beta, zeta, theta, u, K)
    return impl


def blade_row(u, i):
    """The inputs blade ``i`` sees: ``u`` itself (1-D, common) or its row ``u[i:i+1]`` (2-D)."""
    return u[i:i + 1] if np.ndim(u) == 2 else u


@overload(blade_row)
def _blade_row_dispatch(u, i):
    if isinstance(u, types.Array) and u.ndim == 2:
        return lambda u, i: u[i:i + 1]
    return lambda u, i: u


def per_blade_inputs(u, pitch_offsets=None) -> np.ndarray:
    """Kernel inputs for ``u`` (``N_INPUT`` entries) and the blades' pitch offsets (4, rad).

    Returns ``u`` as a 1-D array when its 3/rev and 5/rev flap entries and the offsets are all
    zero (the 4/rev-only code, bit-identical to the kernel before them), else the (4, N_INPUT)
    per-blade rows, blade i's offset added to its theta_0.
    """
    u = np.ascontiguousarray(u, dtype=np.float64)
    if u.shape != (N_INPUT,):
        raise ValueError(f"u: expected shape ({N_INPUT},), got {u.shape}")
    off = np.zeros(4) if pitch_offsets is None else np.asarray(pitch_offsets, dtype=np.float64)
    if off.shape != (4,):
        raise ValueError(f"pitch_offsets: expected 4 values, got shape {off.shape}")
    if not np.any(u[N_INPUT_4REV:]) and not np.any(off):
        return u
    rows = np.tile(u, (4, 1))
    rows[:, 0] += off
    return rows


@njit(cache=True, fastmath=True, inline="always")
def blade_rates(g1, g2, g3, bd, zd, thd, vth_d, K):
    """Total pitch rate Theta' = theta' + vartheta', and the blade's angular velocity relative
    to the hub frame and inertial (with Omega z), from the hinge axes of :func:`_geometry`."""
    Thd = thd + vth_d
    w_rel = _axpy(bd, g1, _axpy(zd, g2, _scale(Thd, g3)))
    return Thd, w_rel, _add(w_rel, (0.0, 0.0, K[OM_]))


@njit(cache=True, fastmath=True, inline="always")
def add_blade_loads(loads, i, fx, fy, fzh, mx, my, mz, fz, eta, Th):
    """Add blade ``i``'s hub force and moment (shaft frame) and its eq.-10 force to ``loads``
    and store its eq.-10 force, flap deflection and total pitch (the ``L_*`` layout)."""
    loads[L_FX] += fx
    loads[L_FY] += fy
    loads[L_FZHUB] += fzh
    loads[L_MX] += mx
    loads[L_MY] += my
    loads[L_MZ] += mz
    loads[L_FZ] += fz
    loads[L_FZB + i] = fz
    loads[L_ETA + i] = eta
    loads[L_THETA + i] = Th


@njit(cache=True, fastmath=True, inline="always")
def aero_line_flow(sps, cps, g1, g2, g3, ex, ez, PF, PL, PP, bd, zd, Thd, w_tot, V, alpha, v_down,
                   K):
    """Air velocity relative to the blade's line of aerodynamic centres, affine in the span r.

    The aerodynamic point at span r is p(r) = p0 + r g3 (p0: the line extrapolated to r = 0);
    with the freestream V at shaft tilt alpha and a uniform downward velocity ``v_down``, the
    chordwise and normal air velocities are wx0 + r wx1 and wz0 + r wz1.  Returns p0, its lever
    arms from the flap hinge, lag hinge and pitch bearing, and wx0, wz0, wx1, wz1.
    """
    Wz = (0.0, 0.0, K[OM_])
    vair = (V * math.cos(alpha) * sps, V * math.cos(alpha) * cps, -(V * math.sin(alpha) + v_down))
    p0 = _axpy(K[XA_], ex, _axpy(-K[ET_], g3, PP))
    r0_PF = _sub(p0, PF)
    r0_PL = _sub(p0, PL)
    r0_PP = _sub(p0, PP)
    # inertial velocity of the aero point: v(r) = v0 + r * vslope
    pd0 = _axpy(bd, _cross(g1, r0_PF), _axpy(zd, _cross(g2, r0_PL), _scale(Thd, _cross(g3, r0_PP))))
    v0 = _add(pd0, _cross(Wz, p0))
    vsl = _cross(w_tot, g3)
    w0 = _sub(vair, v0)
    return (p0, r0_PF, r0_PL, r0_PP, _dot(ex, w0), _dot(ez, w0), -_dot(ex, vsl),
            -_dot(ez, vsl))


@njit(cache=True, fastmath=True)
def _span_loads(sps, cps, g1, g2, g3, ex, ez, PF, PL, PP, bd, zd, Thd, w_tot, eta, eta_d, eta_dd,
                op, K, glx, glw, ngl, split):
    """Aerodynamic generalised forces and resultant loads of one blade.

    Integrates the flap-neutral section loads over [e_air, R] and the flap's increment over
    [R1, R2] with the ``ngl``-point rule ``glx``/``glw`` on [-1, 1]; with ``split`` each piece is
    cut where the chordwise velocity changes sign (reverse flow), so the integrand is a
    polynomial on each part.

    Returns
    -------
    Q_beta, Q_zeta, Q_theta, F (H frame), M about the hub centre (H frame)
    """
    V, alpha, lam = op[0], op[1], op[2]
    p0, r0_PF, r0_PL, r0_PP, wx0, wz0, wx1, wz1 = aero_line_flow(
        sps, cps, g1, g2, g3, ex, ez, PF, PL, PP, bd, zd, Thd, w_tot, V, alpha,
        lam * K[OM_] * K[R_], K)
    # Section loads are accumulated as span moments of the chordwise/normal force and the
    # pitching moment; the partial velocities J_j(r) = J_j0 + r J_j1 and the position
    # p(r) = p0 + r g3 are affine in r, so the generalised forces and the hub moment follow
    # exactly from these five integrals.
    sfx = 0.0
    sfz = 0.0
    srfx = 0.0
    srfz = 0.0
    smy = 0.0
    # The flap-neutral loads act on [e_air, R], the flap's increment on [R1, R2]; each piece is
    # split where wx changes sign, so that every integrand is a polynomial (exact quadrature).
    rstar = -wx0 / wx1 if (split and wx1 != 0.0) else -1.0
    for part in range(2):
        in_flap = part == 1
        ra = K[R1_] if in_flap else K[EA_]
        rb = K[R2_] if in_flap else K[R_]
        rs = rstar if ra < rstar < rb else ra
        npiece = 2 if rs > ra else 1
        for piece in range(npiece):
            if npiece == 1:
                lo, hi = ra, rb
            elif piece == 0:
                lo, hi = ra, rs
            else:
                lo, hi = rs, rb
            half = 0.5 * (hi - lo)
            mid = 0.5 * (hi + lo)
            for k in range(ngl):
                r = mid + half * glx[k]
                wgt = half * glw[k]
                if in_flap:
                    fx, fz, my = _flap_increment(r, wx0 + r * wx1, wz0 + r * wz1, eta, eta_d,
                                                 eta_dd, K)
                else:
                    fx, fz, my = _section_loads(r, wx0 + r * wx1, wz0 + r * wz1, K)
                sfx += wgt * fx
                sfz += wgt * fz
                srfx += wgt * r * fx
                srfz += wgt * r * fz
                smy += wgt * my
    F0 = _axpy(sfx, ex, _scale(sfz, ez))  # int F dr
    F1 = _axpy(srfx, ex, _scale(srfz, ez))  # int r F dr
    Mt = _scale(smy, g3)
    Qa1 = _dot(_cross(g1, r0_PF), F0) + _dot(_cross(g1, g3), F1) + _dot(g1, Mt)
    Qa2 = _dot(_cross(g2, r0_PL), F0) + _dot(_cross(g2, g3), F1) + _dot(g2, Mt)
    Qa3 = _dot(_cross(g3, r0_PP), F0) + _dot(g3, Mt)
    Fa = F0
    Ma = _add(_add(_cross(p0, F0), _cross(g3, F1)), Mt)
    return Qa1, Qa2, Qa3, Fa, Ma


@njit(cache=True)
def blade_span_loads(psi, beta, zeta, theta, bd, zd, thd, u, op, K, glx, glw, split):
    """Aerodynamic loads of one blade with a given span quadrature (for verification).

    Same as the loads inside :func:`blade_eval`, but integrated with the rule ``glx``/``glw``
    (nodes and weights on [-1, 1]) on every piece of the span.  Returns
    (Q_beta, Q_zeta, Q_theta, Fx_H, Fy_H, Fz_H, Mx_H, My_H, Mz_H).
    """
    cps, sps = math.cos(psi), math.sin(psi)
    geo = geometry(cps, sps, math.cos(4.0 * psi), math.sin(4.0 * psi), beta, zeta, theta, u, K)
    g1, g2, g3, ex, ez, PF, PL, PP, Th, vth_d, vth_dd, eta, eta_d, eta_dd = geo
    Thd, w_rel, w_tot = blade_rates(g1, g2, g3, bd, zd, thd, vth_d, K)
    q1, q2, q3, F, M = _span_loads(sps, cps, g1, g2, g3, ex, ez, PF, PL, PP, bd, zd, Thd, w_tot,
                                   eta, eta_d, eta_dd, op, K, glx, glw, glx.shape[0], split)
    return q1, q2, q3, F[0], F[1], F[2], M[0], M[1], M[2]


@njit(cache=True, fastmath=True)
def blade_eval(psi, beta, zeta, theta, bd, zd, thd, u, op, K):
    """Accelerations and hub loads of one blade.

    Parameters
    ----------
    psi : float
        Azimuth of this blade (rad).
    beta, zeta, theta, bd, zd, thd : float
        Flap, lag and elastic pitch angles of the blade and their rates.
    u : array
        1-D: theta_0, theta_1c, theta_1s, eta_4c, eta_4s (common inputs, 4/rev flap); or this
        blade's row (1, N_INPUT) of :func:`per_blade_inputs`.
    op : array (3,)
        V, alpha_shaft, lambda_i.
    K : array
        ``kernel_constants``.

    Returns
    -------
    tuple of 12 floats
        beta'', zeta'', theta''; force on the hub (S frame, 3); moment on the hub about the hub
        centre (S frame, 3); vertical aerodynamic force; eta; Theta.
    """
    return blade_eval_trig(math.cos(psi), math.sin(psi), math.cos(4.0 * psi),
                           math.sin(4.0 * psi), beta, zeta, theta, bd, zd, thd, u, op, K)


@njit(cache=True, fastmath=True, inline="always")
def rigid_blade_dynamics(g1, g2, g3, ex, PF, PL, PP, beta, zeta, theta, bd, zd, thd, Thd, w_rel,
                         w_tot, Qa1, Qa2, Qa3, Fa, Ma, K):
    """Kane's equations of the rigid blade on its hinge chain, and its root loads.

    Given the frames and hinge points of :func:`_geometry`, the hinge rates and the aerodynamic
    generalised forces ``Qa1..Qa3`` with the resultant aerodynamic force ``Fa`` and moment ``Ma``
    about the hub centre (H frame), returns the accelerations beta'', zeta'', Theta'' and the
    force and moment the blade applies to the hub (aerodynamic minus inertial, H frame).
    """
    om = K[OM_]
    Wz = (0.0, 0.0, om)
    m = K[MB_]
    pc = _axpy(K[XC_], ex, _axpy(K[YC_] - K[ET_], g3, PP))
    rc_PF = _sub(pc, PF)
    rc_PL = _sub(pc, PL)
    rc_PP = _sub(pc, PP)
    J1 = _cross(g1, rc_PF)
    J2 = _cross(g2, rc_PL)
    J3 = _cross(g3, rc_PP)
    pcd = _axpy(bd, J1, _axpy(zd, J2, _scale(Thd, J3)))
    # velocity-product part of the relative acceleration, sum p_jk qd_j qd_k
    s = _scale(bd * bd, _cross(g1, J1))
    s = _axpy(zd * zd, _cross(g2, J2), s)
    s = _axpy(Thd * Thd, _cross(g3, J3), s)
    s = _axpy(2.0 * bd * zd, _cross(g1, J2), s)
    s = _axpy(2.0 * bd * Thd, _cross(g1, J3), s)
    s = _axpy(2.0 * zd * Thd, _cross(g2, J3), s)
    a_bias = _add(s, _add(_scale(2.0, _cross(Wz, pcd)), _cross(Wz, _cross(Wz, pc))))
    wd_bias = _axpy(bd * zd, _cross(g1, g2), _cross(_axpy(bd, g1, _scale(zd, g2)), _scale(Thd, g3)))
    wd_bias = _add(wd_bias, _cross(Wz, w_rel))
    Ib, It = K[IB_], K[IT_]
    dI = It - Ib

    Iw = _imul(Ib, dI, g3, w_tot)
    gyro = _add(_imul(Ib, dI, g3, wd_bias), _cross(w_tot, Iw))
    Ig1 = _imul(Ib, dI, g3, g1)
    Ig2 = _imul(Ib, dI, g3, g2)
    Ig3 = _imul(Ib, dI, g3, g3)
    m00 = m * _dot(J1, J1) + _dot(g1, Ig1)
    m01 = m * _dot(J1, J2) + _dot(g1, Ig2)
    m02 = m * _dot(J1, J3) + _dot(g1, Ig3)
    m11 = m * _dot(J2, J2) + _dot(g2, Ig2)
    m12 = m * _dot(J2, J3) + _dot(g2, Ig3)
    m22 = m * _dot(J3, J3) + _dot(g3, Ig3)
    rhs0 = Qa1 - K[KB_] * (beta - K[BP_]) - K[CB_] * bd - (m * _dot(J1, a_bias) + _dot(g1, gyro))
    rhs1 = Qa2 - K[KZ_] * zeta - K[CZ_] * zd - (m * _dot(J2, a_bias) + _dot(g2, gyro))
    rhs2 = Qa3 - K[KT_] * theta - K[CT_] * thd - (m * _dot(J3, a_bias) + _dot(g3, gyro))
    # 3x3 symmetric positive definite solve (Cholesky, unrolled)
    l00 = math.sqrt(m00)
    l10 = m01 / l00
    l20 = m02 / l00
    l11 = math.sqrt(m11 - l10 * l10)
    l21 = (m12 - l20 * l10) / l11
    l22 = math.sqrt(m22 - l20 * l20 - l21 * l21)
    y0 = rhs0 / l00
    y1 = (rhs1 - l10 * y0) / l11
    y2 = (rhs2 - l20 * y0 - l21 * y1) / l22
    a3 = y2 / l22
    a2 = (y1 - l21 * a3) / l11
    a1 = (y0 - l10 * a2 - l20 * a3) / l00
    # --------------------------------------------------------------- hub loads
    acg = _axpy(a1, J1, _axpy(a2, J2, _axpy(a3, J3, a_bias)))
    wd = _axpy(a1, g1, _axpy(a2, g2, _axpy(a3, g3, wd_bias)))
    Fh = _sub(Fa, _scale(m, acg))
    Mh = _sub(Ma, _add(_cross(pc, _scale(m, acg)), _add(_imul(Ib, dI, g3, wd), _cross(w_tot, Iw))))
    return a1, a2, a3, Fh, Mh


@njit(cache=True, fastmath=True)
def blade_eval_trig(cps, sps, c4, s4, beta, zeta, theta, bd, zd, thd, u, op, K):
    """:func:`blade_eval` with the azimuth given by cos/sin of psi and of 4 psi (the four
    blades share 4 psi and their psi differ by quarter turns: :func:`rotor_eval` computes the
    trigonometric functions once per evaluation)."""
    geo = geometry(cps, sps, c4, s4, beta, zeta, theta, u, K)
    g1, g2, g3, ex, ez, PF, PL, PP, Th, vth_d, vth_dd, eta, eta_d, eta_dd = geo
    Thd, w_rel, w_tot = blade_rates(g1, g2, g3, bd, zd, thd, vth_d, K)

    if K[TW_] == 0.0:
        Qa1, Qa2, Qa3, Fa, Ma = _span_loads(sps, cps, g1, g2, g3, ex, ez, PF, PL, PP, bd, zd,
                                            Thd, w_tot, eta, eta_d, eta_dd, op, K,
                                            _GL2_X, _GL2_W, 2, True)
    else:
        Qa1, Qa2, Qa3, Fa, Ma = _span_loads(sps, cps, g1, g2, g3, ex, ez, PF, PL, PP, bd, zd,
                                            Thd, w_tot, eta, eta_d, eta_dd, op, K,
                                            _GL3_X, _GL3_W, 3, True)

    a1, a2, a3, Fh, Mh = rigid_blade_dynamics(g1, g2, g3, ex, PF, PL, PP, beta, zeta, theta, bd,
                                              zd, thd, Thd, w_rel, w_tot, Qa1, Qa2, Qa3, Fa,
                                              Ma, K)
    # H -> S: x_H = (sin psi, -cos psi, 0), y_H = (cos psi, sin psi, 0)
    return (a1, a2, a3 - vth_dd,
            Fh[0] * sps + Fh[1] * cps, -Fh[0] * cps + Fh[1] * sps, Fh[2],
            Mh[0] * sps + Mh[1] * cps, -Mh[0] * cps + Mh[1] * sps, Mh[2],
            Fa[2], eta, Th)


@njit(cache=True, fastmath=True)
def rotor_eval(t, x, u, op, K, xdot, loads):
    """Derivative of the 24-state rotor and its hub loads at time ``t``.

    ``xdot`` (24,) and ``loads`` (``N_LOADS``,) are written.  Blade i has azimuth
    ``Omega t + i pi / 2`` and the inputs ``blade_row(u, i)`` (``u`` 1-D: common; 2-D: row i).
    """
    om = K[OM_]
    for i in range(N_LOADS):
        loads[i] = 0.0
    psi0 = om * t
    c, s = math.cos(psi0), math.sin(psi0)
    c4, s4 = math.cos(4.0 * psi0), math.sin(4.0 * psi0)  # 4 psi_i = 4 psi_0 + 2 pi i
    for i in range(4):
        j = 6 * i
        out = blade_eval_trig(c, s, c4, s4, x[j], x[j + 1], x[j + 2], x[j + 3], x[j + 4],
                              x[j + 5], blade_row(u, i), op, K)
        c, s = -s, c  # psi_(i+1) = psi_i + pi / 2
        xdot[j] = x[j + 3]
        xdot[j + 1] = x[j + 4]
        xdot[j + 2] = x[j + 5]
        xdot[j + 3] = out[0]
        xdot[j + 4] = out[1]
        xdot[j + 5] = out[2]
        add_blade_loads(loads, i, out[3], out[4], out[5], out[6], out[7], out[8], out[9],
                        out[10], out[11])


@njit(cache=True, fastmath=True)
def rk4_run(t0, x, u, op, K, dt, nsteps, loads_hist, x_hist):
    """Advance ``x`` in place by ``nsteps`` RK4 steps of ``dt`` from ``t0``.

    ``loads_hist`` (nsteps + 1, N_LOADS) and ``x_hist`` (nsteps + 1, 24) receive the loads and
    states at t0, t0 + dt, ..., t0 + nsteps dt (row k at the start of step k, the last row at
    the final state).
    Time is kept as t0 + k dt (no accumulation drift).
    """
    n = x.shape[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    xt = np.empty(n)
    scratch = np.empty(N_LOADS)
    for s in range(nsteps):
        t = t0 + s * dt
        x_hist[s, :] = x
        rotor_eval(t, x, u, op, K, k1, loads_hist[s])
        for i in range(n):
            xt[i] = x[i] + 0.5 * dt * k1[i]
        rotor_eval(t + 0.5 * dt, xt, u, op, K, k2, scratch)
        for i in range(n):
            xt[i] = x[i] + 0.5 * dt * k2[i]
        rotor_eval(t + 0.5 * dt, xt, u, op, K, k3, scratch)
        for i in range(n):
            xt[i] = x[i] + dt * k3[i]
        rotor_eval(t + dt, xt, u, op, K, k4, scratch)
        for i in range(n):
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    x_hist[nsteps, :] = x
    rotor_eval(t0 + nsteps * dt, x, u, op, K, k1, loads_hist[nsteps])


@njit(cache=True)
def rk4_run_window(t0, x, u, op, K, dt, nsteps, loads_hist, x_hist, k0, win, channels):
    """:func:`rk4_run` plus a sliding one-revolution window of selected load channels.

    ``win`` (N, len(channels)) holds the sample of grid point k in row k mod N; the samples of
    grid points k0 + 1 .. k0 + nsteps are written into it (only the last N when nsteps > N).
    """
    rk4_run(t0, x, u, op, K, dt, nsteps, loads_hist, x_hist)
    N = win.shape[0]
    first = 1 if nsteps <= N else nsteps + 1 - N
    for s in range(first, nsteps + 1):
        row = (k0 + s) % N
        for c in range(channels.shape[0]):
            win[row, c] = loads_hist[s, channels[c]]


@njit(cache=True)
def advance_and_gather(t0, x, u, op, K, dt, nsteps, loads_hist, x_hist, k0, win, channels, y,
                       c4, s4, w, idx):
    """One co-simulation step on the integration grid: :func:`rk4_run_window`, then
    :func:`gather_packed` from the final loads, state and window (newest grid index
    ``k0 + nsteps``).
    """
    if nsteps > 0:
        rk4_run_window(t0, x, u, op, K, dt, nsteps, loads_hist, x_hist, k0, win, channels)
    else:
        rotor_eval(t0, x, u, op, K, x_hist[0], loads_hist[0])
    last = loads_hist[nsteps] if nsteps > 0 else loads_hist[0]
    gather_packed(y, last, x, win, c4, s4, w, k0 + nsteps, idx)


@njit(cache=True)
def gather_packed(y, loads, x, win, c4, s4, w, k_now, idx):
    """Fill an output vector from the loads, the state and the load window.

    ``idx`` (7, m) int64 packs the index rows loads_dst, loads_src, x_dst, x_src, c_dst, s_dst,
    mean_dst (padded with -1).  The window ``win`` (L, C) holds grid sample k in row k mod L;
    ``w`` (L,) are the weights by age (0 = newest) of the cascaded one-revolution and ripple
    filters, ``c4``/``s4`` (N,) cos/sin(4 psi) of grid index k mod N.  Outputs:
    4/rev cos = 2 sum_a w_a f_(k-a) c4_(k-a), likewise sin, mean = sum_a w_a f_(k-a).
    """
    for i in range(idx.shape[1]):
        if idx[0, i] >= 0:
            y[idx[0, i]] = loads[idx[1, i]]
        if idx[2, i] >= 0:
            y[idx[2, i]] = x[idx[3, i]]
    L = win.shape[0]
    N = c4.shape[0]
    nc = win.shape[1]
    sc = np.zeros(nc)
    ss = np.zeros(nc)
    sm = np.zeros(nc)
    r = k_now % L  # window row and table index of grid sample k_now - a, walked down
    j = k_now % N
    for a in range(L):
        wa = w[a]
        wc = wa * c4[j]
        ws = wa * s4[j]
        for c in range(nc):
            f = win[r, c]
            sc[c] += wc * f
            ss[c] += ws * f
            sm[c] += wa * f
        r = r - 1 if r > 0 else L - 1
        j = j - 1 if j > 0 else N - 1
    for c in range(nc):
        if idx[4, c] >= 0:
            y[idx[4, c]] = 2.0 * sc[c]
        if idx[5, c] >= 0:
            y[idx[5, c]] = 2.0 * ss[c]
        if idx[6, c] >= 0:
            y[idx[6, c]] = sm[c]
