"""Identification experiments on the rotor FMU (paper Section 3), run by fmpy.

At each speed the trimmed rotor FMU is initialised, its state saved, and one experiment per
input run from that same state: a step in the input (the others held at zero), then the state
restored for the next input.  The outputs are recorded at every communication point, unbiased
by their trimmed values.  By default the paper's 2x2 (steps in eta_4c, eta_4s; Fz_4c, Fz_4s
recorded); ``inputs=MIMO_INPUTS, outputs=MIMO_OUTPUTS`` runs the all-loads 10x6 experiments.
:func:`run_sines` drives the same way (:func:`trimmed`, :func:`drive`) with one sine per input
and frequency, for the frequency-response validation of the identified plants.
"""

from __future__ import annotations

import contextlib
import math

import numpy as np

from controller.frequency import FrequencyRecord, sine_response
from controller.plants import INPUTS, MIMO_INPUTS, MIMO_OUTPUTS, OUTPUTS, StepRecord
from cosim.fmi.host import Slave
from cosim.sim.metric import resolve_metric, rotor_names
from fmu_rotor.trim import KNOT


def check_variables(slave: Slave, inputs, outputs) -> None:
    """Raise a ``KeyError`` naming the inputs/outputs the FMU lacks."""
    miss_in = [n for n in inputs if n not in slave.vars]
    miss_out = [n for n in outputs if n not in slave.vars]
    if miss_in or miss_out:
        what = "; ".join(x for x in (f"inputs {miss_in}" if miss_in else "",
                                     f"outputs {miss_out}" if miss_out else "") if x)
        raise KeyError(f"{slave.path}: the rotor FMU lacks {what} needed by the identification "
                       "experiments (the 3/rev and 5/rev flap harmonics came with issue 15: "
                       "rebuild the FMU with 'obc build-fmus')")


@contextlib.contextmanager
def trimmed(fmu_path, tag: str, speed_kt: float, model: str, inputs, outputs, substeps: int):
    """The rotor FMU initialised (trimmed) at ``speed_kt``: ``(slave, Ts, state)`` with ``Ts``
    the sample time of ``substeps`` integration steps and ``state`` the saved trimmed state
    (freed on exit)."""
    with Slave(fmu_path, tag) as s:
        check_variables(s, inputs, outputs)
        s.initialize(airspeed=speed_kt * KNOT, **({} if model == "paper" else {"model": model}))
        Ts = substeps * s.get("integrator_step")
        state = s.fmu.getFMUstate()
        try:
            yield s, Ts, state
        finally:
            s.fmu.freeFMUstate(state)


def drive(s: Slave, state, inputs, name: str, u: np.ndarray, Ts: float, outputs) -> np.ndarray:
    """From the saved ``state`` with every input at zero, hold ``u[k]`` on input ``name`` over
    each step of ``Ts``; the outputs (K, len(outputs)) at ``t_k = k Ts`` (row 0 before the
    first step)."""
    s.fmu.setFMUstate(state)
    s.set(**dict.fromkeys(inputs, 0.0))
    rec = np.empty((u.size, len(outputs)))
    rec[0] = s.get_reals(outputs)
    for k in range(u.size - 1):
        s.set(**{name: u[k]})
        s.step(k * Ts, Ts)
        rec[k + 1] = s.get_reals(outputs)
    return rec


def run_steps(fmu_path, speed_kt: float, *, amplitude_rad: float = math.radians(1.0),
              t_step: float = 0.2, duration: float = 4.0, substeps: int = 4,
              model: str = "paper", inputs=INPUTS, outputs=OUTPUTS,
              metric: str | None = None) -> StepRecord:
    """Run one step experiment per input at ``speed_kt`` on a fresh FMU instance.

    ``substeps`` integration steps per communication step set the sample time; ``model`` is
    the rotor FMU's ``model`` parameter; ``inputs`` are stepped one at a time (all of them
    held at zero otherwise) and ``outputs`` recorded, the vertical force that of ``metric``
    (:mod:`cosim.sim.metric`: ``Fz_4c`` is read from ``Fz_hub_4c`` for ``hub``; default the
    model's).  The record keeps the names of ``outputs`` and the trimmed values
    (``baseline``).
    """
    metric = resolve_metric(metric, model)
    inputs, logical = list(inputs), list(outputs)
    outputs = list(rotor_names(logical, metric))
    with trimmed(fmu_path, f"ident_{speed_kt:g}kt", speed_kt, model, inputs, outputs,
                 substeps) as (s, Ts, state):
        K = int(round(duration / Ts)) + 1
        k_step = int(round(t_step / Ts))
        time = Ts * np.arange(K)
        u = np.where(np.arange(K) >= k_step, amplitude_rad, 0.0)
        bias = dict(zip(outputs, s.get_reals(outputs)))
        y = {}
        for name in inputs:
            rec = drive(s, state, inputs, name, u, Ts, outputs)
            y[name] = {lo: rec[:, j] - bias[o] for j, (lo, o) in enumerate(zip(logical, outputs))}
    return StepRecord(speed_kt, time, u, y, amplitude_rad, k_step * Ts, Ts,
                      baseline={lo: float(bias[o]) for lo, o in zip(logical, outputs)},
                      metric=metric)


def run_steps_mimo(fmu_path, speed_kt: float, **kw) -> StepRecord:
    """:func:`run_steps` with the all-loads channels (6 flap harmonics, 10 load harmonics)."""
    return run_steps(fmu_path, speed_kt, inputs=MIMO_INPUTS, outputs=MIMO_OUTPUTS, **kw)


#: the frequencies of :func:`run_sines` by default [rad/s]: below, around and above the tuned
#: loop's crossover, up to the one-revolution window's first notch (1/rev, 40 rad/s)
SINE_OMEGAS_RAD_S = (0.5, 1.0, 2.0, 3.0, 5.0, 8.0, 12.0, 16.0, 20.0, 24.0, 28.0, 31.0, 33.0,
                     35.0, 37.0, 39.0, 42.0, 45.0, 50.0)


def run_sines(fmu_path, speed_kt: float, omegas_rad_s=SINE_OMEGAS_RAD_S, *,
              amplitude_rad: float = math.radians(0.2), periods: int = 6,
              settle_s: float = 6.0, substeps: int = 4, model: str = "paper",
              inputs=INPUTS, outputs=OUTPUTS, metric: str | None = None,
              progress=None) -> FrequencyRecord:
    """Sine experiments at ``speed_kt``: each input in turn, one frequency at a time.

    From the trimmed state (restored for every run), ``u_k = amplitude sin(omega t_k)`` is held
    over each communication step of ``substeps`` integration steps; after ``settle_s`` (and at
    least 8 periods) the next ``periods`` periods (at least 4 s) give the phasor of every
    output (:func:`controller.frequency.sine_response`).  ``metric`` as :func:`run_steps`.
    ``progress(done, total)`` is called after each run.

    Returns
    -------
    FrequencyRecord
        ``H`` in N/rad (N.m/rad for moments), the response of the sampled rotor.
    """
    metric = resolve_metric(metric, model)
    inputs, logical = list(inputs), list(outputs)
    outputs = list(rotor_names(logical, metric))
    omegas = np.asarray(omegas_rad_s, float)
    if omegas.ndim != 1 or omegas.size == 0 or np.any(omegas <= 0):
        raise ValueError("omegas_rad_s: one or more frequencies > 0 [rad/s]")
    H = np.empty((omegas.size, len(logical), len(inputs)), complex)
    total, done = omegas.size * len(inputs), 0
    with trimmed(fmu_path, f"sines_{speed_kt:g}kt", speed_kt, model, inputs, outputs,
                 substeps) as (s, Ts, state):
        if np.any(omegas * Ts >= math.pi):
            raise ValueError(f"omegas_rad_s: must be below the Nyquist frequency "
                             f"{math.pi / Ts:.4g} rad/s of the communication step")
        for j, name in enumerate(inputs):
            for k_w, w in enumerate(omegas):
                settle = int(round(max(settle_s, 8 * 2 * math.pi / w) / Ts))
                K = settle + int(round(max(4.0, periods * 2 * math.pi / w) / Ts))
                u = amplitude_rad * np.sin(w * Ts * np.arange(K))
                y = drive(s, state, inputs, name, u, Ts, outputs)
                H[k_w, :, j] = sine_response(u, y, w, Ts, settle)
                done += 1
                if progress is not None:
                    progress(done, total)
    return FrequencyRecord(speed_kt, omegas, H, Ts, amplitude_rad, tuple(inputs),
                           tuple(logical), metric)
