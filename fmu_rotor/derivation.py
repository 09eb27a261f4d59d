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
    for f, s0, s1, s2 in zip(qf, q, qd, qdd):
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
