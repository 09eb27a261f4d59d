"""Theodorsen's quasi-steady trailing-edge-flap constants (NACA Report 496).

Notation of the report: semichord ``b = c/2``, flap hinge at ``c_h = 1 - 2 E`` semichords
aft of mid-chord, ``E = c_f / c``.  Only the constants the rotor model uses are exposed,
plus the steady coefficients per radian of flap deflection (trailing edge down positive).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class FlapConstants:
    """Theodorsen constants for one flap-to-chord ratio.

    Attributes
    ----------
    c_h : float
        Hinge position in semichords aft of mid-chord.
    T1, T4, T5, T10, T11, T12 : float
        Theodorsen's functions of ``c_h``.
    """

    c_h: float
    T1: float
    T4: float
    T5: float
    T10: float
    T11: float
    T12: float

    @property
    def dCl_ddelta(self) -> float:
        """Steady lift per flap angle, 2 T10 per rad (thin-airfoil, 2 pi basis)."""
        return 2.0 * self.T10

    @property
    def dCm_c4_ddelta(self) -> float:
        """Steady quarter-chord pitching moment per flap angle, -(T4 + T10)/2 per rad."""
        return -(self.T4 + self.T10) / 2.0

    @property
    def dCh_ddelta(self) -> float:
        """Steady hinge moment per flap angle (normalised by rho U^2 c^2 / 2), per rad."""
        return -(self.T5 - self.T4 * self.T10 + self.T12 * self.T10) / (2.0 * math.pi)


def flap_constants(flap_chord_ratio: float) -> FlapConstants:
    """Theodorsen constants for a plain trailing-edge flap.

    Parameters
    ----------
    flap_chord_ratio : float
        ``E = c_f / c``, strictly between 0 and 1.

    Returns
    -------
    FlapConstants
    """
    E = float(flap_chord_ratio)
    if not 0.0 < E < 1.0:
        raise ValueError(f"flap_chord_ratio: must be in (0, 1), got {flap_chord_ratio!r}")
    c = 1.0 - 2.0 * E
    phi = math.acos(c)
    s = math.sqrt(1.0 - c * c)
    T1 = -s * (2.0 + c * c) / 3.0 + c * phi
    T4 = -phi + c * s
    T5 = -(1.0 - c * c) - phi * phi + 2.0 * c * s * phi
    T10 = s + phi
    T11 = phi * (1.0 - 2.0 * c) + s * (2.0 - c)
    T12 = s * (2.0 + c) - phi * (2.0 * c + 1.0)
    return FlapConstants(c, T1, T4, T5, T10, T11, T12)
