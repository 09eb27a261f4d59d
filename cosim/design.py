"""``obc design``: H-infinity design at 60 kt, linear evaluation at all speeds, figures."""

from __future__ import annotations

import json
from pathlib import Path

import control
import numpy as np

from controller.hinf import design, evaluate, loops, plant
from controller.plants import load_models


def _baselines(trim_path: Path) -> dict[float, np.ndarray]:
    data = json.loads(Path(trim_path).read_text())
    return {c["speed_kt"]: np.array([c["Fz4c"], c["Fz4s"]]) for c in data["conditions"]}


def run(plants_path: Path, trim_path: Path, out: Path, fig_dir: Path,
        design_speed_kt: float = 60.0, progress=print) -> dict:
    models = load_models(plants_path)
    by_speed = {m.speed_kt: m for m in models}
    if design_speed_kt not in by_speed:
        raise ValueError(f"no identified model at {design_speed_kt:g} kt in {plants_path}")
    d = design(by_speed[design_speed_kt])
    base = _baselines(trim_path)
    # hover has no baseline 4/rev: evaluate its reduction for the 100 kt baseline direction
    ref = base.get(100.0, np.array([1.0, 0.0]))
    evals = [evaluate(m, d.K, base[m.speed_kt] if np.linalg.norm(base.get(m.speed_kt, 0)) > 1e-3
                      else ref) for m in models]
    doc = d.to_json()
    doc["evaluation"] = [{
        "speed_kt": e.speed_kt, "stable": e.stable, "max_pole_real": e.max_closed_loop_pole_real,
        "S0": e.S0.tolist(), "baseline_N": e.baseline.tolist(),
        "steady_state_reduction_percent": e.reduction_percent, "S_peak": e.S_peak,
        "T_peak": e.T_peak, "disk_margin": e.disk_margin,
        "gain_margin_db": list(e.gain_margin_db), "phase_margin_deg": e.phase_margin_deg}
        for e in evals]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1) + "\n")
    fig_dir.mkdir(parents=True, exist_ok=True)
    _figures(models, d, ref, fig_dir)
    return doc


def _figures(models, d, ref, fig_dir: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = np.logspace(-3, 3, 500)
    fig, ax = plt.subplots(2, 2, figsize=(10, 7))
    for m in models:
        S, T, L, KS = loops(plant(m), d.K)
        for a, sys, name in zip(ax.ravel(), (S, T, L, KS), ("S", "T", "L = G K", "K S")):
            sv = np.array([np.linalg.svd(sys(1j * wi), compute_uv=False) for wi in w])
            line, = a.loglog(w, sv[:, 0], label=f"{m.speed_kt:g} kt")
            a.loglog(w, sv[:, 1], ":", color=line.get_color(), lw=0.8)
            a.set_title(f"singular values of {name}")
            a.grid(which="both", alpha=0.3)
    wp = d.weights.wp()
    ax[0, 0].loglog(w, 1 / np.abs(wp(1j * w)) * d.gamma, "k--", label="gamma / |Wp|")
    for a in ax[1, :]:
        a.set_xlabel("frequency [rad/s]")
    ax[0, 0].legend(fontsize=7)
    ax[1, 1].set_ylabel("rad/N")
    fig.tight_layout()
    fig.savefig(fig_dir / "hinf_sigma.png", dpi=110)
    plt.close(fig)
    # output-disturbance steps of 10 % of the 100 kt baseline amplitude on each output
    amp = 0.1 * np.linalg.norm(ref)
    t = np.linspace(0, 60, 3000)
    fig, ax = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    for m in models:
        S, T, L, KS = loops(plant(m), d.K)
        for j in range(2):
            ys = control.forced_response(S[:, j], t, amp * np.ones_like(t)).outputs
            us = control.forced_response(KS[:, j], t, amp * np.ones_like(t)).outputs
            ax[0, j].plot(t, ys[0], label=f"{m.speed_kt:g} kt Fz_4c")
            ax[0, j].plot(t, ys[1], "--", label=f"{m.speed_kt:g} kt Fz_4s")
            ax[1, j].plot(t, np.degrees(us[0]), label="eta_4c")
            ax[1, j].plot(t, np.degrees(us[1]), "--", label="eta_4s")
            ax[0, j].set_title(f"output disturbance step {amp:.1f} N on {('Fz_4c', 'Fz_4s')[j]}")
    ax[0, 0].set_ylabel("4/rev Fz [N]")
    ax[1, 0].set_ylabel("flap [deg]")
    for a in ax[1]:
        a.set_xlabel("time [s]")
    for a in ax.ravel():
        a.grid(alpha=0.3)
    ax[0, 0].legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(fig_dir / "hinf_disturbance_steps.png", dpi=110)
    plt.close(fig)


def print_table(doc: dict) -> None:
    print(f"gamma (verified, linfnorm) {doc['gamma']:.4f}; SLICOT optimum {doc['gamma_opt']:.4f};"
          f" controller order {doc['order']} (plant {doc['plant_order']} + weights 2)")
    print(f"{'V [kt]':>7} {'stable':>6} {'reduction':>9} {'|S|inf':>7} {'|T|inf':>7} "
          f"{'GM [dB]':>14} {'PM [deg]':>8}")
    for e in doc["evaluation"]:
        red = e["steady_state_reduction_percent"]
        print(f"{e['speed_kt']:7.0f} {str(e['stable']):>6} {red:8.1f}%"
              f" {e['S_peak']:7.3f} {e['T_peak']:7.3f} {e['gain_margin_db'][0]:6.2f}/"
              f"{e['gain_margin_db'][1]:6.2f} {e['phase_margin_deg']:8.1f}")
