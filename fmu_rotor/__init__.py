"""Physics core of the EC-145 ATEF rotor (plain numpy/scipy/numba; no FMI imports)."""

from .params import N_BLADES, RotorParams

__all__ = ["N_BLADES", "RotorParams"]
