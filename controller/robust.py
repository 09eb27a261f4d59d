"""Robustness analysis of the paper-sign H-infinity controller: disk margins, mu, reduction.

Sign convention: the stored controller is paper-sign, ``u = K y`` with ``S = (I - G K)^-1``
(:mod:`controller.hinf`).  Margins are defined on the usual negative-feedback loops, so the loop
broken at the plant input is ``L_i = -K G`` and at the plant output ``L_o = -G K``; with
``S = (I + L)^-1`` and ``T = L (I + L)^-1`` both loops give the same ``S`` as the paper.

Disk margins (Seiler, Packard, Gahinet, "An introduction to disk margins", IEEE Control Systems
Magazine 40(5), 2020): a multiplicative factor ``f`` in the balanced disk (skew 0)
``D(alpha) = {(1 + delta alpha/2) / (1 - delta alpha/2) : |delta| < 1}`` is inserted at the
loop break; the loop stays stable for every such ``f`` iff ``alpha < 1 / ||(S - T)/2||_inf``
(SISO, ``(S - T)/2 = S - 1/2``).  For per-channel, independent factors ``F = diag(f_i)`` the
condition is ``alpha < 1 / sup_w mu((S - T)/2)`` with mu for a diagonal complex structure.
A disk ``alpha`` guarantees the gains ``[(1 - alpha/2)/(1 + alpha/2), (1 + alpha/2)/(1 -
alpha/2)]`` (``[0, inf)`` for ``alpha >= 2``) and the phases ``+-2 atan(alpha/2)``.

mu (structured singular value) for block-diagonal complex structures of full blocks: the
upper bound is the D-scaling bound ``inf_D sigma_max(D M D^-1)`` (exact for at most three
blocks), the lower bound ``rho(M Delta)`` of an explicit ``Delta`` of unit norm found by the
Packard-Doyle power iteration and a local search: every lower bound is certified by the
``Delta`` that attains it.

Plain numpy/scipy/python-control: no FMI imports.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np
from scipy.optimize import minimize, minimize_scalar

from .hinf import Weights, generalized_plant, plant
from .identification import MimoModel

#: default analysis grid, rad/s: the identified dynamics lie between 0.04 (weight pole) and
#: about 40 rad/s (plant and controller poles); two decades either side
OMEGA = np.logspace(-4, 4, 801)


# --------------------------------------------------------------------------------------------
# frequency responses and loops
# --------------------------------------------------------------------------------------------

def freqresp(sys, omega) -> np.ndarray:
    """Complex frequency response of a system, shape ``(len(omega), p, m)``.

    Parameters
    ----------
    sys : control.LTI or MimoModel
    omega : array_like
        Frequencies, rad/s.
    """
    omega = np.atleast_1d(np.asarray(omega, float))
    if isinstance(sys, MimoModel):
        return sys.freqresp(omega)
    r = np.asarray(sys(1j * omega), complex)
    if r.ndim == 1:  # SISO
        return r[:, None, None]
    return np.moveaxis(r, -1, 0)


def _as_ss(G) -> control.StateSpace:
    if isinstance(G, MimoModel):
        return plant(G)
    return control.ss(G)


def loop(G, K: control.StateSpace, at: str = "input") -> control.StateSpace:
    """Negative-feedback loop of the paper-sign ``K``: ``-K G`` (``at="input"``) or ``-G K``.

    Parameters
    ----------
    G : control.StateSpace or MimoModel
        Plant (N/rad).
    K : control.StateSpace
        Paper-sign controller, ``u = K y``.
    at : {"input", "output"}
        Where the loop is broken.
    """
    G = _as_ss(G)
    if at == "input":
        return -K * G
    if at == "output":
        return -G * K
    raise ValueError(f"at: must be 'input' or 'output', got {at!r}")


def sensitivity(L: control.StateSpace) -> control.StateSpace:
    """``S = (I + L)^-1`` of a negative-feedback loop."""
    n = L.noutputs
    eye = control.ss(np.zeros((0, 0)), np.zeros((0, n)), np.zeros((n, 0)), np.eye(n))
    return control.feedback(eye, L)


def closed_loop_stable(L: control.StateSpace) -> tuple[bool, float]:
    """(stable, largest real part of the closed-loop poles) of ``(I + L)^-1``."""
    p = sensitivity(control.ss(L)).poles()
    if p.size == 0:
        return True, -math.inf
    return bool(np.all(p.real < 0)), float(np.max(p.real))


# --------------------------------------------------------------------------------------------
# disk <-> gain/phase
# --------------------------------------------------------------------------------------------

def disk_gain_phase(alpha: float) -> tuple[float, float, float]:
    """Gain range and phase guaranteed by a balanced disk margin ``alpha``.

    Returns
    -------
    (g_min, g_max, phase_rad)
        ``g_min = (1 - alpha/2) / (1 + alpha/2)`` (0 for ``alpha >= 2``), ``g_max = (1 +
        alpha/2) / (1 - alpha/2)`` (inf for ``alpha >= 2``), phase ``2 atan(alpha/2)``.
    """
    if not alpha >= 0:
        raise ValueError(f"alpha: must be >= 0, got {alpha!r}")
    a = alpha / 2
    if a >= 1:
        return 0.0, math.inf, 2 * math.atan(a)
    return (1 - a) / (1 + a), (1 + a) / (1 - a), 2 * math.atan(a)


def balanced_disk(alpha: float) -> tuple[float, float]:
    """Center and radius of the balanced disk ``D(alpha)`` in the complex plane (alpha < 2)."""
    a = alpha / 2
    if not 0 <= a < 1:
        raise ValueError(f"alpha: must be in [0, 2), got {alpha!r}")
    return (1 + a * a) / (1 - a * a), 2 * a / (1 - a * a)


def _gain_phase_points(gain_range, phase_rad, n: int = 181) -> np.ndarray:
    g0, g1 = gain_range
    phi = np.linspace(-phase_rad, phase_rad, n)
    g = np.linspace(g0, g1, n)
    return np.concatenate([g0 * np.exp(1j * phi), g1 * np.exp(1j * phi),
                           g * np.exp(1j * phase_rad), g * np.exp(-1j * phase_rad)])


def gain_phase_cover(gain_range=(0.7, 1.3), phase_rad: float = math.radians(45)
                     ) -> tuple[float, float]:
    """Smallest disk (center ``c``, radius ``r``) containing ``{g e^{j phi}}``.

    The set ``{g e^{j phi} : g in gain_range, |phi| <= phase_rad}`` is symmetric about the
    real axis, so the center is real.  For a point ``c`` on the real axis the distance to the
    set is largest at one of its corners (on an arc, ``|g e^{j phi} - c|`` grows with
    ``|phi|``; on a radial edge it is convex in ``g``), so the disk is the smallest one holding
    the corners ``g0 e^{+-j phi}``, ``g1 e^{+-j phi}``: either the one with ``g1 e^{+-j phi}``
    as diameter (if it holds ``g0 e^{j phi}``) or the one through all four.

    Parameters
    ----------
    gain_range : (float, float)
        ``0 <= g0 < g1``.
    phase_rad : float
        ``0 <= phase_rad < pi/2``.
    """
    g0, g1 = map(float, gain_range)
    if not (0 <= g0 < g1 and 0 <= phase_rad < math.pi / 2):
        raise ValueError("need 0 <= g0 < g1 and 0 <= phase < pi/2")
    cph, sph = math.cos(phase_rad), math.sin(phase_rad)
    c, r = g1 * cph, g1 * sph
    if abs(g0 * cph - c) ** 2 + (g0 * sph) ** 2 <= r * r * (1 + 1e-12):
        return c, r
    # equidistant from both corner pairs: |g0 e^jp - c| = |g1 e^jp - c|
    c = (g0 + g1) / (2 * cph)
    return c, math.hypot(g1 * cph - c, g1 * sph)


def balanced_alpha_for(gain_range, phase_rad: float) -> float:
    """Smallest balanced disk margin ``alpha`` whose disk contains ``{g e^{j phi}}``.

    ``f`` is in ``D(alpha)`` iff ``|f - 1| / |f + 1| <= alpha/2`` (``delta = 2 (f - 1) /
    (alpha (f + 1))``), so ``alpha = 2 max |f - 1| / |f + 1|`` over the set (sampled densely
    along its boundary, where the maximum of this modulus of a Mobius map lies).
    """
    f = _gain_phase_points(gain_range, phase_rad, 2001)
    return float(2 * np.max(np.abs(f - 1) / np.abs(f + 1)))


# --------------------------------------------------------------------------------------------
# structured singular value
# --------------------------------------------------------------------------------------------

def _slices(blocks, n):
    blocks = [int(b) for b in blocks]
    if sum(blocks) != n or min(blocks) < 1:
        raise ValueError(f"blocks {blocks} do not partition a {n}x{n} matrix")
    edges = np.cumsum([0] + blocks)
    return [slice(edges[i], edges[i + 1]) for i in range(len(blocks))]


def _scale(x, blocks):
    return np.repeat(np.exp(np.concatenate([[0.0], x])), blocks)


def _mu2_upper(Mw: np.ndarray) -> np.ndarray:
    """Exact ``inf_d sigma_max(diag(1, d) M diag(1, 1/d))`` of 2x2 matrices, vectorized.

    For a 2x2 matrix ``sigma_max^2 = (F + sqrt(F^2 - 4 |det|^2)) / 2`` with ``F`` the squared
    Frobenius norm; ``det`` does not depend on ``d`` and ``F = |m00|^2 + |m11|^2 + |m01|^2/d^2
    + |m10|^2 d^2`` is smallest, ``|m00|^2 + |m11|^2 + 2 |m01| |m10|``, at ``d^2 = |m01| /
    |m10|`` (the infimum when one of them vanishes).
    """
    Mw = np.asarray(Mw, complex).reshape(-1, 2, 2)
    a = np.abs(Mw)
    F = a[:, 0, 0] ** 2 + a[:, 1, 1] ** 2 + 2 * a[:, 0, 1] * a[:, 1, 0]
    det = np.abs(Mw[:, 0, 0] * Mw[:, 1, 1] - Mw[:, 0, 1] * Mw[:, 1, 0])
    return np.sqrt(0.5 * (F + np.sqrt(np.maximum(F * F - 4 * det * det, 0.0))))


def _rho2(m00, m11, det, ph):
    """Spectral radius of ``M diag(1, e^{j ph})`` (2x2), vectorized over broadcasting."""
    e = np.exp(1j * ph)
    tr = m00 + m11 * e
    disc = np.sqrt(tr * tr / 4 - det * e)
    return np.maximum(np.abs(tr / 2 + disc), np.abs(tr / 2 - disc))


def _mu2_lower(Mw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``max_ph rho(M diag(1, e^{j ph}))`` of 2x2 matrices, vectorized; and the maximiser.

    For scalar complex blocks mu equals the maximum of ``rho(M Q)`` over diagonal unitary
    ``Q`` (Doyle 1982); a global phase does not change the spectral radius, so the search is
    over one phase: a 1-degree grid refined by golden-section search in the bracket.
    """
    Mw = np.asarray(Mw, complex).reshape(-1, 2, 2)
    m00, m11 = Mw[:, 0, 0][:, None], Mw[:, 1, 1][:, None]
    det = (Mw[:, 0, 0] * Mw[:, 1, 1] - Mw[:, 0, 1] * Mw[:, 1, 0])[:, None]
    grid = np.linspace(-math.pi, math.pi, 361)[None, :]
    vals = _rho2(m00, m11, det, grid)
    k = np.argmax(vals, axis=1)
    step = grid[0, 1] - grid[0, 0]
    lo, hi = grid[0, k] - step, grid[0, k] + step
    g = (math.sqrt(5) - 1) / 2
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    m00, m11, det = m00[:, 0], m11[:, 0], det[:, 0]
    f1, f2 = _rho2(m00, m11, det, x1), _rho2(m00, m11, det, x2)
    for _ in range(60):
        left = f1 > f2
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        x1n = np.where(left, hi - g * (hi - lo), x2)
        x2n = np.where(left, x1, lo + g * (hi - lo))
        f1n = np.where(left, _rho2(m00, m11, det, x1n), f2)
        f2n = np.where(left, f1, _rho2(m00, m11, det, x2n))
        x1, x2, f1, f2 = x1n, x2n, f1n, f2n
    ph = 0.5 * (lo + hi)
    best = np.max(np.stack([_rho2(m00, m11, det, ph), vals[np.arange(len(k)), k]]), axis=0)
    ph = np.where(_rho2(m00, m11, det, ph) >= vals[np.arange(len(k)), k], ph, grid[0, k])
    return best, ph


def mu_upper(M: np.ndarray, blocks=None) -> tuple[float, np.ndarray]:
    """D-scaling upper bound of mu for complex full blocks.

    ``mu(M) <= sigma_max(D M D^-1)`` for every ``D = diag(d_i I_{n_i})``, ``d_i > 0``; the bound
    is convex in ``log d`` (Sezginer and Overton 1990) and is minimised from an Osborne-balanced
    start (Brent's method for two blocks, Nelder-Mead beyond).  Exact for at most three blocks
    (Doyle 1982).

    Parameters
    ----------
    M : (n, n) complex array
    blocks : sequence of int, optional
        Sizes of the full complex blocks; default ``n`` scalar blocks (diagonal structure).

    Returns
    -------
    (bound, d)
        The bound and the scaling ``d`` (one entry per row of ``M``).
    """
    M = np.asarray(M, complex)
    n = M.shape[0]
    blocks = [1] * n if blocks is None else list(blocks)
    sl = _slices(blocks, n)
    nb = len(blocks)
    if nb == 1:
        return float(np.linalg.norm(M, 2)), np.ones(n)
    if n == 2:
        a = np.abs(M)
        d = math.sqrt(a[0, 1] / a[1, 0]) if a[0, 1] > 0 and a[1, 0] > 0 else 1.0
        return float(_mu2_upper(M)[0]), np.array([1.0, d])

    def f(x):
        d = _scale(x, blocks)
        return float(np.linalg.norm((d[:, None] * M) / d[None, :], 2))

    # Osborne balancing of the matrix of block norms
    B = np.array([[np.linalg.norm(M[a, b], 2) for b in sl] for a in sl])
    np.fill_diagonal(B, 0.0)
    lg = np.zeros(nb)
    for _ in range(50):
        for i in range(nb):
            e = np.exp(lg)
            row = np.sum(B[i] * e[i] / e)
            col = np.sum(B[:, i] * e / e[i])
            if row > 0 and col > 0:
                lg[i] += 0.5 * math.log(col / row)
    x0 = np.clip(lg[1:] - lg[0], -30, 30)
    best_x, best = np.zeros(nb - 1), f(np.zeros(nb - 1))
    if f(x0) < best:
        best_x, best = x0, f(x0)
    if nb == 2:
        r = minimize_scalar(lambda t: f(np.array([t])), bounds=(-40.0, 40.0), method="bounded",
                            options={"xatol": 1e-10, "maxiter": 500})
        if r.fun < best:
            best_x, best = np.array([r.x]), float(r.fun)
    else:
        r = minimize(f, best_x, method="Nelder-Mead",
                     options={"xatol": 1e-9, "fatol": 1e-12 * max(best, 1e-300),
                              "maxiter": 4000 * nb})
        if r.fun < best:
            best_x, best = r.x, float(r.fun)
    return best, _scale(best_x, blocks)


def _rho(A):
    return float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0


def _delta_from(vw, va, sl, n):
    D = np.zeros((n, n), complex)
    for s in sl:
        a, w = va[s], vw[s]
        na, nw = np.linalg.norm(a), np.linalg.norm(w)
        if na > 0 and nw > 0:
            D[s, s] = np.outer(w, a.conj()) / (na * nw)
    return D


def mu_lower(M: np.ndarray, blocks=None, starts: int = 2, iters: int = 60,
             seed: int = 0) -> tuple[float, np.ndarray]:
    """Lower bound of mu for complex full blocks, with the ``Delta`` that certifies it.

    ``mu(M) >= rho(M Delta)`` for every block-diagonal ``Delta`` of unit norm.  ``Delta`` comes
    from the Packard-Doyle power iteration (Packard and Doyle, Automatica 29, 1993, sec. 9.1):
    ``beta a = M b``, ``z_i = |w_i|/|a_i| a_i``, ``beta w = M^H z``, ``b_i = |a_i|/|w_i| w_i``,
    ``Delta_i = w_i a_i^H / (|w_i| |a_i|)``; for scalar blocks it is then refined by a local
    search over the phases (a dense grid for two scalar blocks, where the search is 1-D).

    Parameters
    ----------
    M : (n, n) complex array
    blocks : sequence of int, optional
        Sizes of the full complex blocks; default ``n`` scalar blocks.
    starts : int
        Random starts of the power iteration besides the singular vectors of ``M``.
    iters : int
        Iterations per start.
    seed : int
        Seed of the random starts (the result is deterministic).

    Returns
    -------
    (bound, Delta)
    """
    M = np.asarray(M, complex)
    n = M.shape[0]
    blocks = [1] * n if blocks is None else list(blocks)
    sl = _slices(blocks, n)
    if len(blocks) == 1:
        U, s, Vh = np.linalg.svd(M)
        return float(s[0]), np.outer(Vh[0].conj(), U[:, 0].conj())
    if n == 2:
        v, ph = _mu2_lower(M)
        return float(v[0]), np.diag([1.0, np.exp(1j * ph[0])])
    rng = np.random.default_rng(seed)
    U, s, Vh = np.linalg.svd(M)
    inits = [(Vh[0].conj(), U[:, 0])]
    inits += [(rng.normal(size=n) + 1j * rng.normal(size=n),
               rng.normal(size=n) + 1j * rng.normal(size=n)) for _ in range(starts)]
    best, best_D = 0.0, np.zeros((n, n), complex)
    tiny = 1e-300
    grp = np.repeat(np.arange(len(blocks)), blocks)

    def bnorm(x):  # Euclidean norm of each block of x, repeated over the block
        return np.sqrt(np.bincount(grp, weights=(x.real ** 2 + x.imag ** 2),
                                   minlength=len(blocks)))[grp]

    for b, w in inits:
        b = b / max(np.linalg.norm(b), tiny)
        w = w / max(np.linalg.norm(w), tiny)
        beta = -1.0
        a = None
        for _ in range(iters):
            a = M @ b
            na = math.sqrt(np.vdot(a, a).real)
            if na <= tiny:
                break
            a /= na
            ba = bnorm(a)
            z = np.where(ba > tiny, a * (bnorm(w) / np.maximum(ba, tiny)), 0.0)
            w = M.conj().T @ z
            nw = math.sqrt(np.vdot(w, w).real)
            if nw <= tiny:
                break
            w /= nw
            bw = bnorm(w)
            b = np.where(bw > tiny, w * (ba / np.maximum(bw, tiny)), 0.0)
            if abs(na - beta) <= 1e-10 * na:
                break
            beta = na
        if a is None:
            continue
        D = _delta_from(w, a, sl, n)
        r = _rho(M @ D)
        if r > best:
            best, best_D = r, D
    if all(bk == 1 for bk in blocks):
        def neg(th):
            return -_rho(M * np.exp(1j * np.concatenate([[0.0], th]))[None, :])

        ph = np.angle(np.diag(best_D)) if np.any(best_D) else np.zeros(n)
        th = minimize(neg, ph[1:] - ph[0], method="Nelder-Mead",
                      options={"xatol": 1e-10, "fatol": 1e-14, "maxiter": 2000 * n}).x
        ph0 = np.angle(np.diag(best_D))[0] if np.any(best_D) else 0.0
        D = np.diag(np.exp(1j * (ph0 + np.concatenate([[0.0], th]))))
        r = _rho(M @ D)
        if r > best:
            best, best_D = r, D
    return float(best), best_D


def mu_bounds(M: np.ndarray, blocks=None) -> tuple[float, float]:
    """(upper, lower) bounds of mu of ``M`` for complex full blocks ``blocks``."""
    up = mu_upper(M, blocks)[0]
    lo = mu_lower(M, blocks)[0]
    return up, min(lo, up)  # lo <= mu <= up; rounding can push lo a few ulp above up


@dataclass(frozen=True)
class MuResult:
    """mu bounds of a frequency response; ``upper``/``lower`` are per frequency."""

    omega: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    blocks: tuple
    peak_upper: float  #: sup_w of the upper bound (grid, refined around its maximum)
    peak_lower: float  #: sup_w of the lower bound: a destabilising Delta of norm 1/this exists
    omega_peak: float  #: frequency of peak_upper, rad/s

    @property
    def margin(self) -> float:
        """Guaranteed robust stability margin ``1 / sup mu_upper`` (scaling of the Delta set)."""
        return 1.0 / self.peak_upper if self.peak_upper > 0 else math.inf

    @property
    def margin_upper(self) -> float:
        """``1 / sup mu_lower``: a perturbation this large destabilises the loop."""
        return 1.0 / self.peak_lower if self.peak_lower > 0 else math.inf

    def to_json(self) -> dict:
        return {"blocks": list(self.blocks), "peak_upper": self.peak_upper,
                "peak_lower": self.peak_lower, "omega_peak_rad_s": self.omega_peak,
                "margin": self.margin, "margin_upper": self.margin_upper}


def mu_frequency(Mfun, omega=OMEGA, blocks=None, refine: bool = True) -> MuResult:
    """mu bounds over frequency of ``M(jw)``, with the peak refined between grid points.

    Parameters
    ----------
    Mfun : callable
        ``Mfun(omega_array) -> (len, n, n)`` complex frequency response.
    omega : array_like
        Grid, rad/s, increasing.
    blocks : sequence of int, optional
        Structure (default: scalar blocks).
    refine : bool
        Maximise the upper and lower bounds on log(w) between the neighbours of their grid
        maxima.
    """
    omega = np.asarray(omega, float)
    Mw = Mfun(omega)
    n = Mw.shape[1]
    blocks = tuple([1] * n if blocks is None else blocks)
    if blocks == (1, 1):
        up, lo = _mu2_upper(Mw), _mu2_lower(Mw)[0]
    else:
        up = np.array([mu_upper(m, blocks)[0] for m in Mw])
        lo = np.array([mu_lower(m, blocks)[0] for m in Mw])
    lo = np.minimum(lo, up)
    pk_up, w_up = float(np.max(up)), float(omega[np.argmax(up)])
    pk_lo = float(np.max(lo))
    with np.errstate(all="ignore"):
        M0 = Mfun(np.array([0.0]))
    if np.all(np.isfinite(M0)):  # the supremum may sit at w = 0, below any log grid
        u0 = float(mu_upper(M0[0], blocks)[0])
        if u0 > pk_up:
            pk_up, w_up = u0, 0.0
        pk_lo = max(pk_lo, min(float(mu_lower(M0[0], blocks)[0]), pk_up))
    if refine and omega.size >= 3:
        def peak(vals, fun):
            k = int(np.argmax(vals))
            a, b = np.log(omega[max(k - 1, 0)]), np.log(omega[min(k + 1, omega.size - 1)])
            r = minimize_scalar(lambda x: -fun(Mfun(np.array([math.exp(x)]))[0]),
                                bounds=(a, b), method="bounded", options={"xatol": 1e-6})
            return -float(r.fun), math.exp(r.x)

        v, w = peak(up, lambda m: mu_upper(m, blocks)[0])
        if v > pk_up:
            pk_up, w_up = v, w
        v, _ = peak(lo, lambda m: mu_lower(m, blocks)[0])
        pk_lo = max(pk_lo, min(v, pk_up))
    return MuResult(omega, up, lo, blocks, pk_up, pk_lo, w_up)


# --------------------------------------------------------------------------------------------
# disk margins
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class DiskMargin:
    """Balanced (skew 0) disk margin; ``alpha_upper`` > ``alpha`` only for the MIMO bracket."""

    alpha: float  #: guaranteed margin (1 / mu upper bound)
    alpha_upper: float  #: a disk this large holds a destabilising factor (1 / mu lower bound)
    omega_rad_s: float  #: critical frequency
    stable: bool  #: nominal closed loop

    @property
    def gain_range(self) -> tuple[float, float]:
        g0, g1, _ = disk_gain_phase(self.alpha)
        return g0, g1

    @property
    def gain_margin_db(self) -> tuple[float, float]:
        g0, g1 = self.gain_range
        return (20 * math.log10(g0) if g0 > 0 else -math.inf,
                20 * math.log10(g1) if math.isfinite(g1) else math.inf)

    @property
    def phase_margin_deg(self) -> float:
        return math.degrees(disk_gain_phase(self.alpha)[2])

    def to_json(self) -> dict:
        g0, g1 = self.gain_range
        return {"alpha": self.alpha, "alpha_upper": self.alpha_upper,
                "omega_rad_s": self.omega_rad_s, "stable": self.stable, "gain_range": [g0, g1],
                "gain_margin_db": list(self.gain_margin_db),
                "phase_margin_deg": self.phase_margin_deg}


def siso_disk_margin(L, omega=None) -> DiskMargin:
    """Balanced disk margin ``alpha = 1 / ||S - 1/2||_inf`` of a SISO negative-feedback loop.

    The norm is ``control.linfnorm`` of ``S - 1/2`` (exact, no grid); 0 if the nominal loop
    is unstable.  ``omega`` is unused (kept for a uniform signature).
    """
    L = control.ss(L)
    if not L.issiso():
        raise ValueError("siso_disk_margin: L must be SISO")
    stable, _ = closed_loop_stable(L)
    if not stable:
        return DiskMargin(0.0, 0.0, math.nan, False)
    n, w = control.linfnorm(sensitivity(L) - 0.5)
    n = float(n)
    a = 1.0 / n if n > 0 else math.inf
    return DiskMargin(a, a, float(w), True)


def loop_at_a_time(L, omega=None) -> list[DiskMargin]:
    """Balanced disk margin of each channel with the other loops closed.

    Perturbing channel ``i`` alone, the perturbation sees ``S_ii - 1/2`` of the MIMO ``S``;
    ``S_ii = 1 / (1 + l_i)`` defines the SISO loop ``l_i`` of that channel with the others
    closed (:func:`channel_loops`).
    """
    L = control.ss(L)
    stable, _ = closed_loop_stable(L)
    out = []
    S = sensitivity(L)
    for i in range(L.noutputs):
        if not stable:
            out.append(DiskMargin(0.0, 0.0, math.nan, False))
            continue
        n, w = control.linfnorm(S[i, i] - 0.5)
        a = 1.0 / float(n) if n > 0 else math.inf
        out.append(DiskMargin(a, a, float(w), True))
    return out


def channel_loops(L, omega) -> np.ndarray:
    """Frequency responses ``l_i(jw) = 1/S_ii(jw) - 1`` of the loop-at-a-time loops, (nw, n)."""
    Sw = freqresp(sensitivity(control.ss(L)), omega)
    d = np.diagonal(Sw, axis1=1, axis2=2)
    return 1.0 / d - 1.0


def multivariable_disk_margin(L, omega=OMEGA) -> DiskMargin:
    """Simultaneous, independent per-channel balanced disk margin of a MIMO loop.

    ``alpha = 1 / sup_w mu(S - I/2)`` for a diagonal complex structure, bracketed:
    ``alpha`` from the mu upper bound (guaranteed), ``alpha_upper`` from the lower bound.
    """
    L = control.ss(L)
    stable, _ = closed_loop_stable(L)
    if not stable:
        return DiskMargin(0.0, 0.0, math.nan, False)
    S = sensitivity(L)
    n = L.noutputs

    def Mfun(w):
        return freqresp(S, w) - 0.5 * np.eye(n)[None]

    r = mu_frequency(Mfun, omega)
    return DiskMargin(r.margin, r.margin_upper, r.omega_peak, True)


@dataclass
class LoopMargins:
    """Disk margins of one loop break."""

    at: str
    loop_at_a_time: list[DiskMargin]
    multivariable: DiskMargin

    def to_json(self) -> dict:
        return {"at": self.at, "loop_at_a_time": [m.to_json() for m in self.loop_at_a_time],
                "multivariable": self.multivariable.to_json()}


def disk_margins(G, K: control.StateSpace, omega=OMEGA) -> dict[str, LoopMargins]:
    """Loop-at-a-time and multivariable balanced disk margins at the plant input and output.

    Parameters
    ----------
    G : control.StateSpace or MimoModel
    K : control.StateSpace
        Paper-sign controller.
    omega : array_like
        Grid of the multivariable mu.

    Returns
    -------
    dict
        ``{"input": LoopMargins, "output": LoopMargins}``.
    """
    out = {}
    for at in ("input", "output"):
        L = loop(G, K, at)
        out[at] = LoopMargins(at, loop_at_a_time(L), multivariable_disk_margin(L, omega))
    return out


# --------------------------------------------------------------------------------------------
# (a) spread of the identified plants
# --------------------------------------------------------------------------------------------

@dataclass
class SpreadAnalysis:
    """Multiplicative cover of the identified plants around the nominal one, and its mu."""

    side: str  #: "input": G_k = G0 (I + w Delta); "output": (I + w Delta) G0; "additive"
    nominal_speed_kt: float
    omega: np.ndarray
    relative_error: dict  #: speed -> sigma_max of the relative error per frequency
    cover: np.ndarray  #: w(w) = max_k of relative_error
    mu: MuResult  #: of w T (full 2x2 complex block: mu = sigma_max)
    plants: list = field(default_factory=list)  #: per speed: exact stability and margins
    nominal_rhp_zeros: list = field(default_factory=list)  #: of G0 (then E_k is unstable)

    def to_json(self) -> dict:
        return {"side": self.side, "nominal_speed_kt": self.nominal_speed_kt,
                "cover_peak": float(np.max(self.cover)),
                "cover_peak_omega_rad_s": float(self.omega[np.argmax(self.cover)]),
                "relative_error_peak": {f"{k:g}": float(np.max(v))
                                        for k, v in self.relative_error.items()},
                "mu": self.mu.to_json(), "plants": self.plants,
                "nominal_rhp_zeros": [[z.real, z.imag] for z in self.nominal_rhp_zeros]}


def plant_spread(models: list[MimoModel], K: control.StateSpace, nominal_speed_kt=60.0,
                 side: str = "input", omega=OMEGA) -> SpreadAnalysis:
    """Robust stability against the spread of the identified plants.

    The errors ``E_k = G0^-1 (G_k - G0)`` (``side="input"``), ``(G_k - G0) G0^-1``
    (``"output"``) or ``G_k - G0`` (``"additive"``, N/rad) are covered frequency-wise by
    ``w(w) = max_k sigma_max(E_k(jw))``; the perturbation is a full complex 2x2 block, so mu
    of the matrix it sees, ``w T_i`` with ``T_i = -(I - K G0)^-1 K G0`` (input), ``w T_o``
    with ``T_o = -G0 K (I - G0 K)^-1`` (output) or ``w K (I - G0 K)^-1`` (additive), is its
    largest singular value, and the robust stability margin is ``1 / sup_w mu``
    (frequency-wise small gain: sufficient for every stable ``Delta`` bounded by the cover).
    The multiplicative ``E_k`` are stable only if ``G0`` has no right-half-plane transmission
    zero (listed in ``nominal_rhp_zeros``); the additive ``E_k`` always are.  Each plant's own
    closed loop is also checked exactly (poles) with its disk margins.

    Parameters
    ----------
    models : list of MimoModel
    K : control.StateSpace
        Paper-sign controller.
    nominal_speed_kt : float
    side : {"input", "output", "additive"}
    omega : array_like
    """
    if side not in ("input", "output", "additive"):
        raise ValueError(f"side: must be 'input', 'output' or 'additive', got {side!r}")
    omega = np.asarray(omega, float)
    nominal = [m for m in models if m.speed_kt == nominal_speed_kt]
    if not nominal:
        raise ValueError(f"no model at {nominal_speed_kt} kt")
    m0 = nominal[0]
    G0w = m0.freqresp(omega)
    G0inv = np.linalg.inv(G0w)
    rel = {}
    for m in models:
        dG = m.freqresp(omega) - G0w
        if side == "input":
            E = G0inv @ dG
        elif side == "output":
            E = dG @ G0inv
        else:
            E = dG
        rel[m.speed_kt] = np.linalg.svd(E, compute_uv=False)[:, 0]
    cover = np.max(np.array(list(rel.values())), axis=0)
    Kss = control.ss(K)
    eye = np.eye(2)[None]

    def T(w):
        Gw, Kw = m0.freqresp(w), freqresp(Kss, w)
        if side == "input":
            return -np.linalg.solve(eye - Kw @ Gw, Kw @ Gw)
        if side == "output":
            return -Gw @ Kw @ np.linalg.inv(eye - Gw @ Kw)
        return Kw @ np.linalg.inv(eye - Gw @ Kw)

    def Mfun(w):
        c = np.interp(np.log(w), np.log(omega), cover)
        return c[:, None, None] * T(w)

    mu = mu_frequency(Mfun, omega, blocks=(2,))
    plants = []
    G0 = plant(m0)
    zeros = np.atleast_1d(G0.zeros())
    for m in models:
        G = plant(m)
        st, pmax = closed_loop_stable(loop(G, K, "input"))
        dm = disk_margins(G, K, omega)
        plants.append({"speed_kt": m.speed_kt, "stable": st, "max_pole_real": pmax,
                       "relative_error_peak": float(np.max(rel[m.speed_kt])),
                       "disk_margins": {k: v.to_json() for k, v in dm.items()}})
    rhp = [complex(z) for z in zeros if z.real > 0]
    return SpreadAnalysis(side, nominal_speed_kt, omega, rel, cover, mu, plants, rhp)


# --------------------------------------------------------------------------------------------
# (b) per-channel gain/phase uncertainty at the plant input
# --------------------------------------------------------------------------------------------

@dataclass
class GainPhaseAnalysis:
    """Per-channel input factor ``f_i = c + r delta_i``, ``|delta_i| <= 1``, covering the set."""

    gain_range: tuple[float, float]
    phase_rad: float
    center: float
    radius: float
    nominal_stable: bool  #: loop with the centre factor c (the absorbed nominal)
    robust_stability: MuResult  #: diagonal 2x2 complex structure
    robust_performance: MuResult | None  #: structure (1, 1, 2): + full performance block
    balanced_alpha_required: float  #: smallest balanced disk margin covering the set

    def to_json(self) -> dict:
        return {"gain_range": list(self.gain_range), "phase_deg": math.degrees(self.phase_rad),
                "center": self.center, "radius": self.radius,
                "nominal_stable": self.nominal_stable,
                "robust_stability": self.robust_stability.to_json(),
                "robust_performance": (None if self.robust_performance is None
                                       else self.robust_performance.to_json()),
                "balanced_alpha_required": self.balanced_alpha_required}


def gain_phase_robustness(G, K: control.StateSpace, gain_range=(0.7, 1.3),
                          phase_rad: float = math.radians(45), weights: Weights | None = None,
                          omega=OMEGA) -> GainPhaseAnalysis:
    """mu test for independent per-channel input gain and phase errors.

    The set ``{g e^{j phi}}`` is covered by the disk ``c + r delta`` of
    :func:`gain_phase_cover`; with ``u_p = (c I + r Delta) u``, ``y = d + G u_p``, ``u = K y``
    and ``S_c = (I - c G K)^-1`` the perturbation sees
    ``M = r (I - c K G)^-1 K G = r K S_c G`` (robust stability iff ``mu_diag(M) < 1`` for all
    w, the loop with ``c G`` being stable).  With ``weights`` the robust-performance matrix
    ``[[r K S_c G, r K S_c], [Wp S_c G, Wp S_c]]`` (inputs ``v, d``; outputs ``z, Wp y``) is
    also analysed for the structure ``(1, 1, 2)``: robust performance ``||Wp S|| < 1`` iff mu <
    1.

    Parameters
    ----------
    G : control.StateSpace or MimoModel
    K : control.StateSpace
        Paper-sign controller.
    gain_range : (float, float)
    phase_rad : float
    weights : Weights, optional
        eq.-14 weights (only ``Wp`` is used).
    omega : array_like
    """
    c, r = gain_phase_cover(gain_range, phase_rad)
    Gss = _as_ss(G)
    st, _ = closed_loop_stable(loop(c * Gss, K, "input"))
    eye = np.eye(2)[None]

    def parts(w):
        Gw, Kw = freqresp(Gss, w), freqresp(control.ss(K), w)
        Sc = np.linalg.inv(eye - c * Gw @ Kw)
        return Gw, Kw, Sc

    def Mrs(w):
        Gw, Kw, Sc = parts(w)
        return r * Kw @ Sc @ Gw

    rs = mu_frequency(Mrs, omega)
    if not st:
        rs = MuResult(rs.omega, rs.upper, rs.lower, rs.blocks, math.inf, math.inf, math.nan)
    rp = None
    if weights is not None:
        wp = weights.wp()

        def Mrp(w):
            Gw, Kw, Sc = parts(w)
            p = np.asarray(wp(1j * np.asarray(w)), complex).reshape(-1)[:, None, None]
            top = np.concatenate([r * Kw @ Sc @ Gw, r * Kw @ Sc], axis=2)
            bot = np.concatenate([p * Sc @ Gw, p * Sc], axis=2)
            return np.concatenate([top, bot], axis=1)

        rp = mu_frequency(Mrp, omega, blocks=(1, 1, 2))
    return GainPhaseAnalysis((float(gain_range[0]), float(gain_range[1])), float(phase_rad),
                             c, r, st, rs, rp, balanced_alpha_for(gain_range, phase_rad))


# --------------------------------------------------------------------------------------------
# controller order reduction
# --------------------------------------------------------------------------------------------

@dataclass
class Reduction:
    """Balanced truncation of a paper-sign controller; ``table`` rows: order, gamma, stable."""

    K: control.StateSpace  #: reduced paper-sign controller
    order: int
    gamma: float  #: closed-loop ||.||_inf of the reduced controller (linfnorm)
    gamma_full: float  #: same for the full controller (recomputed)
    full_order: int
    tol: float
    hsv: np.ndarray
    table: list

    def to_json(self) -> dict:
        return {"order": self.order, "full_order": self.full_order, "gamma": self.gamma,
                "gamma_full": self.gamma_full, "tol": self.tol, "hsv": self.hsv.tolist(),
                "table": self.table}


def closed_loop_gamma(P: control.StateSpace, K: control.StateSpace) -> tuple[float, bool]:
    """(||F_l(P, K)||_inf by linfnorm, closed loop stable) of the paper-sign ``K`` on the
    generalized plant ``P`` (inf when unstable)."""
    cl = P.lft(-K)  # python-control's lft closes u = K_c y with K_c = -K (paper sign)
    p = cl.poles()
    stable = bool(p.size == 0 or np.all(p.real < 0))
    if not stable:
        return math.inf, False
    return float(control.linfnorm(cl)[0]), True


def balanced_truncation(K: control.StateSpace, order: int) -> control.StateSpace:
    """Square-root balanced truncation of a stable ``K`` to ``order`` states (D kept)."""
    K = control.ss(K)
    if np.any(K.poles().real >= 0):
        raise ValueError("balanced_truncation: K must be stable")
    return control.ss(control.balred(K, order, method="truncate"))


def reduce_controller(K: control.StateSpace, plant_or_P, weights: Weights | None = None,
                      tol: float = 0.01) -> Reduction:
    """Smallest balanced truncation of ``K`` whose closed-loop H-inf norm is within ``tol``.

    ``gamma(r) = ||F_l(P, K_r)||_inf`` by ``control.linfnorm`` on the generalized plant of
    :func:`controller.hinf.generalized_plant`; the order kept is the smallest with a stable
    ``K_r``, a stable closed loop and ``|gamma(r) - gamma| <= tol gamma``.

    Parameters
    ----------
    K : control.StateSpace
        Paper-sign controller (stable).
    plant_or_P : MimoModel, control.StateSpace
        The design plant ``G`` (2x2; then ``weights`` is required) or the generalized plant
        ``P`` (6 outputs, 4 inputs).
    weights : Weights, optional
    tol : float
        Relative tolerance on gamma.
    """
    if not tol > 0:
        raise ValueError(f"tol: must be > 0, got {tol!r}")
    if isinstance(plant_or_P, MimoModel) or control.ss(plant_or_P).ninputs == 2:
        if weights is None:
            raise ValueError("weights are required with a 2x2 plant")
        P = generalized_plant(_as_ss(plant_or_P), weights)
    else:
        P = control.ss(plant_or_P)
    K = control.ss(K)
    g_full, st = closed_loop_gamma(P, K)
    if not st:
        raise ValueError("the full controller does not stabilise P")
    hsv = np.asarray(control.hsvd(K), float)
    table = []
    chosen = None
    for r in range(1, K.nstates):
        Kr = balanced_truncation(K, r)
        k_stable = bool(np.all(Kr.poles().real < 0))
        g, cl_stable = closed_loop_gamma(P, Kr)
        ok = k_stable and cl_stable and abs(g - g_full) <= tol * g_full
        table.append({"order": r, "gamma": g, "relative_change": (g - g_full) / g_full,
                      "controller_stable": k_stable, "closed_loop_stable": cl_stable,
                      "within_tol": ok})
        if ok and chosen is None:
            chosen = (r, Kr, g)
    table.append({"order": K.nstates, "gamma": g_full, "relative_change": 0.0,
                  "controller_stable": True, "closed_loop_stable": True, "within_tol": True})
    if chosen is None:
        chosen = (K.nstates, K, g_full)
    r, Kr, g = chosen
    return Reduction(Kr, r, g, g_full, K.nstates, tol, hsv, table)


# --------------------------------------------------------------------------------------------
# everything for one controller
# --------------------------------------------------------------------------------------------

def analyse(models: list[MimoModel], K: control.StateSpace, weights: Weights,
            design_speed_kt: float = 60.0, omega=OMEGA, reduce: bool = True) -> dict:
    """Disk margins, mu (a) and (b) and the order reduction of one controller, JSON-ready."""
    m0 = [m for m in models if m.speed_kt == design_speed_kt][0]
    dm = disk_margins(m0, K, omega)
    spread = plant_spread(models, K, design_speed_kt, "input", omega)
    additive = plant_spread(models, K, design_speed_kt, "additive", omega)
    gp = gain_phase_robustness(m0, K, weights=weights, omega=omega)
    out = {"design_speed_kt": design_speed_kt, "controller_order": K.nstates,
           "disk_margins": {k: v.to_json() for k, v in dm.items()},
           "plant_spread": spread.to_json(),
           "plant_spread_additive": {k: v for k, v in additive.to_json().items()
                                     if k != "plants"},
           "gain_phase": gp.to_json()}
    if reduce:
        out["reduction"] = reduce_controller(K, m0, weights).to_json()
    return out
