r"""Higher-harmonic control with the quasi-static T-matrix (Johnson; Patt et al. 2005), MIMO.

Plant model
-----------
The 4/rev response is modelled as ``z = z0 + T u`` with ``z`` (m) the cos/sin 4/rev harmonics of
the controlled hub loads (N, N.m) and ``u`` (n) the flap harmonics (rad).  Two problems are used:

* ``fz`` (the paper's): ``z = (Fz_4c, Fz_4s)``, ``u = (eta_4c, eta_4s)``, 2 x 2;
* ``all`` (issue 15): ``z = (Fx_4c, Fx_4s, Fy_4c, Fy_4s, Fz_4c, Fz_4s, Mx_4c, Mx_4s, My_4c,
  My_4s)`` (:data:`OUTPUTS_ALL`), ``u = (eta_3c, eta_3s, eta_4c, eta_4s, eta_5c, eta_5s)``
  (:data:`INPUTS_ALL`), 10 x 6: for a four-blade rotor the fixed-frame 4/rev in-plane forces and
  hub moments come from the blades' 3/rev and 5/rev loads.

Every function accepts any (m, n); the 2 x 2 case gives exactly the numbers of the SISO code.

Vibration index and optimum
---------------------------
.. math::

    J = z^T Q z + u^T R u, \qquad
    J_\mathrm{vib} = \sum_k w_k (F_{kc}^2 + F_{ks}^2) = z^T Q z,\ Q = \mathrm{diag}(w_k, w_k),
    \qquad R = r I

The default weights :data:`DEFAULT_LOAD_WEIGHTS` make forces and moments comparable: forces in
N weigh 1, moments in N.m are divided by the rotor radius R = 5.5 m (weight 1/R^2): a moment
M equals a force M/R at the blade tip.  The optimum is :math:`u^* = -(T^TQT + R)^{-1}T^TQ z_0`.

Fixed-gain update (once per update period)
------------------------------------------
.. math::

    u_{k+1} = (1-\alpha) u_k + \alpha u^*_k, \qquad
    u^*_k = -(\hat T^TQ\hat T + R)^{-1}\hat T^TQ (z_k - \hat T u_k)

On ``z = z0 + T u`` the error obeys :math:`e_{k+1} = (I - \alpha G) e_k`,
:math:`G = (\hat T^TQ\hat T + R)^{-1}(\hat T^TQT + R)` (:func:`spectral_radius`).  With a phase
error :math:`\hat T = R(\phi) T` on every cos/sin output pair of a plant of complex (harmonic)
structure and r = 0, the eigenvalues of G are :math:`e^{\pm i\phi}`, so the update converges iff
:math:`|1 - \alpha e^{i\phi}| < 1 \iff \cos\phi > \alpha/2`: the classic 90 deg limit holds only
for a vanishing relaxation; alpha = 1 diverges beyond 60 deg, alpha = 0.5 beyond 75.5 deg.

After the update the command is limited (:func:`limit_amplitude`: the flap amplitude
:math:`A(u) = \sum_h \sqrt{u_{hc}^2 + u_{hs}^2}`, an upper bound of the flap deflection, at most
the flap limit, by scaling all harmonics down) and then, optionally, rate limited
(:func:`limit_rate`: :math:`A(u_{k+1} - u_k) \le \rho`, rad per update).  Both sets are convex and
contain u_k, so the rate-limited command respects the amplitude limit too.

Adaptive (RLS) T-matrix
-----------------------
:class:`RLS` identifies T from the increments :math:`\Delta z_k = T \Delta u_k + \nu_k` between
updates.  The plain recursive least squares (forgetting :math:`\lambda`, the original code) is

.. math::

    k = \frac{P\Delta u}{\lambda + \Delta u^TP\Delta u},\quad
    \hat T \leftarrow \hat T + (\Delta z - \hat T\Delta u) k^T,\quad
    P \leftarrow (P - k \Delta u^TP)/\lambda .

In closed loop it is fragile: once the loop has converged :math:`\Delta u` carries only the noise
fed back by the controller (and is correlated with it), P winds up as :math:`\lambda^{-k}` and a
noisy :math:`\Delta z` over a tiny :math:`\Delta u` moves :math:`\hat T` by
:math:`|\nu|/|\Delta u|`.  The robust variant (``normalisation`` :math:`\delta_0 > 0`) uses

* a normalised regressor :math:`\varphi = \Delta u/m`, :math:`y = \Delta z/m`,
  :math:`m^2 = \delta_0^2 + |\Delta u|^2`: the correction

  .. math:: \hat T \leftarrow \hat T + \frac{(\Delta z - \hat T\Delta u)\,\Delta u^T P}
            {\lambda(\delta_0^2 + |\Delta u|^2) + \Delta u^TP\Delta u}
            - \ell\,(\hat T - T_a)

  is scaled by :math:`1/(\delta_0^2 + |\Delta u|^2)`: an increment well below
  :math:`\delta_0` moves :math:`\hat T` in proportion to :math:`|\Delta u|` (P is dimensionless);
* leakage :math:`\ell` (per accepted update) against drift (sigma modification), towards an
  anchor: the initial :math:`T_0`, replaced by the estimate after every well-excited update
  (:math:`|\varphi|^2 \ge 1/2`, an increment of :math:`\delta_0` or more).  Leaking towards
  :math:`T_0` itself made a loop whose :math:`T_0` is more than 90 deg wrong burst: converge,
  forget what it learnt while the increments are tiny, diverge again;
* a bound on the covariance: :math:`P \leftarrow P\,p_{max}/\mathrm{tr}P` when
  :math:`\mathrm{tr}P > p_{max}` (no wind-up), and P, :math:`\hat T` change only on an accepted
  update;
* an excitation check (dead zone): no update when :math:`|\hat T\Delta u| < \kappa\,\sigma
  \sqrt{2m}` (``noise`` :math:`\sigma` the RMS measurement noise per harmonic component, N; the
  increment's noise has RMS norm :math:`\sigma\sqrt{2m}`), i.e. when the predicted response is
  below the noise of the increment.

With ``normalisation = 0``, ``leakage = 0``, ``p_max = 0`` and ``noise = 0`` it is the plain
algorithm, bit for bit.  Plain numpy (bundled into the HHC FMU as a single module).
"""

from __future__ import annotations

import math

import numpy as np

#: Hub-load channels of the MIMO problem (issue 15).
LOAD_CHANNELS = ("Fx", "Fy", "Fz", "Mx", "My")
#: Rotor radius used by the default weights [m] (fmu_rotor.params.RotorParams.R_m).
ROTOR_RADIUS_M = 5.5
#: Default vibration-index weights per channel: forces (N) 1, moments (N.m) 1/R^2 (1/N^2 and
#: 1/(N.m)^2); Fz is the eq.-10 force.
DEFAULT_LOAD_WEIGHTS = {"Fx": 1.0, "Fy": 1.0, "Fz": 1.0,
                        "Mx": 1.0 / ROTOR_RADIUS_M ** 2, "My": 1.0 / ROTOR_RADIUS_M ** 2}
#: Output order of the 10 x 6 problem.
OUTPUTS_ALL = tuple(f"{c}_4{p}" for c in LOAD_CHANNELS for p in "cs")
#: Input order of the 10 x 6 problem.
INPUTS_ALL = tuple(f"eta_{h}{p}" for h in (3, 4, 5) for p in "cs")
#: Output and input order of the paper's 2 x 2 problem.
OUTPUTS_FZ = ("Fz_4c", "Fz_4s")
INPUTS_FZ = ("eta_4c", "eta_4s")


# ---------------------------------------------------------------------- plant and weights
def t_matrix(model) -> np.ndarray:
    """T = DC gain of an identified model (N/rad or N.m/rad): T[i, j] = G_ij(0).

    ``model.elements`` is a list of rows of elements with a ``dc_gain`` (2 x 2 for the paper's
    problem, any m x n otherwise).
    """
    rows = model.elements
    return np.array([[rows[i][j].dc_gain for j in range(len(rows[i]))]
                     for i in range(len(rows))])


def weight_matrix(weights=None, channels=LOAD_CHANNELS) -> np.ndarray:
    """Q = diag(w_k, w_k) over the cos/sin pairs of ``channels``.

    ``weights``: a mapping channel -> weight (missing channels take
    :data:`DEFAULT_LOAD_WEIGHTS`), or a sequence of one weight per channel; None: the defaults.
    """
    if weights is None:
        weights = DEFAULT_LOAD_WEIGHTS
    if hasattr(weights, "keys"):
        unknown = set(weights) - set(DEFAULT_LOAD_WEIGHTS)
        if unknown:
            raise KeyError(f"unknown load channels {sorted(unknown)}; known: {LOAD_CHANNELS}")
        w = [float(weights.get(c, DEFAULT_LOAD_WEIGHTS[c])) for c in channels]
    else:
        w = [float(x) for x in weights]
        if len(w) != len(channels):
            raise ValueError(f"{len(w)} weights for {len(channels)} channels")
    if not all(math.isfinite(x) and x >= 0.0 for x in w):
        raise ValueError(f"weights must be finite and >= 0, got {w}")
    return np.diag(np.repeat(w, 2))


def vibration_index(z, weights=None, channels=LOAD_CHANNELS) -> float:
    """J = sum_k w_k (F_kc^2 + F_ks^2) of the 4/rev harmonics ``z`` (ordered as ``channels``,
    cos then sin: :data:`OUTPUTS_ALL` for the defaults); ``weights`` as :func:`weight_matrix`."""
    z = np.asarray(z, float)
    if z.shape != (2 * len(channels),):
        raise ValueError(f"z has shape {z.shape}, expected ({2 * len(channels)},) for "
                         f"channels {tuple(channels)}")
    return float(z @ weight_matrix(weights, channels) @ z)


def rotate_pairs(T, phi: float) -> np.ndarray:
    """R(phi) applied to every cos/sin output pair (rows 2i, 2i+1) of T: a phase error phi."""
    T = np.asarray(T, float)
    if T.shape[0] % 2:
        raise ValueError("T needs an even number of rows (cos/sin pairs)")
    c, s = math.cos(phi), math.sin(phi)
    rot = np.array([[c, -s], [s, c]])
    return np.kron(np.eye(T.shape[0] // 2), rot) @ T


# ---------------------------------------------------------------------- the update
def gain(T: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """(T'QT + R)^-1 T'Q (n x m)."""
    T = np.asarray(T, float)
    return np.linalg.solve(T.T @ Q @ T + R, T.T @ Q)


def optimum(T, Q, R, z0) -> np.ndarray:
    """Quasi-static optimum u* = -(T'QT + R)^-1 T'Q z0 (weighted least squares)."""
    return -gain(T, Q, R) @ np.asarray(z0, float)


def update(u, z, T_hat, Q, R, alpha: float) -> np.ndarray:
    """One relaxed HHC update from the measured z at the held u."""
    u = np.asarray(u, float)
    u_star = -gain(T_hat, Q, R) @ (np.asarray(z, float) - np.asarray(T_hat, float) @ u)
    return (1.0 - alpha) * u + alpha * u_star


def spectral_radius(T_true, T_hat, Q, R, alpha: float) -> float:
    """Convergence of the update on z = z0 + T u: spectral radius of
    I - alpha (T_hat'QT_hat + R)^-1 (T_hat'Q T + R); < 1 converges."""
    T_true, T_hat = np.asarray(T_true, float), np.asarray(T_hat, float)
    G = np.linalg.solve(T_hat.T @ Q @ T_hat + R, T_hat.T @ Q @ T_true + R)
    return float(np.max(np.abs(np.linalg.eigvals(np.eye(G.shape[0]) - alpha * G))))


def flap_amplitude(u) -> float:
    """A(u) = sum over the harmonics of sqrt(u_c^2 + u_s^2) (u in cos/sin pairs), rad: the
    largest flap deflection the harmonics can add up to."""
    u = np.asarray(u, float)
    return float(sum(math.hypot(u[i], u[i + 1]) for i in range(0, len(u), 2)))


def limit_amplitude(u, limit: float) -> tuple[np.ndarray, bool, float]:
    """Scale ``u`` down so that :func:`flap_amplitude` <= ``limit``; (u, limited?, amplitude
    before limiting)."""
    u = np.array(u, float)
    amp = flap_amplitude(u)
    if amp > limit:
        u *= limit / amp
        return u, True, amp
    return u, False, amp


def limit_rate(u_new, u_old, rate: float) -> tuple[np.ndarray, bool]:
    """Limit the change per update: A(u_new - u_old) <= ``rate`` (rad per update; <= 0 or
    inf: no limit), by scaling the change down; (u, limited?)."""
    u_new = np.array(u_new, float)
    if not (rate > 0.0 and math.isfinite(rate)):
        return u_new, False
    u_old = np.asarray(u_old, float)
    du = u_new - u_old
    a = flap_amplitude(du)
    if a > rate:
        return u_old + du * (rate / a), True
    return u_new, False


# ---------------------------------------------------------------------- resources
def tmatrix_document(T2x2, T_all=None, outputs=OUTPUTS_ALL, inputs=INPUTS_ALL,
                     **meta) -> dict:
    """The HHC FMU's resource ``hhcctrl_tmatrix.json`` as a dict.

    Parameters
    ----------
    T2x2 : (2, 2) array
        T of the paper's problem (Fz_4c, Fz_4s) x (eta_4c, eta_4s), N/rad.
    T_all : (m, n) array, optional
        T of the multi-load problem, rows named by ``outputs``, columns by ``inputs`` (the FMU
        picks :data:`OUTPUTS_ALL` x :data:`INPUTS_ALL` by name; extra rows are ignored).
    outputs, inputs : sequences of str
    **meta
        Extra keys (e.g. ``design_speed_kt``, ``source``).
    """
    T2 = np.asarray(T2x2, float)
    if T2.shape != (2, 2) or not np.all(np.isfinite(T2)):
        raise ValueError(f"T2x2 must be a finite 2 x 2 array, got shape {T2.shape}")
    doc = {"T": T2.tolist(), "units": "N/rad"}
    if T_all is not None:
        Ta = np.asarray(T_all, float)
        outputs, inputs = [str(x) for x in outputs], [str(x) for x in inputs]
        if Ta.shape != (len(outputs), len(inputs)) or not np.all(np.isfinite(Ta)):
            raise ValueError(f"T_all must be finite with shape ({len(outputs)}, {len(inputs)}) "
                             f"(outputs x inputs), got {Ta.shape}")
        if len(set(outputs)) != len(outputs) or len(set(inputs)) != len(inputs):
            raise ValueError("outputs and inputs must be unique names")
        doc.update({"T_all": Ta.tolist(), "outputs": outputs, "inputs": inputs,
                    "units_all": "N/rad (forces), N.m/rad (moments)"})
    doc.update(meta)
    return doc


def select_tmatrix(doc: dict, outputs=OUTPUTS_ALL, inputs=INPUTS_ALL) -> np.ndarray:
    """T_all of a :func:`tmatrix_document` with rows ``outputs`` and columns ``inputs`` (by
    name); raises ValueError with the reason when it is absent or incomplete."""
    if not doc or "T_all" not in doc:
        raise ValueError("the T-matrix resource has no 'T_all' (the multi-load T-matrix): "
                         "build the HHC FMU from an identified multi-load plant")
    Ta = np.asarray(doc["T_all"], float)
    outs, ins = list(doc.get("outputs", ())), list(doc.get("inputs", ()))
    if Ta.ndim != 2 or Ta.shape != (len(outs), len(ins)):
        raise ValueError(f"T_all has shape {Ta.shape} but {len(outs)} outputs x {len(ins)} "
                         "inputs are named")
    missing = [n for n in outputs if n not in outs] + [n for n in inputs if n not in ins]
    if missing:
        raise ValueError(f"T_all lacks {missing}")
    T = Ta[np.ix_([outs.index(n) for n in outputs], [ins.index(n) for n in inputs])]
    if not np.all(np.isfinite(T)):
        raise ValueError("T_all has non-finite elements")
    return T


# ---------------------------------------------------------------------- RLS
#: |phi|^2 of an update whose estimate becomes the leakage target (normalised RLS)
ANCHOR_EXCITATION = 0.5


class RLS:
    """Recursive least squares estimate of T (m x n) from increments dz = T du.

    Parameters
    ----------
    T0 : (m, n) array
        Initial estimate (and the first leakage target, see ``anchor``).
    forgetting : float
        lambda in (0, 1].
    p0 : float
        Initial covariance P = p0 I (1/rad^2 for the plain algorithm, dimensionless when
        normalised; capped by ``p_max``).
    normalisation : float
        delta_0 [rad]: normalised regressor du / sqrt(delta_0^2 + |du|^2); 0: plain.
    leakage : float
        l in [0, 1): T <- ... - l (T - T0) per accepted update.
    p_max : float
        Bound of trace(P) (0: none).
    noise : float
        RMS measurement noise per harmonic component [N] of the dead zone (0: none).
    excitation : float
        kappa of the dead zone: update only when |T_hat du| >= kappa noise sqrt(2 m).

    See the module docstring for the equations.  ``accepted`` and ``skipped`` count the
    updates.
    """

    def __init__(self, T0, forgetting: float = 0.98, p0: float = 1e6, *,
                 normalisation: float = 0.0, leakage: float = 0.0, p_max: float = 0.0,
                 noise: float = 0.0, excitation: float = 1.0):
        self.T = np.array(T0, float)
        self.T0 = self.T.copy()
        #: the leakage target: T0, then each estimate made from a well-excited update
        self.anchor = self.T.copy()
        n = self.T.shape[1]
        self.lam = float(forgetting)
        self.delta0 = float(normalisation)
        self.leak = float(leakage)
        self.p_max = float(p_max)
        self.noise = float(noise)
        self.kappa = float(excitation)
        if not 0.0 < self.lam <= 1.0:
            raise ValueError(f"forgetting must be in (0, 1], got {forgetting!r}")
        if not 0.0 <= self.leak < 1.0:
            raise ValueError(f"leakage must be in [0, 1), got {leakage!r}")
        for name, v in (("normalisation", self.delta0), ("p_max", self.p_max),
                        ("noise", self.noise), ("excitation", self.kappa), ("p0", p0)):
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        p = float(p0)
        if self.p_max > 0.0:
            p = min(p, self.p_max / n)
        self.P = np.eye(n) * p
        self.accepted = 0
        self.skipped = 0

    def update(self, du, dz) -> np.ndarray:
        du = np.asarray(du, float)
        dz = np.asarray(dz, float)
        if np.linalg.norm(du) < 1e-12:
            self.skipped += 1
            return self.T
        if self.noise > 0.0 and (np.linalg.norm(self.T @ du)
                                 < self.kappa * self.noise * math.sqrt(2.0 * dz.size)):
            self.skipped += 1
            return self.T
        if self.delta0 > 0.0:
            m = math.sqrt(self.delta0 ** 2 + float(du @ du))
            phi, y = du / m, dz / m
        else:
            phi, y = du, dz
        Pu = self.P @ phi
        k = Pu / (self.lam + phi @ Pu)
        err = y - self.T @ phi
        if self.leak > 0.0:
            self.T = self.T + np.outer(err, k) - self.leak * (self.T - self.anchor)
            if self.delta0 > 0.0 and float(phi @ phi) >= ANCHOR_EXCITATION:
                # learnt from an increment well above delta_0: keep it (a converged loop,
                # whose increments are tiny, no longer leaks back to a T0 that may be wrong)
                self.anchor = self.T.copy()
        else:
            self.T = self.T + np.outer(err, k)
        self.P = (self.P - np.outer(k, Pu)) / self.lam
        if self.p_max > 0.0:
            self.P = 0.5 * (self.P + self.P.T)
            tr = float(np.trace(self.P))
            if tr > self.p_max:
                self.P *= self.p_max / tr
        self.accepted += 1
        return self.T
