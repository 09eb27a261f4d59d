"""Identification of the 2x2 4/rev models from step experiments (paper Section 3).

Pure numpy/scipy: the experiments come in as arrays (``StepRecord``); ``cosim.experiments``
produces them from the rotor FMU.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from .identification import MimoModel, TFFit, default_starts, fit_tf4, pole_parameters

INPUTS = ("eta_4c", "eta_4s")
OUTPUTS = ("Fz_4c", "Fz_4s")


@dataclass
class StepRecord:
    """Step experiments at one speed: ``y[input][output]`` unbiased (N), ``u`` input (rad)."""

    speed_kt: float
    time: np.ndarray
    u: np.ndarray
    y: dict
    amplitude_rad: float
    t_step: float
    sample_time: float


def identify(records: list[StepRecord], progress=None) -> list[MimoModel]:
    """Fit the four elements at every speed; warm-starts from the previous fits.

    Element [row][col] maps input ``INPUTS[col]`` to output ``OUTPUTS[row]``.
    """
    models = []
    previous: list[tuple] = []
    for rec in records:
        Ts = rec.sample_time
        w_bounds = (2 * math.pi / (rec.time[-1] - rec.t_step), math.pi / (2 * Ts))
        elements: list[list[TFFit | None]] = [[None, None], [None, None]]
        # largest response first: its poles warm-start the other three
        order = sorted(((i, j) for i in range(2) for j in range(2)),
                       key=lambda ij: -np.ptp(rec.y[INPUTS[ij[1]]][OUTPUTS[ij[0]]]))
        for n, (i, j) in enumerate(order):
            y = rec.y[INPUTS[j]][OUTPUTS[i]]
            starts = list(previous[-2:]) + (default_starts(w_bounds) if n == 0 else [])
            if not starts:
                starts = default_starts(w_bounds)
            fit = fit_tf4(rec.u, y, Ts, w_bounds=w_bounds, starts=starts)
            elements[i][j] = fit
            previous.append(pole_parameters(fit.den))
            if progress is not None:
                progress(rec.speed_kt, i, j, fit)
        models.append(MimoModel(rec.speed_kt, elements))
    return models


def plants_json(models: list[MimoModel], records: list[StepRecord]) -> dict:
    """The ``build/plants.json`` document."""
    out = {"description": "2x2 continuous-time models from flap harmonics (eta_4c, eta_4s; rad) "
                          "to unbiased 4/rev vertical hub force harmonics (Fz_4c, Fz_4s; N), "
                          "identified by output-error fits with 4 poles and 3 zeros. num/den in "
                          "descending powers of s; gains in N/rad.",
           "inputs": list(INPUTS), "outputs": list(OUTPUTS), "conditions": []}
    for m, rec in zip(models, records):
        wb, pk = m.bandwidth(), m.peak()
        cond = {"speed_kt": m.speed_kt, "bandwidth_rad_s": wb,
                "peak_rad_s": pk[0], "peak_N_per_rad": pk[1],
                "data": {"step_rad": rec.amplitude_rad, "step_time_s": rec.t_step,
                         "record_length_s": float(rec.time[-1]),
                         "sample_time_s": rec.sample_time, "samples": int(rec.time.size),
                         "source": "rotor FMU through fmpy, trimmed start, one input at a "
                                   "time, outputs unbiased by their trimmed values"},
                "elements": []}
        for i in range(2):
            for j in range(2):
                e = m.elements[i][j]
                d = {"row": i, "col": j, "input": INPUTS[j], "output": OUTPUTS[i]}
                d.update(e.to_json())
                y = rec.y[INPUTS[j]][OUTPUTS[i]]
                d["final_value_N"] = float(y[-1])
                cond["elements"].append(d)
        out["conditions"].append(cond)
    return out


def load_models(path) -> list[MimoModel]:
    """Models from a ``plants.json`` file (fit values kept; no data)."""
    data = json.loads(open(path).read())
    models = []
    for c in data["conditions"]:
        el = [[None, None], [None, None]]
        for e in c["elements"]:
            el[e["row"]][e["col"]] = TFFit(np.array(e["num"]), np.array(e["den"]),
                                           e["fit_percent"], y_hat=np.array([]))
        models.append(MimoModel(c["speed_kt"], el))
    return models
