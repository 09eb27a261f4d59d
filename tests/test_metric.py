"""The vertical-force metric (eq. 10 or the hub's root shear) through identification, design,
the master and the summaries, and a model's own control pipeline (issue 25, items 2 and 3)."""

import json
import math
import shutil

import numpy as np
import pytest

from cosim.pipeline import Pipeline
from cosim.sim.metric import default_metric, resolve_metric, rotor_names, variant_folder


def test_metric_names_and_defaults():
    assert default_metric("paper") == "eq10"
    assert default_metric("vibration") == default_metric("vibration-rigid") == "hub"
    assert resolve_metric(None, "vibration") == "hub" and resolve_metric("eq10", "vibration")
    with pytest.raises(ValueError, match="metric: must be one of eq10, hub"):
        resolve_metric("root", "paper")
    # only the vertical force changes; the in-plane forces and moments are root loads anyway
    assert rotor_names(("Fz_4c", "Fz_4s", "Fx_4c", "Mx_4s", "Fz"), "hub") == (
        "Fz_hub_4c", "Fz_hub_4s", "Fx_4c", "Mx_4s", "Fz_hub")
    assert rotor_names(("Fz_4c", "Fz_4s"), "eq10") == ("Fz_4c", "Fz_4s")
    assert [variant_folder(m, x) for m, x in (("paper", "eq10"), ("paper", "hub"),
                                              ("vibration", "hub"), ("vibration", "eq10"))] \
        == ["", "paper-hub", "vibration", "vibration-eq10"]


def test_pipeline_variants_have_their_own_files(tmp_path):
    """The paper model on eq. 10 keeps every file name and setting (its artefacts stay
    fresh); a variant's plants, designs and controller FMUs are files of their own, whose
    stems are C identifiers (an FMU's stem is its model identifier)."""
    paper = Pipeline(tmp_path, progress=None)
    assert paper.variant == "" and paper.path("plants").name == "plants.json"
    assert paper.settings("controller") == {"design_speed_kt": 60.0}
    assert paper.settings("plants")["model"] == "paper"
    vib = Pipeline(tmp_path, progress=None, model="vibration")
    assert vib.metric == "hub"
    assert vib.path("plants").name == "plants_vibration.json"
    assert vib.path("hinf_tuned_fmu").name == "HinfControllerTuned_vibration.fmu"
    assert vib.path("trim") == paper.path("trim")  # every model's
    assert vib.path("rotor_fmu") == paper.path("rotor_fmu")
    assert vib.settings("controller") == {"design_speed_kt": 60.0, "model": "vibration",
                                          "metric": "hub"}
    other = Pipeline(tmp_path, progress=None, model="vibration-rigid", metric="eq10")
    assert other.path("hinf_fmu").stem == "HinfController_vibration_rigid_eq10"
    # a plants document of another metric is not this variant's
    vib.path("plants").write_text(json.dumps({"model": "vibration", "metric": "eq10",
                                              "conditions": [{"speed_kt": 60.0}]}))
    assert "another metric" in vib.check("plants")[1]


@pytest.fixture()
def project(tmp_path, session_build, monkeypatch):
    shutil.copytree(session_build, tmp_path / "build")
    monkeypatch.chdir(tmp_path)
    return tmp_path / "build"


class Recorder:
    """A Python controller that records what it is fed and commands nothing."""

    name = "recorder"

    def __init__(self):
        self.seen = []

    def reset(self):
        self.seen.clear()

    def step(self, t, h, measurements):
        self.seen.append((measurements["Fz_4c"], measurements["Fz_4s"]))
        return {"eta_4c": 0.0, "eta_4s": 0.0}


def test_hub_metric_feeds_the_root_shear_and_summarises_it(project):
    """On the paper model with ``metric="hub"``, the controller's Fz_4c, Fz_4s are the rotor's
    Fz_hub_4c, Fz_hub_4s (bit for bit, at the communication point each step starts from), the
    amplitude and the summary are the hub's, and the run's name says the metric."""
    import cosim

    rec = Recorder()
    res = cosim.run(speed_kt=100.0, controller=rec, duration_s=0.5, engage_s=0.2,
                    metric="hub", build=project, figures="")
    r = res.run
    fed = np.array(rec.seen)  # the object is stepped from its engagement on
    k = fed.shape[0]
    assert k == int(np.sum(r.time[:-1] >= 0.2 - 1e-9)) > 10
    np.testing.assert_array_equal(fed[:, 0], r.rotor["Fz_hub_4c"][-1 - k:-1])
    np.testing.assert_array_equal(fed[:, 1], r.rotor["Fz_hub_4s"][-1 - k:-1])
    assert r.metric == "hub" and r.meta["metric"] == "hub"
    np.testing.assert_array_equal(r.amplitude(), np.hypot(r.rotor["Fz_hub_4c"],
                                                          r.rotor["Fz_hub_4s"]))
    # the paper rotor's root shear carries a sixth of eq. 10's 4/rev at 100 kt
    eq10 = float(np.hypot(r.rotor["Fz_4c"][0], r.rotor["Fz_4s"][0]))
    assert res.summary()["baseline_Fz4_N"] < 0.5 * eq10
    assert res.summary()["metric"] == "hub" and "|Fz_hub_4|" in res.lines()[0]
    assert "_hub" in res.log.name


def test_vibration_model_has_its_own_control_pipeline(project):
    """The vibration model's plants identified on the hub's Fz, the tuned H-infinity designed
    on them and built into its own FMU, then run on the vibration rotor: >= 90 % hub-Fz
    reduction within 3 s with flaps below 2 deg at 60 kt (issue 25's check; measured 96.5 %,
    t90 1.57 s, 0.73 deg).  One speed keeps the test short (about 25 s)."""
    from cosim.sim.master import run_closed_loop

    before = {p.name: p.read_bytes() for p in project.iterdir() if p.is_file()}
    pipe = Pipeline(project, speeds_kt=(60.0,), progress=None, model="vibration")
    paths = pipe.ensure(["hinf_tuned_fmu"])
    # the paper model's artefacts untouched
    assert all((project / n).read_bytes() == b for n, b in before.items())
    plants = json.loads(paths["plants"].read_text())
    assert (plants["model"], plants["metric"]) == ("vibration", "hub")
    cond = plants["conditions"][0]
    assert len(cond["baseline_N"]) == 2 and math.hypot(*cond["baseline_N"]) > 300.0
    # the designs' plants: 8 poles behind the one-revolution window, every element >= 95 %
    # (measured 95.2-99.7 % here; 4 poles gave 82.4 % on the Fz_4c <- eta_4s coupling)
    assert plants["element_form"] == {"n_poles": 8, "window": 16}
    assert min(e["fit_percent"] for e in cond["elements"]) >= 95.0
    ctrl = json.loads(paths["controller_tuned"].read_text())
    assert (ctrl["model"], ctrl["metric"]) == ("vibration", "hub")
    # the sampled loop on its (validated, docs/model.md) plant is stable over the actuator set
    from controller.hinf import load_controller
    from controller.plants import load_models
    from controller.sampled import actuator_set_growth, sampled_plant

    G = sampled_plant(load_models(paths["plants"])[0], cond["elements"][0]["form"]
                      ["sample_time_s"])
    K = load_controller(ctrl)
    growth = [actuator_set_growth(G, K, g, math.radians(ph))
              for g in (0.5, 1.0, 2.0) for ph in (-60.0, 0.0, 60.0)]
    assert max(growth) < 0.0, growth
    assert paths["hinf_tuned_fmu"].name == "HinfControllerTuned_vibration.fmu"
    run = run_closed_loop(paths["rotor_fmu"], paths["hinf_tuned_fmu"], 60.0, 6.0, 2.0,
                          model="vibration")
    from cosim.studies.metrics import summarise

    s = summarise(run, 2 * math.pi / run.meta["omega_rad_s"])
    assert s["metric"] == "hub"
    assert s["reduction_percent"] >= 90.0
    assert s["t90_s"] is not None and s["t90_s"] <= 3.0
    assert s["max_eta_deg"] <= 2.0
    # judged on the hub's force; eq. 10's is not what this design minimises
    assert s["loads"]["Fz_hub"]["reduction_percent"] == pytest.approx(s["reduction_percent"],
                                                                       abs=1e-9)
