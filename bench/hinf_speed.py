"""Benchmark: H-infinity synthesis + independent verification on the 60 kt model.

Needs ``build/plants.json`` (``obc identify``).  Target <= 2 s (best of 3).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> float:
    from controller.hinf import design
    from controller.plants import load_models

    path = ROOT / "build" / "plants.json"
    if not path.exists():
        sys.exit(f"{path} missing: run 'obc identify' first")
    m60 = [m for m in load_models(path) if m.speed_kt == 60.0][0]
    design(m60)  # imports and first-call costs
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        d = design(m60)
        best = min(best, time.perf_counter() - t0)
    print(f"gamma {d.gamma:.4f} (optimum {d.gamma_opt:.4f}), order {d.order}")
    print(f"H-infinity synthesis + verification (lower is better): measured {best:.2f} s, "
          f"target <= 2 s, {'PASS' if best <= 2.0 else 'FAIL'}")
    mimo(path)
    return best


def mimo(path: Path) -> float:
    """The 10x6 all-loads design (issue 15): balanced realisation, two sb10ad calls and the
    linfnorm verification on the identified 60 kt all-loads model; target <= 10 s."""
    from controller.hinf_mimo import design
    from controller.identification import realise
    from controller.plants import load_mimo_models

    try:
        m60 = [m for m in load_mimo_models(path) if m.speed_kt == 60.0][0]
    except KeyError:
        sys.exit(f"{path} has no all-loads models: run 'obc identify' first")
    G = realise(m60)
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        d = design(G, "tuned", inputs=m60.outputs, outputs=m60.inputs, design_speed_kt=60.0)
        best = min(best, time.perf_counter() - t0)
    print(f"10x6 design: gamma {d.gamma:.4f} (optimum {d.gamma_opt:.4f}), order {d.order}, "
          f"plant {d.plant_order} states")
    print(f"MIMO H-infinity synthesis + verification (lower is better): measured {best:.2f} s, "
          f"target <= 10 s (ratio {best / 10.0:.3f}), {'PASS' if best <= 10.0 else 'FAIL'}")
    return best


if __name__ == "__main__":
    main()
