"""Example: trim the rotor at 60 kt and apply a 1 deg eta_4c flap step.

Run: ``python examples/flap_step.py`` (writes build/figures/example_flap_step.png).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from fmu_rotor.model import RotorModel
from fmu_rotor.trim import trim


def main(speed_kt: float = 60.0, out: Path = Path("build/figures/example_flap_step.png")):
    model = RotorModel()
    tr = trim(model, speed_kt)
    op = tr.operating_point(model)
    u_step = tr.u.copy()
    u_step[3] = math.radians(1.0)  # eta_4c, rad
    res = model.simulate(tr.orbit.x0, tr.u, op, 2.0, events=[(0.5, u_step)])
    c4, s4 = res.harmonic("Fz", 4)
    final = np.hypot(c4[-1] - tr.Fz4c, s4[-1] - tr.Fz4s)
    print(f"{speed_kt:g} kt: 1 deg eta_4c changes the 4/rev Fz by {final:.0f} N "
          f"(Fz_4c {c4[-1] - tr.Fz4c:+.0f} N, Fz_4s {s4[-1] - tr.Fz4s:+.0f} N)")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(res.time, c4 - tr.Fz4c, label="Fz_4c - trim")
    ax.plot(res.time, s4 - tr.Fz4s, label="Fz_4s - trim")
    ax.axvline(0.5, color="k", lw=0.5)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("unbiased 4/rev Fz [N]")
    ax.set_title(f"1 deg eta_4c step at {speed_kt:g} kt")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return final


if __name__ == "__main__":
    main()
