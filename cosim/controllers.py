"""The controllers ``obc run --controller``, ``obc robustness`` and ``obc compare`` choose from.

One table: each name maps to the build artefact of its FMU (:data:`cosim.pipeline.GRAPH`), a
label for tables and figures, and the FMU start values that select its variant (the fixed and
the adaptive HHC are one FMU).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class ControllerChoice:
    """One selectable controller.

    Attributes
    ----------
    name : str
        ``hinf``, ``hinf-tuned``, ``hhc`` or ``hhc-rls``.
    artefact : str
        Its FMU's key in the build graph.
    label : str
        Human name.
    params : dict
        FMU start values of this variant.
    """

    name: str
    artefact: str
    label: str
    params: dict = field(default_factory=dict)


CONTROLLERS = {c.name: c for c in (
    ControllerChoice("hinf", "hinf_fmu", "H-infinity (paper weights)"),
    ControllerChoice("hinf-tuned", "hinf_tuned_fmu", "H-infinity (tuned weights)"),
    ControllerChoice("hhc", "hhc_fmu", "HHC (fixed T)", {"t_estimation": 0}),
    # the robust RLS (normalised, leaky, bounded covariance: the FMU's defaults) with a flap
    # rate limit of 0.05 deg per update against the first updates of a wrong T estimate
    ControllerChoice("hhc-rls", "hhc_fmu", "HHC (RLS T)",
                     {"t_estimation": 1, "rate_limit": math.radians(0.05)}),
)}


def choice(name: str) -> ControllerChoice:
    """The controller called ``name`` (ValueError listing the names otherwise)."""
    try:
        return CONTROLLERS[name]
    except KeyError:
        raise ValueError(f"controller: must be one of {', '.join(CONTROLLERS)}, "
                         f"got {name!r}") from None
