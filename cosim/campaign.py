"""``obc campaign``: the closed loop at every flight condition, in parallel on Dask.

Each condition is one task (a fresh pair of FMU instances in a worker process); a
``distributed.LocalCluster`` uses both cores by default, or pass the address of an existing
scheduler to spread a sweep over more machines.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def _whole_revolutions(time: np.ndarray, t_end: float, span: float, rev: float) -> np.ndarray:
    """Mask of the last whole revolutions (as many as fit in ``span``) ending at ``t_end``."""
    k = max(1, int(span / rev))
    return (time > t_end - k * rev + 1e-9) & (time <= t_end + 1e-9)


def summarise(run, rev_s: float) -> dict:
    """Campaign figures of one run (4/rev amplitudes from the rotor FMU's harmonic outputs)."""
    t_end = float(run.time[-1])
    pre = _whole_revolutions(run.time, run.engage_time, 1.0, rev_s)
    post = _whole_revolutions(run.time, t_end, 1.0, rev_s)
    amp = run.amplitude()
    base, last = float(amp[pre].mean()), float(amp[post].mean())
    fz = run.rotor["Fz"]
    # hover has no 4/rev baseline (1e-11 N): a reduction is undefined there
    red = 100.0 * (1.0 - last / base) if base > 1e-3 else None
    out = {"speed_kt": run.meta["speed_kt"], "baseline_Fz4_N": base, "closed_loop_Fz4_N": last,
           "reduction_percent": red,
           "max_eta_deg": math.degrees(float(np.nanmax(np.abs(run.rotor["eta_1"])))),
           "mean_Fz_change_percent": float(100.0 * (fz[post].mean() - fz[pre].mean())
                                           / fz[pre].mean())}
    for n in ("beta_1", "zeta_1", "theta_1"):
        x = run.rotor[n]
        out[f"mean_{n}_change_deg"] = math.degrees(float(x[post].mean() - x[pre].mean()))
    # time after engagement to reach 90 % of the final reduction
    t90 = None
    if red is not None and red > 0:
        r_t = 1.0 - amp / base
        after = np.flatnonzero((run.time >= run.engage_time) & (r_t >= 0.9 * red / 100.0))
        t90 = float(run.time[after[0]] - run.engage_time) if after.size else None
    out["t90_s"] = t90
    # stability: the amplitude is not growing at the end (last second vs the one before)
    before = _whole_revolutions(run.time, t_end - 1.0, 1.0, rev_s)
    out["stable"] = bool(np.all(np.isfinite(amp)) and amp[post].mean()
                         <= 1.05 * amp[before].mean() + 1e-6)
    out["log"] = run.meta.get("log")
    return out


def run_condition(rotor_fmu: str, controller_fmu: str, speed_kt: float, duration: float,
                  engage_time: float, log_dir: str | None) -> dict:
    """One closed-loop run and its summary (runs in a Dask worker)."""
    from cosim.master import run_closed_loop

    log = None if log_dir is None else Path(log_dir) / f"{speed_kt:g}kt.csv"
    run = run_closed_loop(rotor_fmu, controller_fmu, speed_kt, duration, engage_time,
                          log_path=log)
    run.meta["log"] = None if log is None else str(log)
    return summarise(run, 2 * math.pi / run.meta["omega_rad_s"])


def campaign(rotor_fmu, controller_fmu, speeds, duration: float = 20.0,
             engage_time: float = 7.0, log_dir=None, scheduler: str | None = None,
             n_workers: int = 2, progress=print) -> list[dict]:
    """Run every speed as a Dask task; results in the order of ``speeds``."""
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        futs = [client.submit(run_condition, str(rotor_fmu), str(controller_fmu), float(v),
                              duration, engage_time, None if log_dir is None else str(log_dir),
                              pure=False, key=f"obc-{v:g}kt") for v in speeds]
        for f in as_completed(futs):
            if progress:
                r = f.result()
                red = r["reduction_percent"]
                progress(f"  {r['speed_kt']:5.0f} kt done"
                         + ("" if red is None else f": {red:5.1f} % reduction"))
        return [f.result() for f in futs]
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
