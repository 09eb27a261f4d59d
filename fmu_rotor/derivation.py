"""Symbolic derivation of the blade equations of motion (Lagrange), for checking the kernel.

The kinetic and potential energies of one rigid blade with the kinematic chain of
``kernel.py`` (flap hinge at e_beta -> lag hinge at e_zeta -> pitch bearing at e_theta) are
written in sympy and Lagrange's equations are formed without any small-angle approximation:

    d/dt dT/dq' - dT/dq + dV/dq + dD/dq' = Q,   q = (beta, zeta, theta),

with T = m v_cg^2 / 2 + w^T I w / 2 (I = diag(I_b, I_theta, I_b) in the blade frame),
V = K_beta (beta - beta_p)^2 / 2 + K_zeta zeta^2 / 2 + K_theta theta^2 / 2 and the Rayleigh
dissipation D = C_beta beta'^2 / 2 + C_zeta zeta'^2 / 2 + C_theta theta'^2 / 2.  The total pitch
is Theta = theta + vartheta(t).  Gravity is neglected, as in the paper's eqs. (1)-(3).

Only tests and the documentation import this module (sympy is a development dependency).
"""

from __future__ import annotations

from functools import lru_cache


@lru_cache(maxsize=1)
def lagrange_equations():
    """Lagrange's equations of one blade, symbolically.

    Returns
    -------
    dict
        ``eqs``: list of three sympy expressions (residuals ``LHS - Q`` with Q = 0, i.e. the
        left-hand sides of eqs. (1)-(3) ordered flap, lag, pitch); ``q``, ``qd``, ``qdd``: plain
        symbols for beta, zeta, Theta and their derivatives (the pitch equation is written in
        Theta; theta = Theta - vartheta enters through the spring and damper symbols ``th`` and
        ``thd``); ``params``: the parameter symbols by name.
    """
    import sympy as sp

    t = sp.Symbol("t")
    names = ["m", "I_b", "I_theta", "x_c", "y_c", "e_beta", "e_zeta", "e_theta", "Omega",
             "K_beta", "K_zeta", "K_theta", "C_beta", "C_zeta", "C_theta", "beta_p"]
    P = {n: sp.Symbol(n, real=True) for n in names}
    beta = sp.Function("beta")(t)
    zeta = sp.Function("zeta")(t)
    Th = sp.Function("Theta")(t)
    vth = sp.Function("vartheta")(t)

    def Rx(a):
        return sp.Matrix([[1, 0, 0], [0, sp.cos(a), -sp.sin(a)], [0, sp.sin(a), sp.cos(a)]])

    def Rz(a):
        return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])

    def Ry(a):
        return sp.Matrix([[sp.cos(a), 0, sp.sin(a)], [0, 1, 0], [-sp.sin(a), 0, sp.cos(a)]])

    yhat = sp.Matrix([0, 1, 0])
    A, B, C = Rx(beta), Rz(zeta), Ry(Th)
    R = A * B * C
    p_cg = (P["e_beta"] * yhat + A * ((P["e_zeta"] - P["e_beta"]) * yhat
            + B * ((P["e_theta"] - P["e_zeta"]) * yhat
                   + C * sp.Matrix([P["x_c"], P["y_c"] - P["e_theta"], 0]))))
    Wz = sp.Matrix([0, 0, P["Omega"]])
    v = p_cg.diff(t) + Wz.cross(p_cg)
    # angular velocity in hub components: Omega z + beta' x + zeta' A z + Theta' A B y
    w = (Wz + beta.diff(t) * sp.Matrix([1, 0, 0]) + zeta.diff(t) * (A * sp.Matrix([0, 0, 1]))
         + Th.diff(t) * (A * B * yhat))
    wb = R.T * w
    T = (P["m"] * (v.T * v)[0] + P["I_b"] * wb[0] ** 2 + P["I_theta"] * wb[1] ** 2
         + P["I_b"] * wb[2] ** 2) / 2
    theta_el = Th - vth
    V = (P["K_beta"] * (beta - P["beta_p"]) ** 2 + P["K_zeta"] * zeta**2
         + P["K_theta"] * theta_el**2) / 2
    D = (P["C_beta"] * beta.diff(t) ** 2 + P["C_zeta"] * zeta.diff(t) ** 2
         + P["C_theta"] * theta_el.diff(t) ** 2) / 2
    qf = [beta, zeta, Th]
    eqs = []
    for qi in qf:
        qdi = qi.diff(t)
        e = (T.diff(qdi).diff(t) - T.diff(qi) + V.diff(qi) + D.diff(qdi))
        eqs.append(e)
    # replace functions by plain symbols
    q = sp.symbols("beta zeta Theta", real=True)
    qd = sp.symbols("beta_d zeta_d Theta_d", real=True)
    qdd = sp.symbols("beta_dd zeta_dd Theta_dd", real=True)
    th, thd = sp.symbols("th thd", real=True)
    subs = {}
    for f, s1, s2 in zip(qf, qd, qdd):
        subs[f.diff(t, 2)] = s2
        subs[f.diff(t)] = s1
    rep = {}
    for f, s0 in zip(qf, q):
        rep[f] = s0
    out = []
    for e in eqs:
        e = e.subs(subs)
        e = e.subs({vth.diff(t): Th.diff(t) - thd}).subs(subs)
        e = e.subs({vth: Th - th})
        e = e.subs(rep)
        out.append(sp.expand(e))
    return {"eqs": out, "q": q, "qd": qd, "qdd": qdd, "th": th, "thd": thd, "params": P}


def seed_term_checks():
    """Terms of the seed's eqs. (1)-(3) that are legible, against the derived equations.

    Each entry compares one coefficient of the derived equation (a partial derivative at the
    reference state beta = zeta = 0, rates and accelerations zero, at pitch Theta) with the
    seed's term.  ``deviation`` is derived minus seed (zero where they agree); ``note`` says why
    a non-zero deviation is the seed's (OCR or modelling) and not ours.

    Returns
    -------
    list of dict with keys ``name``, ``derived``, ``seed``, ``deviation``, ``note``.
    """
    import sympy as sp

    d = lagrange_equations()
    P = d["params"]
    b, z, T = d["q"]
    bd, zd, Td = d["qd"]
    bdd, zdd, Tdd = d["qdd"]
    th = d["th"]
    thd = d["thd"]
    m, Ib, It, xc, yc, eb, ez, Om, Kb, Kz, Kt = (P[n] for n in (
        "m", "I_b", "I_theta", "x_c", "y_c", "e_beta", "e_zeta", "Omega", "K_beta", "K_zeta",
        "K_theta"))
    flap, lag, pitch = d["eqs"]
    ref = {b: 0, z: 0, bd: 0, zd: 0, Td: 0, bdd: 0, zdd: 0, Tdd: 0}

    def at(e, pitch_angle=T):
        return e.subs(ref).subs(T, pitch_angle)

    no_spring = {th: 0, thd: 0}
    S = sp.sin
    C = sp.cos
    rows = [
        ("(2) flap inertia, beta''", at(flap.diff(bdd), 0), Ib + m * (yc - eb) ** 2, 0, ""),
        ("(2) flap stiffness, beta", at(flap.diff(b), 0),
         Kb + Om**2 * (Ib - It + m * yc * (yc - eb)), 0, ""),
        ("(2) flap forcing by pitch, -m Omega^2 y_c x_c sin Theta",
         at(flap).subs(no_spring) - at(flap, 0).subs(no_spring), -m * Om**2 * yc * xc * S(T), 0,
         ""),
        ("(2) flap-pitch inertia, Theta''", at(flap.diff(Tdd)), -m * (yc - eb) * xc * C(T), 0, ""),
        ("(2) flap-lag inertia, zeta''", at(flap.diff(zdd)), m * xc**2 * C(T) * S(T), 0, ""),
        ("(2) flap, zeta Theta''", at(flap.diff(z).diff(Tdd), 0), -(It + m * xc**2), 0, ""),
        ("(2) flap gyroscopic, Theta'", at(flap.diff(Td)),
         -(Om * (It + m * xc**2 * (1 - C(2 * T))) + m * xc**2 * Om), m * xc**2 * Om,
         "the seed's extra -m x_c^2 Omega Theta' has no source: flap and pitch rates move the "
         "offset mass vertically, and Omega x (vertical velocity) = 0, so no Coriolis term "
         "couples them through m x_c^2; only the body inertia I_theta does."),
        ("(2) flap Coriolis, beta zeta'", at(flap.diff(b).diff(zd), 0),
         2 * Om * (Ib - It + m * (yc * (yc - ez - eb) + ez * eb)), It * Om,
         "the exact rigid-body term is 2 Omega [I_b - I_theta/2 + m (y_c - e_zeta)(y_c - e_beta)]:"
         " the seed's I_b - I_theta is an approximation (difference I_theta Omega, 0.1 % of the "
         "term)."),
        ("(1) lag inertia, zeta''", at(lag.diff(zdd), 0), Ib + m * (yc - ez) ** 2 + m * xc**2, 0,
         ""),
        ("(1) lag stiffness, zeta", at(lag.diff(z), 0), Kz + m * Om**2 * ez * (yc - ez), 0, ""),
        ("(1) lag forcing, -m Omega^2 e_zeta x_c cos Theta", at(lag),
         -m * Om**2 * ez * xc * C(T), 0,
         "legible as -m Omega e_zeta x_c cos Theta: the OCR dropped the square of Omega "
         "(dimensions need Omega^2)."),
        ("(1) lag Coriolis, beta beta'", at(lag.diff(b).diff(bd), 0),
         -2 * Om * (Ib - It + m * (yc * (yc - ez - eb) + ez * eb)), -It * Om,
         "counterpart of the flap Coriolis term (same approximation in the seed)."),
        ("(1) lag-pitch inertia, Theta''", at(lag.diff(Tdd)), m * xc * (yc - ez) * S(T), 0, ""),
        ("(1) lag-flap inertia, beta''", at(lag.diff(bdd)), m * xc**2 * S(T) * C(T), 0, ""),
        ("(1) lag Coriolis, beta'", at(lag.diff(bd)), 2 * m * Om * xc * (yc - ez),
         2 * m * Om * xc * (yc - ez) * (S(T) - 1),
         "the seed's 2 m Omega x_c (y_c - e_zeta) beta' lacks sin Theta: the Coriolis force of "
         "flapping is in-plane only through the height -x_c sin Theta of the offset centre of "
         "mass, so the term vanishes at Theta = 0."),
        ("(3) pitch inertia, Theta''", at(pitch.diff(Tdd), 0), It + m * xc**2, 0, ""),
        ("(3) propeller moment, m x_c^2 Omega^2 sin(2 Theta) / 2", at(pitch).subs(no_spring),
         m * xc**2 * Om**2 / 2 * S(2 * T), 0, ""),
        ("(3) pitch spring on theta", pitch.diff(th), Kt, 0, ""),
        ("(3) pitch-flap inertia, beta''", at(pitch.diff(bdd)), -m * (yc - eb) * xc * C(T), 0, ""),
        ("(3) pitch-lag inertia, zeta''", at(pitch.diff(zdd)), m * xc * (yc - ez) * S(T), 0, ""),
        ("(3) pitch by flap, -m Omega^2 x_c y_c beta cos Theta", at(pitch.diff(b), 0),
         -m * Om**2 * xc * yc, 0, ""),
        ("(3) pitch by lag, m Omega^2 x_c e_zeta zeta sin Theta", at(pitch.diff(z)),
         m * Om**2 * xc * ez * S(T), 0, ""),
        ("(3) pitch, zeta beta''", at(pitch.diff(z).diff(bdd), 0), -(It + m * xc**2), 0, ""),
        ("(3) pitch, zeta' sin 2 Theta", at(pitch.diff(zd)), m * xc**2 * Om * S(2 * T), 0, ""),
        ("(3) pitch gyroscopic, beta'", at(pitch.diff(bd), 0), (It + m * xc**2) * Om,
         -m * xc**2 * Om, "counterpart of the flap gyroscopic term (see there)."),
        ("(3) pitch, zeta' beta'", at(pitch.diff(zd).diff(bd), 0), -(It + m * xc**2),
         -m * xc**2,
         "second-order term; the exact value is -(I_theta + 2 m x_c^2), the seed keeps one "
         "m x_c^2 (0.05 of 0.30 kg m^2)."),
    ]
    return [{"name": n, "derived": a, "seed": s, "deviation": dev, "note": note}
            for n, a, s, dev, note in rows]
