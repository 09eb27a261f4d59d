"""Rotor parameter set: the single source of truth for the EC-145 ATEF rotor.

Every value is SI (lengths in m, masses in kg, angles in rad, rates in rad/s).
Table 1 of the paper gives most values; the ones it lacks are documented defaults,
each with its source or reasoning in the field docstring (``RotorParams.describe()``
lists them).  The numerical kernels receive the values as a float array packed in
the field order of :class:`RotorParams` (``RotorParams.as_array``), so the order is
defined in one place only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

#: Number of blades.  The model, the harmonic analysis and the kernels assume four.
N_BLADES = 4


def _f(default: float, doc: str, *, unit: str, positive: bool = False, nonneg: bool = False,
       table1: bool = True):
    return field(default=default, metadata={"doc": doc, "unit": unit, "positive": positive,
                                            "nonneg": nonneg, "table1": table1})


@dataclass(frozen=True)
class RotorParams:
    """Parameters of the four-blade EC-145 hingeless rotor with ATEF (paper Table 1).

    All attributes are SI; ``describe()`` gives a table with units and sources.
    Construction validates every value and raises :class:`ValueError` naming the field.
    """

    R_m: float = _f(5.5, "rotor radius", unit="m", positive=True)
    R1_m: float = _f(0.718 * 5.5, "inboard end of the trailing-edge flap (0.718 R)", unit="m",
                     positive=True)
    R2_m: float = _f(0.827 * 5.5, "outboard end of the trailing-edge flap (0.827 R)", unit="m",
                     positive=True)
    e_beta_m: float = _f(0.65, "flap hinge offset e_beta", unit="m", nonneg=True)
    e_zeta_m: float = _f(0.8, "lag hinge offset e_zeta", unit="m", nonneg=True)
    e_theta_m: float = _f(0.8, "pitch bearing offset e_theta", unit="m", nonneg=True)
    e_air_m: float = _f(0.8, "root cut-out: start of the aerodynamic span e_air", unit="m",
                        nonneg=True)
    y_c_m: float = _f(0.4 * 5.5, "radial position of the blade centre of mass (0.4 R)", unit="m",
                      positive=True)
    x_c_m: float = _f(-0.038, "chordwise offset of the centre of mass from the pitch axis "
                      "(x positive towards the trailing edge: negative = ahead of the axis)",
                      unit="m")
    x_aero_m: float = _f(-0.03, "chordwise offset of the aerodynamic centre from the pitch "
                         "axis (x positive aft)", unit="m")
    chord_m: float = _f(0.325, "blade chord c", unit="m", positive=True)
    flap_chord_m: float = _f(0.05, "trailing-edge flap chord c_f", unit="m", positive=True)
    h_hub_m: float = _f(1.5, "height of the rotor hub above the fuselage centre of mass "
                        "(Table 1 h; not used by the isolated-rotor model)", unit="m", nonneg=True)
    k_zeta: float = _f(4.0, "Table 1 k_zeta, a factor of the paper's eq. (8); kept for "
                       "reference, the hub loads here come from exact Newton-Euler root loads",
                       unit="-", nonneg=True)
    k_beta: float = _f(1.0, "Table 1 k_beta, a factor of the paper's eq. (9); kept for "
                       "reference, not used", unit="-", nonneg=True)
    g_m_s2: float = _f(9.81, "gravitational acceleration (weight for trim only; the blade "
                       "equations neglect gravity, as the paper's do)", unit="m/s^2", positive=True)
    m_blade_kg: float = _f(37.0, "blade mass m", unit="kg", positive=True)
    M_h_kg: float = _f(3000.0, "helicopter (fuselage) mass M_h: trimmed thrust = M_h g", unit="kg",
                       positive=True)
    K_beta_Nm_rad: float = _f(20000.0, "flap hinge spring K_beta", unit="N m/rad", nonneg=True)
    C_beta_Nms_rad: float = _f(0.0, "flap hinge damper C_beta", unit="N m s/rad", nonneg=True)
    K_zeta_Nm_rad: float = _f(13000.0, "lag hinge spring K_zeta", unit="N m/rad", nonneg=True)
    C_zeta_Nms_rad: float = _f(280.0, "lag hinge damper C_zeta", unit="N m s/rad", nonneg=True)
    K_theta_Nm_rad: float = _f(5000.0, "pitch (torsion) spring K_theta between pitch link and "
                               "blade", unit="N m/rad", nonneg=True)
    C_theta_Nms_rad: float = _f(4.75, "pitch damper C_theta", unit="N m s/rad", nonneg=True)
    I_b_kgm2: float = _f(71.0, "blade moment of inertia about its centre of mass, chordwise (x) "
                         "and normal (z) axes", unit="kg m^2", positive=True)
    I_theta_kgm2: float = _f(0.25, "blade torsional (spanwise, y) moment of inertia about its "
                             "centre of mass", unit="kg m^2", positive=True)
    omega_rad_s: float = _f(2.0 * math.pi * 6.39, "rotor speed Omega (Table 1: 6.39 Hz)",
                            unit="rad/s", positive=True)
    rho_kg_m3: float = _f(1.225, "air density", unit="kg/m^3", positive=True)
    lift_slope_rad: float = _f(5.73, "section lift-curve slope a", unit="1/rad", positive=True)
    Cd0: float = _f(0.0079, "profile drag, constant term", unit="-", nonneg=True)
    Cd2: float = _f(0.4, "profile drag, quadratic term: Cd = Cd0 + Cd2 alpha^2", unit="1/rad^2",
                    nonneg=True)
    Cm0: float = _f(-0.02, "section pitching moment about the aerodynamic centre", unit="-")
    precone_rad: float = _f(
        math.radians(2.5),
        "precone beta_p of the flap spring K_beta (beta - beta_p). Not in Table 1; the "
        "paper's eq. (2) has the K_beta beta_p term. 2.5 deg is the BO-105/BK-117 family "
        "hub precone on which the EC-145 hub is based.", unit="rad", table1=False)
    twist_rad: float = _f(
        0.0,
        "linear blade twist, root-to-tip change of section pitch (zero at 0.75 R). Not in "
        "Table 1; zero because the paper's closed-form integrals (5)-(7) are those of an "
        "untwisted blade. Modelled to first order in the twist angle.", unit="rad",
        table1=False)
    flat_plate_area_m2: float = _f(
        1.4,
        "fuselage equivalent flat-plate drag area f, D = rho V^2 f / 2, for propulsive "
        "trim. Not in Table 1; 1.4 m^2 is 0.015 of the disc area, the typical value for a "
        "3-4 t twin-engine utility helicopter (Leishman, Principles of Helicopter "
        "Aerodynamics, ch. 5; Prouty).", unit="m^2", nonneg=True, table1=False)

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                raise ValueError(f"{f.name}: must be a real number, got {v!r}")
            if not math.isfinite(v):
                raise ValueError(f"{f.name}: must be finite, got {v!r}")
            if f.metadata["positive"] and not v > 0.0:
                raise ValueError(f"{f.name}: must be > 0 {f.metadata['unit']}, got {v!r}")
            if f.metadata["nonneg"] and v < 0.0:
                raise ValueError(f"{f.name}: must be >= 0 {f.metadata['unit']}, got {v!r}")
        order = [("e_air_m", self.e_air_m), ("R1_m", self.R1_m), ("R2_m", self.R2_m),
                 ("R_m", self.R_m)]
        for (na, a), (nb, b) in zip(order, order[1:]):
            if not a < b:
                raise ValueError(f"{nb}: must exceed {na} ({b!r} <= {a!r})")
        for name in ("e_beta_m", "e_zeta_m", "e_theta_m", "y_c_m"):
            if getattr(self, name) >= self.R_m:
                raise ValueError(f"{name}: must be inside the rotor radius R_m={self.R_m}")
        if not self.e_beta_m <= self.e_zeta_m <= self.e_theta_m:
            raise ValueError("e_zeta_m: the kinematic chain is flap hinge -> lag hinge -> pitch "
                             "bearing, so e_beta_m <= e_zeta_m <= e_theta_m is required")
        if not self.flap_chord_m < self.chord_m:
            raise ValueError("flap_chord_m: must be smaller than chord_m")
        if abs(self.twist_rad) > math.radians(20):
            raise ValueError("twist_rad: the first-order twist model is limited to "
                             "|twist| <= 20 deg")

    # ----------------------------------------------------------------- derived
    @property
    def tip_speed_m_s(self) -> float:
        """Blade tip speed Omega R in m/s."""
        return self.omega_rad_s * self.R_m

    @property
    def disc_area_m2(self) -> float:
        """Rotor disc area pi R^2 in m^2."""
        return math.pi * self.R_m**2

    @property
    def solidity(self) -> float:
        """Rotor solidity sigma = N c / (pi R)."""
        return N_BLADES * self.chord_m / (math.pi * self.R_m)

    @property
    def weight_N(self) -> float:
        """Helicopter weight M_h g in N: the trimmed mean thrust."""
        return self.M_h_kg * self.g_m_s2

    @property
    def period_s(self) -> float:
        """Duration of one revolution in s."""
        return 2.0 * math.pi / self.omega_rad_s

    def as_array(self):
        """Values packed in field order (the layout the numerical kernels read)."""
        import numpy as np

        return np.array([float(getattr(self, f.name)) for f in fields(self)], dtype=np.float64)

    @classmethod
    def describe(cls) -> list[dict]:
        """One row per parameter: name, default, unit, description and whether Table 1 gives it."""
        return [{"name": f.name, "default": f.default, "unit": f.metadata["unit"],
                 "doc": f.metadata["doc"], "table1": f.metadata["table1"]} for f in fields(cls)]


#: Index of every parameter in :meth:`RotorParams.as_array` (kernels use these).
PARAM_INDEX = {f.name: i for i, f in enumerate(fields(RotorParams))}
