"""Identification of the 4/rev models from step experiments (paper Section 3).

The paper's 2x2 plant (eta_4c, eta_4s -> Fz_4c, Fz_4s; one 4-pole fit per element,
:func:`identify`) and the all-loads 10x6 plant (``MIMO_INPUTS`` -> ``MIMO_OUTPUTS``; one common
4-pole denominator per input column, :func:`identify_mimo`), stored in the same plants.json
document (top level: the 2x2; key ``mimo``: the 10x6).

Pure numpy/scipy: the experiments come in as arrays (``StepRecord``); ``cosim.sim.experiments``
produces them from the rotor FMU.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from .blas import single_threaded
from .hhc import INPUTS_ALL, INPUTS_FZ, OUTPUTS_ALL, OUTPUTS_FZ  # the channel orders
from .identification import (
    ColumnFit,
    MimoModel,
    TFFit,
    default_starts,
    fit_column,
    fit_tf4,
    pole_parameters,
    realise,
    t_matrix,
)

INPUTS = INPUTS_FZ
OUTPUTS = OUTPUTS_FZ
#: Inputs of the all-loads plant: flap harmonics 3, 4, 5/rev (rad).
MIMO_INPUTS = INPUTS_ALL
#: Outputs of the all-loads plant: 4/rev cos/sin of Fx, Fy, Fz (eq. 10), Mx, My (N, N.m).
MIMO_OUTPUTS = OUTPUTS_ALL


@dataclass
class StepRecord:
    """Step experiments at one speed: ``y[input][output]`` unbiased (N or N.m), ``u`` the
    step applied to each input in turn (rad)."""

    speed_kt: float
    time: np.ndarray
    u: np.ndarray
    y: dict
    amplitude_rad: float
    t_step: float
    sample_time: float
    #: the trimmed values of the outputs (N or N.m), when the experiment recorded them
    baseline: dict | None = None
    #: the vertical-force metric of ``Fz_4c``/``Fz_4s`` (``eq10`` or ``hub``), when known
    metric: str | None = None


@single_threaded
def identify(records: list[StepRecord], progress=None, n_poles: int = 4,
             window: int = 0) -> list[MimoModel]:
    """Fit the four elements at every speed; warm-starts from the previous fits.

    Element [row][col] maps input ``INPUTS[col]`` to output ``OUTPUTS[row]``.  The default
    is the paper's form, 4 poles and 3 zeros (MATLAB ``tfest(data, 4)``); other ``n_poles``
    or a ``window`` (the samples of the harmonic analysis' one-revolution window) fit each
    element by :func:`controller.highorder.fit_tf`.
    """
    if (n_poles, window) != (4, 0):
        return _identify_high_order(records, progress, n_poles, window)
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


def _identify_high_order(records, progress, n_poles: int, window: int) -> list[MimoModel]:
    from .highorder import fit_tf

    models = []
    for rec in records:
        Ts = rec.sample_time
        w_bounds = (2 * math.pi / (rec.time[-1] - rec.t_step), math.pi / (2 * Ts))
        elements = [[None, None], [None, None]]
        for i in range(2):
            for j in range(2):
                fit = fit_tf(rec.u, rec.y[INPUTS[j]][OUTPUTS[i]], Ts, n_poles=n_poles,
                             window=window, w_bounds=w_bounds)
                elements[i][j] = fit
                if progress is not None:
                    progress(rec.speed_kt, i, j, fit)
        models.append(MimoModel(rec.speed_kt, elements))
    return models


def _data(rec: StepRecord) -> dict:
    return {"step_rad": rec.amplitude_rad, "step_time_s": rec.t_step,
            "record_length_s": float(rec.time[-1]),
            "sample_time_s": rec.sample_time, "samples": int(rec.time.size),
            "source": "rotor FMU through fmpy, trimmed start, one input at a "
                      "time, outputs unbiased by their trimmed values"}


def plants_json(models: list[MimoModel], records: list[StepRecord]) -> dict:
    """The ``build/plants.json`` document."""
    out = {"description": "2x2 continuous-time models from flap harmonics (eta_4c, eta_4s; rad) "
                          "to unbiased 4/rev vertical hub force harmonics (Fz_4c, Fz_4s; N), "
                          "identified by output-error fits with 4 poles and 3 zeros. num/den in "
                          "descending powers of s; gains in N/rad.",
           "inputs": list(INPUTS), "outputs": list(OUTPUTS), "conditions": []}
    forms = {(e.form or {}).get("poles", 4) for m in models for row in m.elements for e in row}
    if forms != {4}:
        n = max(forms)
        out["description"] = out["description"].replace(
            "with 4 poles and 3 zeros", f"with {n} poles and {n - 1} zeros behind the harmonic "
            "analysis' one-revolution window (num/den: that model with the window's delay by "
            "its Pade approximation; form: G alone)")
    metric = {r.metric for r in records} - {None}
    if len(metric) > 1:
        raise ValueError(f"records of different metrics: {sorted(metric)}")
    if metric:
        out["metric"] = metric.pop()
        if out["metric"] == "hub":
            out["description"] += (" Fz_4c, Fz_4s are the hub's root-shear vertical force "
                                   "(rotor outputs Fz_hub_4c, Fz_hub_4s).")
    for m, rec in zip(models, records):
        wb, pk = m.bandwidth(), m.peak()
        cond = {"speed_kt": m.speed_kt, "bandwidth_rad_s": wb,
                "peak_rad_s": pk[0], "peak_N_per_rad": pk[1],
                "data": _data(rec),
                "elements": []}
        if rec.baseline is not None:  # the trimmed 4/rev harmonics, N
            cond["baseline_N"] = [rec.baseline[o] for o in OUTPUTS]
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
                                           e["fit_percent"], y_hat=np.array([]),
                                           form=e.get("form"))
        models.append(MimoModel(c["speed_kt"], el))
    return models


# ---------------------------------------------------------------------- all loads (10 x 6)
@single_threaded
def identify_mimo(records: list[StepRecord], *, inputs=MIMO_INPUTS, outputs=MIMO_OUTPUTS,
                  weight_floor: float = 1e-3, progress=None) -> list[MimoModel]:
    """Fit every input column of the p x m plant with one common 4-pole denominator.

    Element [row][col] maps ``inputs[col]`` to ``outputs[row]``.  The starting points of a
    column are the grid of :func:`~controller.identification.default_starts` plus the poles of
    the same column at the previous speed and of the columns already fitted at this speed.
    ``progress(speed_kt, col, column_fit)`` is called after each column.
    """
    inputs, outputs = tuple(inputs), tuple(outputs)
    models = []
    previous: dict[int, tuple] = {}
    for rec in records:
        missing = [(a, b) for a in inputs for b in outputs
                   if a not in rec.y or b not in rec.y[a]]
        if missing:
            raise KeyError(f"{rec.speed_kt:g} kt record lacks {missing[:3]} "
                           f"({len(missing)} input/output pairs)")
        Ts = rec.sample_time
        w_bounds = (2 * math.pi / (rec.time[-1] - rec.t_step), math.pi / (2 * Ts))
        columns: list[ColumnFit] = []
        here: list[tuple] = []
        for j, name in enumerate(inputs):
            Y = np.column_stack([rec.y[name][o] for o in outputs])
            warm = ([previous[j]] if j in previous else []) + here[-1:]
            cf = fit_column(rec.u, Y, Ts, w_bounds=w_bounds, weight_floor=weight_floor,
                            starts=warm + default_starts(w_bounds))
            columns.append(cf)
            previous[j] = pole_parameters(cf.den)
            here.append(previous[j])
            if progress is not None:
                progress(rec.speed_kt, j, cf)
        cols = [cf.elements() for cf in columns]
        elements = [[cols[j][i] for j in range(len(inputs))] for i in range(len(outputs))]
        models.append(MimoModel(rec.speed_kt, elements, channels=(outputs, inputs),
                                columns=columns))
    return models


def mimo_json(models: list[MimoModel], records: list[StepRecord]) -> dict:
    """The ``mimo`` entry of ``plants.json``: channels and one condition per speed.

    Elements have the 2x2 schema (row, col, input, output, num, den, fit_percent, dc_gain,
    poles, damping, time_constants_s) plus ``final_value`` (the recorded step's last sample,
    N or N.m) and ``relative_size`` (the element's peak-to-peak response over the largest one
    of the same output: elements near 0 are round-off and their fit is meaningless).
    ``columns`` summarises each column's common-denominator fit and ``T`` is the quasi-static
    T-matrix (outputs x inputs, DC gains in N/rad or N.m/rad).
    """
    if not models:
        raise ValueError("no models")
    outputs, inputs = models[0].channels
    doc = {"description": f"{len(outputs)}x{len(inputs)} continuous-time models from flap "
                          "harmonics (rad) to unbiased 4/rev hub-load harmonics (N, N.m), one "
                          "common 4-pole denominator per input column (output-error fit over "
                          "all outputs of the column's step), 3 zeros per element. num/den in "
                          "descending powers of s; realised with 4 states per column.",
           "channels": {"outputs": list(outputs), "inputs": list(inputs)},
           "units": {o: ("N.m" if o.startswith("M") else "N") for o in outputs},
           "conditions": []}
    metric = {r.metric for r in records} - {None}
    if len(metric) > 1:
        raise ValueError(f"records of different metrics: {sorted(metric)}")
    if metric:
        doc["metric"] = metric.pop()
    for m, rec in zip(models, records):
        if m.channels != (outputs, inputs):
            raise ValueError("all models must have the same channels")
        wb, pk = m.bandwidth(), m.peak()
        cond = {"speed_kt": m.speed_kt, "bandwidth_rad_s": wb, "peak_rad_s": pk[0],
                "peak_gain": pk[1], "states": int(realise(m)[0].shape[0]),
                "data": _data(rec), "elements": [], "columns": []}
        ptp = np.array([[np.ptp(rec.y[a][o]) for a in inputs] for o in outputs])
        top = np.max(ptp, axis=1, keepdims=True)
        rel = np.divide(ptp, top, out=np.zeros_like(ptp), where=top > 0)
        for i, o in enumerate(outputs):
            for j, a in enumerate(inputs):
                d = {"row": i, "col": j, "input": a, "output": o}
                d.update(m.elements[i][j].to_json())
                d["final_value"] = float(rec.y[a][o][-1])
                d["relative_size"] = float(rel[i, j])
                cond["elements"].append(d)
        for j, a in enumerate(inputs):
            if m.columns is not None:
                summ = m.columns[j].summary()
            else:
                fits = [m.elements[i][j].fit_percent for i in range(len(outputs))]
                summ = {"fit_percent_min": float(min(fits)),
                        "fit_percent_mean": float(np.mean(fits)),
                        "worst_row": int(np.argmin(fits))}
            summ["worst_output"] = outputs[summ["worst_row"]]
            cond["columns"].append({"col": j, "input": a, **summ})
        cond["T"] = t_matrix(m).tolist()
        doc["conditions"].append(cond)
    return doc


def load_mimo_models(path) -> list[MimoModel]:
    """The all-loads models from the ``mimo`` entry of a ``plants.json`` file (no data)."""
    data = json.loads(open(path).read())
    if "mimo" not in data:
        raise KeyError(f"{path}: no 'mimo' entry (run the all-loads identification)")
    mimo = data["mimo"]
    outputs = tuple(mimo["channels"]["outputs"])
    inputs = tuple(mimo["channels"]["inputs"])
    models = []
    for c in mimo["conditions"]:
        el: list[list] = [[None] * len(inputs) for _ in outputs]
        for e in c["elements"]:
            el[e["row"]][e["col"]] = TFFit(np.array(e["num"], float), np.array(e["den"], float),
                                           e["fit_percent"], y_hat=np.array([]))
        if any(x is None for row in el for x in row):
            raise ValueError(f"{path}: {c['speed_kt']:g} kt condition lacks elements")
        models.append(MimoModel(c["speed_kt"], el, channels=(outputs, inputs)))
    return models
