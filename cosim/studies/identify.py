"""``obc identify``: step experiments on the rotor FMU, fits, build/plants.json and figures.

:func:`run` identifies the paper's 2x2 plant; :func:`run_all` the all-loads 10x6 plant (6 flap
harmonics -> 10 hub-load harmonics) into the ``mimo`` entry of the same document.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from controller.plants import (
    INPUTS,
    MIMO_INPUTS,
    MIMO_OUTPUTS,
    OUTPUTS,
    StepRecord,
    identify,
    identify_mimo,
    mimo_json,
    plants_json,
)
from cosim.sim.experiments import run_steps
from cosim.sim.metric import variant_folder


def collect(fmu_path: Path, speeds, progress=print, model: str = "paper", *, inputs=INPUTS,
            outputs=OUTPUTS, metric: str | None = None) -> list[StepRecord]:
    """Run the step experiments at every speed (one fresh FMU instance per speed), the
    vertical force that of ``metric`` (default the model's, :mod:`cosim.sim.metric`)."""
    recs = []
    for v in speeds:
        t0 = time.perf_counter()
        d = run_steps(fmu_path, float(v), model=model, inputs=inputs, outputs=outputs,
                      metric=metric)
        recs.append(d)
        if progress:
            progress(f"  {v:5.0f} kt: {len(inputs)} step experiments, {d.time.size} samples at "
                     f"{d.sample_time * 1e3:.2f} ms ({time.perf_counter() - t0:.1f} s)")
    return recs


def sub_record(rec: StepRecord, inputs=INPUTS, outputs=OUTPUTS) -> StepRecord:
    """The experiments of ``inputs`` and the records of ``outputs`` out of a larger record."""
    y = {a: {o: rec.y[a][o] for o in outputs} for a in inputs}
    base = None if rec.baseline is None else {o: rec.baseline[o] for o in outputs}
    return StepRecord(rec.speed_kt, rec.time, rec.u, y, rec.amplitude_rad, rec.t_step,
                      rec.sample_time, baseline=base, metric=rec.metric)


def element_form(model: str, sample_time_s: float, high_order: bool | None = None) -> dict:
    """How the 2x2 elements are fitted: the paper's 4 poles and 3 zeros, or (``high_order``;
    by default every model but ``paper``) 8 poles behind the harmonic analysis' one-revolution
    window (:func:`controller.highorder.fit_tf`: the vibration model's elements fit at 95-99.9 %
    at 0-100 kt, against 64-98 % with 4 poles; docs/model.md).  ``sample_time_s`` sets the
    window."""
    if high_order is None:
        high_order = model != "paper"
    if not high_order:
        return {"n_poles": 4, "window": 0}
    from fmu_rotor.params import RotorParams

    return {"n_poles": 8, "window": int(round(RotorParams().period_s / sample_time_s))}


def plot_steps(models, records, fig_dir: Path) -> list[Path]:
    """Identified vs nonlinear step responses, one figure per speed (paper Figs. 2-7)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for m, rec in zip(models, records):
        fig, ax = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
        for i in range(2):
            for j in range(2):
                e = m.elements[i][j]
                y = rec.y[INPUTS[j]][OUTPUTS[i]]
                a = ax[i, j]
                a.plot(rec.time, y / 1e3, lw=1.2, label="nonlinear rotor (FMU)")
                poles = (e.form or {}).get("poles", 4)
                win = " + 1-rev window" if (e.form or {}).get("window_samples") else ""
                a.plot(rec.time, e.y_hat / 1e3, "--", lw=1.2,
                       label=f"{poles}-pole model{win}, fit {e.fit_percent:.1f} %")
                a.set_title(f"u{j + 1} = {INPUTS[j]} -> y{i + 1} = {OUTPUTS[i]}", fontsize=9)
                a.grid(alpha=0.3)
                a.legend(fontsize=7)
                if j == 0:
                    a.set_ylabel("unbiased 4/rev Fz [kN]")
                if i == 1:
                    a.set_xlabel("time [s]")
        fig.suptitle(f"1 deg flap steps at {m.speed_kt:g} kt")
        fig.tight_layout()
        p = fig_dir / f"ident_steps_{m.speed_kt:g}kt.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths


def plot_singular_values(models, fig_dir: Path, omega_rad_s: float | None = None) -> Path:
    """Singular values of all identified models (paper Fig. 8).

    The minimum singular value has a notch at 1/rev (Omega = 40.15 rad/s): the FMU's
    ``Fz_4c``/``Fz_4s`` are a one-revolution Fourier analysis, i.e. a moving window of one
    period T = 2 pi / Omega with frequency response (1 - exp(-sT)) / (sT), which is zero at
    s = j k Omega; the off-diagonal elements' fitted zeros sit there (39.8 rad/s at 60 kt).
    It belongs to the measurement of the harmonics, not to the rotor; the figure marks it.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if omega_rad_s is None:
        from fmu_rotor.params import RotorParams

        omega_rad_s = RotorParams().omega_rad_s
    w = np.logspace(-1, 3, 600)
    fig, ax = plt.subplots(figsize=(8.5, 5.5))
    for m in models:
        sv = m.singular_values(w) * np.pi / 180.0  # N per deg
        line, = ax.loglog(w, sv[:, 0], label=f"{m.speed_kt:g} kt")
        ax.loglog(w, sv[:, 1], "--", color=line.get_color(), lw=0.8)
    ax.plot([], [], "k-", label="max singular value")
    ax.plot([], [], "k--", lw=0.8, label="min singular value")
    ax.axvline(omega_rad_s, color="grey", lw=0.8, ls=":",
               label=f"1/rev = {omega_rad_s:.2f} rad/s: zero of the one-revolution\n"
                     "Fourier window that measures Fz_4c, Fz_4s (not rotor dynamics)")
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("singular values of G(jω) [N/deg]")
    ax.set_title("Identified 2x2 models (η_4c, η_4s -> Fz_4c, Fz_4s): singular values")
    ax.grid(which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    p = fig_dir / "ident_singular_values.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p


def run(fmu_path: Path, speeds, out: Path, fig_dir: Path, progress=print,
        model: str = "paper", metric: str | None = None, background: bool = False,
        high_order: bool | None = None) -> dict:
    """Experiments, fits, JSON and figures; returns the JSON document.

    With a ``model`` other than ``paper`` (or a metric not the model's default) the figures
    go to a folder named after them; ``background``: drawn in a forked process
    (:mod:`cosim.plots.background`, joined by its ``wait``); ``high_order``: the elements
    fitted by :func:`element_form`'s 8 poles behind the one-revolution window (default: for
    every model but ``paper``).
    """
    t0 = time.perf_counter()
    recs = collect(fmu_path, speeds, progress, model=model, metric=metric)
    t1 = time.perf_counter()

    def show(v, i, j, fit):
        if progress:
            progress(f"  {v:5.0f} kt  {INPUTS[j]} -> {OUTPUTS[i]}: fit {fit.fit_percent:6.2f} %,"
                     f" DC {fit.dc_gain * np.pi / 180:9.1f} N/deg")

    form = element_form(model, recs[0].sample_time, high_order)
    models = identify(recs, progress=show, **form)
    t2 = time.perf_counter()
    doc = plants_json(models, recs)
    doc["element_form"] = form
    doc["timing_s"] = {"experiments": t1 - t0, "fits": t2 - t1}
    doc["model"] = model
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1) + "\n")
    fig_dir = fig_dir / variant_folder(model, recs[0].metric)
    fig_dir.mkdir(parents=True, exist_ok=True)
    if background:
        from cosim.plots import background as bg

        bg.draw(_figures, models, recs, fig_dir)
    else:
        _figures(models, recs, fig_dir)
    return doc


def _figures(models, recs, fig_dir: Path) -> None:
    plot_steps(models, recs, fig_dir)
    plot_singular_values(models, fig_dir)


def plot_mimo_steps(models, records, fig_dir: Path) -> list[Path]:
    """Identified vs nonlinear step responses of the all-loads plant, one figure per speed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for m, rec in zip(models, records):
        outputs, inputs = m.channels
        p, n = m.shape
        fig, ax = plt.subplots(p, n, figsize=(2.3 * n, 1.25 * p), sharex=True)
        for i in range(p):
            for j in range(n):
                e = m.elements[i][j]
                y = rec.y[inputs[j]][outputs[i]]
                a = ax[i, j]
                a.plot(rec.time, y, lw=0.9)
                if e.y_hat.size:
                    a.plot(rec.time, e.y_hat, "--", lw=0.9)
                a.text(0.97, 0.08, f"{e.fit_percent:.1f} %", transform=a.transAxes,
                       ha="right", fontsize=6)
                a.tick_params(labelsize=5)
                a.yaxis.get_offset_text().set_fontsize(5)
                if i == 0:
                    a.set_title(inputs[j], fontsize=7)
                if j == 0:
                    unit = "N.m" if outputs[i].startswith("M") else "N"
                    a.set_ylabel(f"{outputs[i]} [{unit}]", fontsize=6)
        fig.suptitle(f"1 deg flap steps at {m.speed_kt:g} kt: nonlinear rotor (FMU, solid) and "
                     "common-denominator 4-pole model per column (dashed), fit per element",
                     fontsize=8)
        fig.tight_layout()
        path = fig_dir / f"ident_mimo_steps_{m.speed_kt:g}kt.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)
    return paths


def run_all(fmu_path: Path, speeds, out: Path, fig_dir: Path, progress=print,
            model: str = "paper", figures: bool = True, standalone: bool = False,
            metric: str | None = None) -> dict:
    """All-loads identification: 6 step experiments per speed, 10 outputs, column fits.

    Writes the ``mimo`` entry into ``out`` (``plants.json``).  If ``out`` exists its other
    entries (the 2x2 plant) are kept as they are; otherwise the 2x2 plant is identified from
    the eta_4c and eta_4s experiments of the same records (the same experiments as
    :func:`run`'s) so that the document is complete.  Returns the document.
    """
    out = Path(out)
    t0 = time.perf_counter()
    recs = collect(fmu_path, speeds, progress, model=model, inputs=MIMO_INPUTS,
                   outputs=MIMO_OUTPUTS, metric=metric)
    t1 = time.perf_counter()

    def show(v, j, cf):
        if progress:
            worst = int(np.argmin(cf.fit_percent))
            progress(f"  {v:5.0f} kt  {MIMO_INPUTS[j]} -> 10 loads: weighted fit "
                     f"{cf.fit_percent_weighted:6.2f} %, worst {MIMO_OUTPUTS[worst]} "
                     f"{cf.fit_percent[worst]:6.2f} %")

    models = identify_mimo(recs, progress=show)
    t2 = time.perf_counter()
    mimo = mimo_json(models, recs)
    mimo["timing_s"] = {"experiments": t1 - t0, "fits": t2 - t1}
    mimo["model"] = model
    if standalone:  # the all-loads document alone (build/plants_all.json)
        doc = {"description": "All-loads models (10 hub-load harmonics x 6 flap harmonics) in "
                              "'mimo'; the 2x2 Fz models are in plants.json.", "model": model}
        if mimo.get("metric") not in (None, "eq10"):
            doc["metric"] = mimo["metric"]
    elif out.exists():
        doc = json.loads(out.read_text())
    else:
        subs = [sub_record(r) for r in recs]
        doc = plants_json(identify(subs), subs)
        doc["model"] = model
    doc["mimo"] = mimo
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1) + "\n")
    tmp.replace(out)
    if figures:
        fig_dir = fig_dir / variant_folder(model, recs[0].metric)
        fig_dir.mkdir(parents=True, exist_ok=True)
        plot_mimo_steps(models, recs, fig_dir)
    return doc


def plants_lines(doc: dict) -> list[str]:
    """The printed summary of a plants document: fits, damping, time constants, bandwidth and
    peak gain of the 2x2 models; element fits of the all-loads models."""
    import math

    out = ["", f"{'V [kt]':>7} {'min fit':>8} {'damping':>13} {'time const. [s]':>16} "
           f"{'bandwidth':>10} {'peak':>12}"]
    for c in doc["conditions"]:
        fits = [e["fit_percent"] for e in c["elements"]]
        damp = [d for e in c["elements"] for d in e["damping"]]
        tau = [t for e in c["elements"] for t in e["time_constants_s"]]
        out.append(f"{c['speed_kt']:7.0f} {min(fits):7.2f}% {min(damp):6.3f}-{max(damp):5.3f} "
                   f"{min(tau):7.3f}-{max(tau):6.3f} {c['bandwidth_rad_s']:7.2f} r/s "
                   f"{c['peak_N_per_rad'] * math.pi / 180:8.0f} N/deg")
    if "mimo" in doc:
        out += ["", "all-loads model (10 load harmonics x 6 flap harmonics): element fits",
                f"{'V [kt]':>7} {'min fit':>8} {'median':>8} {'states':>7}"]
        for c in doc["mimo"]["conditions"]:
            fits = sorted(e["fit_percent"] for e in c["elements"])
            out.append(f"{c['speed_kt']:7.0f} {fits[0]:7.2f}% {fits[len(fits) // 2]:7.2f}% "
                       f"{c.get('states', ''):>7}")
    return out


def merge_conditions(old: dict, new: dict) -> dict:
    """``new`` with the conditions of ``old`` at the speeds ``new`` does not have (for the
    2x2 document and for the ``mimo`` entry alike), sorted by speed."""
    def merged(a: dict, b: dict) -> dict:
        have = {round(c["speed_kt"], 9) for c in b.get("conditions", [])}
        keep = [c for c in a.get("conditions", []) if round(c["speed_kt"], 9) not in have]
        return dict(b, conditions=sorted(keep + list(b.get("conditions", [])),
                                         key=lambda c: c["speed_kt"]))

    out = merged(old, new) if "conditions" in new else dict(new)
    if "mimo" in new and "mimo" in old:
        out["mimo"] = merged(old["mimo"], new["mimo"])
    return out
