"""Frequency-response validation of the identified 2x2 plants against sine experiments.

A plant is identified from 1 deg steps (:mod:`cosim.studies.identify`) and its fit percent is
a time-domain number dominated by the slow part of the response.  :func:`run` asks the other
question a design needs answered: does the model's frequency response match the rotor's, in
the loop's band and above it?  At each speed the step experiments are fitted with the
paper's 4 poles (the pipeline's form) and with 8 poles behind the one-revolution window
(:func:`controller.highorder.fit_tf`), sine experiments measure the rotor's response
(:func:`cosim.sim.experiments.run_sines`), and :func:`controller.frequency.frequency_errors`
gives each element's error in two bands: :data:`LOOP_BAND_RAD_S`, around the tuned loop's
crossover (about 1.5 rad/s) up to 8 times it, and :data:`HIGH_BAND_RAD_S`, where the
controllers' own lightly damped poles and the window's first notch (1/rev) lie.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from controller.frequency import frequency_errors, model_response, plant_error
from controller.plants import identify
from cosim.sim.experiments import SINE_OMEGAS_RAD_S, run_sines
from cosim.studies.identify import collect, element_form

#: the loop's band: up to 8x the tuned H-infinity loop's crossover [rad/s]
LOOP_BAND_RAD_S = (0.0, 12.0)
#: above it, up to the window's first notch and beyond [rad/s]
HIGH_BAND_RAD_S = (20.0, 50.0)
#: the fitted forms compared: the pipeline's 4 poles, and 8 poles behind the 1-rev window
FORMS = {"4-pole": False, "8-pole + window": True}


def run(fmu_path: Path, speeds, out: Path, *, model: str = "vibration",
        metric: str | None = None, omegas_rad_s=SINE_OMEGAS_RAD_S,
        figures: Path | None = None, progress=print, forms=tuple(FORMS)) -> dict:
    """Step fits and sine experiments at ``speeds``; writes ``out`` (and a figure per speed
    in ``figures``).  ``forms``: the names of :data:`FORMS` fitted and compared.

    Returns
    -------
    dict
        ``speeds``: per speed, per form, the step ``fit_percent`` and the ``loop_band`` /
        ``high_band`` errors of every element [%]; ``measured``: the sine records.
    """
    say = progress or (lambda *a, **k: None)
    doc = {"model": model, "bands_rad_s": {"loop": list(LOOP_BAND_RAD_S),
                                           "high": list(HIGH_BAND_RAD_S)},
           "error": "max over the band of |H_model - H_rotor| (per element) and of "
                    "sigma_max(H_model - H_rotor) (plant), over the band's largest "
                    "sigma_max(H_rotor)",
           "speeds": [], "measured": []}
    for v in speeds:
        t0 = time.perf_counter()
        rec = collect(fmu_path, [v], progress=None, model=model, metric=metric)[0]
        fr = run_sines(fmu_path, float(v), omegas_rad_s, model=model, metric=metric)
        doc["metric"] = fr.metric
        entry = {"speed_kt": float(v), "forms": {}}
        models = {}
        for name in forms:
            form = element_form(model, rec.sample_time, FORMS[name])
            m = identify([rec], n_poles=form["n_poles"], window=form["window"])[0]
            models[name] = m
            entry["forms"][name] = {
                "fit_percent": [e.fit_percent for row in m.elements for e in row],
                "loop_band": [_err(e) for e in frequency_errors(m, fr, LOOP_BAND_RAD_S)],
                "high_band": [_err(e) for e in frequency_errors(m, fr, HIGH_BAND_RAD_S)],
                "plant_loop_band": list(plant_error(m, fr, LOOP_BAND_RAD_S)),
                "plant_high_band": list(plant_error(m, fr, HIGH_BAND_RAD_S))}
        doc["speeds"].append(entry)
        doc["measured"].append(fr.to_json())
        if figures is not None:
            entry["figure"] = str(plot(fr, models, Path(figures), model))
        say(f"  {v:5.0f} kt: steps, {fr.omega_rad_s.size} x {len(fr.inputs)} sine experiments "
            f"and fits ({time.perf_counter() - t0:.1f} s)")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp")
    tmp.write_text(json.dumps(doc, indent=1))
    tmp.replace(out)
    doc["path"] = str(out)
    return doc


def _err(e) -> dict:
    return {"output": e.output, "input": e.input, "error_percent": e.error_percent,
            "at_rad_s": e.at_rad_s, "gain_ratio_range": list(e.gain_ratio_range)}


def lines(doc: dict) -> list[str]:
    """The table: per speed and form, the step fits and both bands' errors per element."""
    lo, hi = doc["bands_rad_s"]["loop"], doc["bands_rad_s"]["high"]
    out = [f"element order 4c<-4c, 4c<-4s, 4s<-4c, 4s<-4s, then the plant; error = "
           f"{doc['error']}",
           f"{'V [kt]':>6}  {'form':<16} {'step fit [%]':<24} "
           f"{f'error {lo[0]:g}-{lo[1]:g} rad/s [%]':<30} {f'error {hi[0]:g}-{hi[1]:g} rad/s [%]'}"]
    for s in doc["speeds"]:
        for name, f in s["forms"].items():
            fit = " ".join(f"{x:5.1f}" for x in f["fit_percent"])
            eb = " ".join(f"{e['error_percent']:4.0f}" for e in f["loop_band"])
            eh = " ".join(f"{e['error_percent']:4.0f}" for e in f["high_band"])
            eb += f" | {f['plant_loop_band'][0]:4.0f}"
            eh += f" | {f['plant_high_band'][0]:4.0f}"
            out.append(f"{s['speed_kt']:6.0f}  {name:<16} {fit:<24} {eb:<30} {eh}")
    return out


def plot(fr, models: dict, fig_dir: Path, model: str) -> Path:
    """Gain and phase of every element: the rotor's sine experiments against the models."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig_dir.mkdir(parents=True, exist_ok=True)
    w = np.geomspace(fr.omega_rad_s.min(), fr.omega_rad_s.max(), 400)
    resp = {name: model_response(m, w, fr.sample_time) for name, m in models.items()}
    fig, ax = plt.subplots(4, 2, figsize=(10, 10), sharex=True)
    per_deg = math.pi / 180.0
    for i, o in enumerate(fr.outputs):
        for j, a in enumerate(fr.inputs):
            g, p = ax[2 * i, j], ax[2 * i + 1, j]
            g.loglog(fr.omega_rad_s, np.abs(fr.H[:, i, j]) * per_deg, "ko", ms=4,
                     label="rotor (sine experiments)")
            p.semilogx(fr.omega_rad_s, np.degrees(np.unwrap(np.angle(fr.H[:, i, j]))), "ko",
                       ms=4)
            for name, H in resp.items():
                g.loglog(w, np.abs(H[:, i, j]) * per_deg, lw=1.1, label=f"{name} step fit")
                p.semilogx(w, np.degrees(np.unwrap(np.angle(H[:, i, j]))), lw=1.1)
            for b in (LOOP_BAND_RAD_S[1], HIGH_BAND_RAD_S[0]):
                g.axvline(b, color="grey", lw=0.6, ls=":")
            g.set_title(f"{a} -> {o}", fontsize=9)
            g.set_ylabel("gain [N/deg]")
            p.set_ylabel("phase [deg]")
            g.grid(which="both", alpha=0.3)
            p.grid(which="both", alpha=0.3)
            if i == 0 and j == 0:
                g.legend(fontsize=7)
    for a in ax[-1]:
        a.set_xlabel("frequency of the harmonic amplitude [rad/s]")
    fig.suptitle(f"{model} model at {fr.speed_kt:g} kt: identified plants against sine "
                 f"experiments ({fr.metric} Fz)")
    fig.tight_layout()
    path = fig_dir / f"plant_frequency_{model}_{fr.speed_kt:g}kt.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
