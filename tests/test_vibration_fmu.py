"""The rotor FMU with a station-based model (``model`` parameter): start, agreement with the
direct core, exact state save/restore, clear errors."""

import math

import numpy as np
import pytest

from cosim.fmi.host import FMICallException, Slave
from fmu_rotor.config import MODELS
from fmu_rotor.station.model import StationRotorModel, trim_station

KNOT = 1852.0 / 3600.0


@pytest.fixture(scope="module")
def wake_trim(trims):
    m = StationRotorModel(config=MODELS["wake"])
    return m, trim_station(m, 100.0, start=trims[100.0])


def test_wake_model_fmu_starts_on_the_direct_trim(rotor_fmu, wake_trim):
    # the FMU trims the same model at initialisation; its 4/rev outputs on the periodic orbit
    # equal the direct core's harmonics of the trimmed orbit (same kernel, same start): the
    # bound covers the trim tolerance 1e-7 of the residual
    m, tr = wake_trim
    c, s = tr.orbit.harmonic("Fz", 4)
    with Slave(rotor_fmu, "wake") as f:
        f.initialize(airspeed=100.0 * KNOT, model="wake")
        h = f.get("integrator_step") * 4
        for k in range(32):
            f.step(k * h, h)
        assert f.get("Fz_4c") == pytest.approx(c, rel=1e-4, abs=1e-3 * math.hypot(c, s))
        assert f.get("Fz_4s") == pytest.approx(s, rel=1e-4, abs=1e-3 * math.hypot(c, s))
        assert math.degrees(f.get("theta_0")) == pytest.approx(math.degrees(tr.theta_0),
                                                               abs=1e-3)


def test_wake_model_state_restore_is_exact(rotor_fmu):
    with Slave(rotor_fmu, "wake") as f:
        f.initialize(airspeed=60.0 * KNOT, model="wake")
        h = f.get("integrator_step") * 4
        t = 0.0
        for _ in range(20):
            f.step(t, h)
            t += h
        st = f.fmu.getFMUstate()
        blob = f.fmu.serializeFMUstate(st)
        f.set(eta_4c=math.radians(0.5))
        a = []
        for i in range(40):  # crosses a revolution boundary (wake table update)
            f.step(t + i * h, h)
            a.append((f.get("Fz_4c"), f.get("beta_1")))
        f.fmu.setFMUstate(f.fmu.deSerializeFMUstate(blob))
        f.set(eta_4c=math.radians(0.5))
        b = []
        for i in range(40):
            f.step(t + i * h, h)
            b.append((f.get("Fz_4c"), f.get("beta_1")))
        assert a == b


def test_unknown_model_is_refused_at_initialisation(rotor_fmu):
    # the failed initialisation is logged with the allowed names and no step is taken
    # (pythonfmu's exitInitializationMode reports it on the next call: issue 13)
    with Slave(rotor_fmu, "bad") as f:
        try:
            f.initialize(model="rigid-magic")
        except FMICallException:
            pass
        assert any("model: must be one of" in m for m in f.messages_at_least("error"))
        with pytest.raises(FMICallException):
            f.step(0.0, 0.01)


def test_paper_model_unchanged_by_the_model_parameter(rotor_fmu):
    # model = paper explicitly is the default path: identical outputs
    out = []
    for kw in ({}, {"model": "paper"}):
        with Slave(rotor_fmu, "p") as f:
            f.initialize(airspeed=100.0 * KNOT, **kw)
            h = f.get("integrator_step") * 4
            for k in range(8):
                f.step(k * h, h)
            out.append(np.array([f.get("Fz_4c"), f.get("Fz_4s"), f.get("beta_1")]))
    assert np.array_equal(out[0], out[1])


def test_identification_experiment_on_the_wake_model(rotor_fmu, trims):
    # the step experiment of the identification runs on any model: after 2 s (about 20 of its
    # time constants) the 1 deg eta_4c step has moved the 4/rev force by the steady authority
    # of the library's periodic analysis (bound 5 %: the slow lag mode is still settling)
    from cosim.sim.experiments import run_steps
    from fmu_rotor.vibration import flap_authority, trimmed_condition

    auth = flap_authority(trimmed_condition("wake", 60.0, paper_trim=trims[60.0]))
    # eq. 10's force, and by default (the sub-model's metric) the hub's root shear
    for metric, load in (("eq10", "Fz"), (None, "Fz_hub")):
        rec = run_steps(rotor_fmu, 60.0, duration=2.0, model="wake", metric=metric)
        assert rec.metric == ("eq10" if metric else "hub")
        y = rec.y["eta_4c"]
        moved = math.hypot(y["Fz_4c"][-1], y["Fz_4s"][-1])
        assert moved == pytest.approx(auth[load][0], rel=0.05), load


def test_elastic_blade_fmu_outputs_and_exact_restore(rotor_fmu):
    # the elastic model publishes tip deflections and twist per blade; the modal states are part
    # of the saved state, so a restored run repeats bit for bit
    with Slave(rotor_fmu, "el") as f:
        f.initialize(airspeed=100.0 * KNOT, model="elastic")
        h = f.get("integrator_step") * 4
        t = 0.0
        for _ in range(8):
            f.step(t, h)
            t += h
        tips = [f.get(f"tip_flap_{i}") for i in range(1, 5)]
        assert all(0.01 < abs(v) < 0.5 for v in tips)
        assert abs(f.get("tip_twist_1")) > 1e-4
        blob = f.fmu.serializeFMUstate(f.fmu.getFMUstate())
        a = []
        for i in range(20):
            f.step(t + i * h, h)
            a.append((f.get("Fz_4c"), f.get("tip_twist_2")))
        f.fmu.setFMUstate(f.fmu.deSerializeFMUstate(blob))
        b = []
        for i in range(20):
            f.step(t + i * h, h)
            b.append((f.get("Fz_4c"), f.get("tip_twist_2")))
        assert a == b
    with Slave(rotor_fmu, "rigid") as f:  # rigid blades: the tip outputs are zero
        f.initialize(airspeed=100.0 * KNOT)
        assert f.get("tip_flap_1") == 0.0 and f.get("tip_twist_1") == 0.0


def test_flap_step_response_keeps_the_four_blade_symmetry(rotor_fmu):
    """A four-bladed rotor answers a flap step a quarter revolution later with the same
    harmonics, a quarter revolution later: the wake's inflow table is recomputed at every
    blade passage.  Recomputed once per revolution (before issue 25's identification work)
    the hub-Fz couplings of the vibration model at 80 kt differed by 28 % and 40 % of
    themselves for steps a quarter revolution apart, and no linear model could fit them all
    better than 69-76 %.  The tolerance, 1e-5 of each element's size, is the drift of the
    trimmed orbit itself (periodicity defect 1e-7; measured 1.8e-6 of the largest element over
    the quarter revolution's offset); within a passage (an eighth of a revolution) the
    responses still differ, by the update's own delay."""
    from cosim.sim.experiments import run_steps

    a = run_steps(rotor_fmu, 80.0, t_step=0.2, duration=1.6, model="vibration")
    quarter = 4 * a.sample_time  # 16 communication steps a revolution
    b = run_steps(rotor_fmu, 80.0, t_step=0.2 + quarter, duration=1.6 + quarter,
                  model="vibration")
    c = run_steps(rotor_fmu, 80.0, t_step=0.2 + quarter / 2, duration=1.6 + quarter / 2,
                  model="vibration")
    n = a.time.size
    for inp in ("eta_4c", "eta_4s"):
        for out in ("Fz_4c", "Fz_4s"):
            ya, yb, yc = a.y[inp][out], b.y[inp][out][4:4 + n], c.y[inp][out][2:2 + n]
            size = np.max(np.abs(ya))
            assert np.max(np.abs(yb - ya)) < 1e-5 * size, (inp, out)
            assert np.max(np.abs(yc - ya)) > 1e-4 * size  # an eighth: not a symmetry
