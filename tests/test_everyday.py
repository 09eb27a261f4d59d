"""Issue 23, everyday use: the first run builds only what it needs, explicit builds undo
nothing, runs never overwrite each other, bad inputs end in one line, summaries and figures
show the transient, t90 and the steady-state target.

The CLI tests run ``python -m cosim.cli`` in a folder whose ``build/`` holds the session's
artefacts (copied without stamps: the pipeline adopts them) and check the exit code, the
message and what is left on disk.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from obc_cli import default_sigint, obc, one_line_error

ROOT = Path(__file__).resolve().parents[1]


def _obc(cwd: Path, *args, timeout: float = 180.0) -> subprocess.CompletedProcess:
    return obc(cwd, *args, timeout=timeout)



def _tree(folder: Path) -> dict:
    """{relative path: bytes} of every file under ``folder`` (what 'nothing overwritten'
    compares)."""
    return {p.relative_to(folder).as_posix(): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture
def project(tmp_path, session_build):
    shutil.copytree(session_build, tmp_path / "build")
    return tmp_path


# ---------------------------------------------------------------------------- 1. first run
def test_the_default_job_needs_no_all_loads_identification(tmp_path):
    """`obc run`, `obc campaign` and `obc compare` (the Fz problem) need the 2x2 models only;
    the 10x6 fit is made for --loads all alone."""
    from cosim.api import pipeline
    from cosim.sim.controllers import for_loads

    pipe = pipeline(tmp_path / "build")
    for name in ("hinf", "hinf-tuned", "hhc", "hhc-rls"):
        need = pipe.closure(["rotor_fmu", for_loads(name, "fz")[0]])
        assert "plants_all" not in need, (name, need)
    assert set(pipe.closure(["rotor_fmu", "hinf_fmu"])) == {
        "trim", "rotor_fmu", "plants", "controller", "hinf_fmu"}
    for name in ("hinf", "hhc", "hhc-rls"):
        assert "plants_all" in pipe.closure([for_loads(name, "all")[0]])


# ---------------------------------------------------------------------------- 2. builds
def test_an_explicit_controller_document_gets_its_own_fmu(project):
    build = project / "build"
    before = _tree(build)
    doc = json.loads((build / "controller.json").read_text())
    (project / "my_design.json").write_text(json.dumps(doc))
    r = _obc(project, "build-fmus", "--controller", "my_design.json")
    assert r.returncode == 0, r.stderr
    fmu = build / "HinfController_my_design.fmu"
    assert fmu.exists() and "HinfController_my_design.fmu" in r.stdout
    after = _tree(build)
    assert {k: v for k, v in after.items() if k in before} == before  # nothing replaced
    assert set(after) - set(before) == {"HinfController_my_design.fmu"}
    # and the next run uses the pipeline's FMUs as they were: nothing is remade
    from cosim.api import pipeline

    plan = pipeline(build).plan(["rotor_fmu", "hinf_fmu"])
    assert {v for _, v, _ in plan} <= {"fresh", "adopt"}, plan


def test_a_missing_controller_document_is_an_error(project):
    before = _tree(project / "build")
    r = _obc(project, "build-fmus", "--controller", "/nonexistent.json")
    one_line_error(r, "build-fmus", "/nonexistent.json", "no such controller document")
    assert _tree(project / "build") == before


def test_identifying_one_more_speed_merges_into_the_plants(project):
    build = project / "build"
    old = json.loads((build / "plants.json").read_text())
    r = _obc(project, "identify", "--speeds", "55")
    assert r.returncode == 0, r.stderr
    new = json.loads((build / "plants.json").read_text())
    speeds = [c["speed_kt"] for c in new["conditions"]]
    assert speeds == sorted({c["speed_kt"] for c in old["conditions"]} | {55.0})
    same = {c["speed_kt"]: c for c in old["conditions"]}
    assert all(c == same[c["speed_kt"]] for c in new["conditions"] if c["speed_kt"] != 55.0)
    from cosim.api import pipeline

    # the design made from it stays valid: it is not redone for the extra speed
    verdicts = dict((n, v) for n, v, _ in pipeline(build).plan(["hinf_fmu"]))
    assert verdicts["plants"] == "fresh", verdicts


# ---------------------------------------------------------------------------- 3. run names
def test_runs_with_other_settings_do_not_overwrite_each_other(project):
    runs = project / "build" / "runs"
    r1 = _obc(project, "run", "--duration", "1.5", "--engage", "0.5")
    r2 = _obc(project, "run", "--duration", "1.5", "--engage", "1")
    r3 = _obc(project, "run", "--duration", "1.5", "--engage", "1", "--name", "mine")
    for r in (r1, r2, r3):
        assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in runs.glob("*.csv"))
    assert names == ["100kt_engage0.5s_dur1.5s.csv", "100kt_engage1s_dur1.5s.csv",
                     "mine.csv"], names
    side = json.loads((runs / "100kt_engage0.5s_dur1.5s.json").read_text())
    assert side["engage_time_s"] == 0.5 and side["name"] == "100kt_engage0.5s_dur1.5s"
    figs = sorted(p.name for p in (project / "build" / "figures").glob("run_*"))
    assert "run_mine_harmonics.png" in figs and "run_100kt_hinf_engage1s_dur1.5s_Fz.png" in figs


def test_settings_suffix_distinguishes_every_setting():
    from cosim.sim.master import Actuator
    from cosim.studies.metrics import settings_suffix

    assert settings_suffix() == ""
    variants = [dict(engage_s=7.000001), dict(duration_s=30.0), dict(steps_per_rev=128),
                dict(log_every=2), dict(log_every_step=True)]
    names = {settings_suffix(**v) for v in variants}
    names |= {settings_suffix(Actuator(gain=0.9)), settings_suffix(Actuator(phase_rad=0.1))}
    assert len(names) == len(variants) + 2 and "" not in names


# ---------------------------------------------------------------------------- 4. bad inputs
def test_a_huge_duration_is_refused_before_anything_is_allocated(tmp_path):
    r = _obc(tmp_path, "run", "--duration", "1e9")
    one_line_error(r, "run", "--duration 1e+09", "GiB", "run at most")
    assert not (tmp_path / "build").exists()


def test_one_envelope_message_for_every_command(tmp_path):
    """export-ssp and run name the same envelope, whatever the speed."""
    msgs = set()
    for cmd, speed in (("export-ssp", "400"), ("export-ssp", "250"), ("run", "400")):
        line = one_line_error(_obc(tmp_path, cmd, "--speed", speed), cmd)
        msgs.add(line.split(": must be ")[1])
    assert msgs == {"an airspeed in 0..200 kt"}
    from cosim.sim.ssp import check_loop

    check_loop(170.0, 7.0, 20.0, 0.01)  # inside the envelope: accepted


def test_a_read_only_build_folder_is_named_as_such(project):
    build = project / "build"
    (build / "EC145Rotor.fmu").unlink()  # something to build
    os.chmod(build, 0o555)
    try:
        if os.access(build, os.W_OK):
            pytest.skip("running as a user who may write anywhere (root): no read-only test")
        r = _obc(project, "run", "--duration", "1")
    finally:
        os.chmod(build, 0o755)
    one_line_error(r, "run", "build", "not writable")
    assert ".pipeline.lock" not in r.stderr


def test_a_read_only_file_system_is_named_as_such(tmp_path, monkeypatch):
    """The same, where root may write anywhere: the error the OS gives for a read-only file
    system (EROFS) becomes one line naming the folder."""
    import errno

    from cosim.errors import UsageError
    from cosim.pipeline import Pipeline

    def refuse(*a, **k):
        raise OSError(errno.EROFS, "Read-only file system")

    pipe = Pipeline(tmp_path / "build", progress=None)
    monkeypatch.setattr(Path, "mkdir", refuse)
    with pytest.raises(UsageError, match="build is read-only"):
        with pipe.lock():
            pass


@pytest.mark.parametrize("delay_s", [0.8, 2.5, 5.0])
def test_ctrl_c_is_honoured_in_every_phase_of_compare(project, delay_s):
    """SIGINT to the process group of `obc compare` at several moments (the pipeline, the
    cluster starting, the runs): always exit 130 and one line, never a run to the end."""
    pytest.importorskip("distributed")
    env = {k: v for k, v in os.environ.items() if k != "OBC_TRACEBACK"}
    proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "compare", "--speeds", "60",
                             "100", "--duration", "30", "--engage", "1"], cwd=project, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=default_sigint)
    try:
        time.sleep(delay_s)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, (proc.returncode, out, err)
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1 and "interrupted" in lines[0], err
    assert not (project / "build" / "compare.json").exists()


# ---------------------------------------------------------------------------- 5. summaries
def test_short_runs_and_engagement_at_zero_summarise_what_they_have(project):
    r = _obc(project, "run", "--duration", "0.5", "--engage", "0.1")
    assert r.returncode == 0, r.stderr
    assert "0.1 s before engagement" in r.stdout and "last 0.4 s, after engagement" in r.stdout
    assert "0x real time" not in r.stdout
    r = _obc(project, "run", "--duration", "1", "--engage", "0")
    assert r.returncode == 0, r.stderr
    assert "at the start (the trimmed orbit)" in r.stdout
    assert "second before 0 s" not in r.stdout


def test_the_summary_and_sidecar_report_transient_t90_and_target(rotor_fmu, controller_fmu,
                                                                hinf_design):
    from cosim.sim.master import run_closed_loop
    from cosim.studies.metrics import RunResult, target_amplitude

    run = run_closed_loop(rotor_fmu, controller_fmu, 100.0, 12.0, engage_time=1.0)
    # the target is |S(0) z0| of the evaluation nearest the speed (S(0) = I: no reduction)
    z0 = [run.rotor["Fz_4c"][0], run.rotor["Fz_4s"][0]]
    doc = {"evaluation": [{"speed_kt": 60.0, "S0": (0.5 * np.eye(2)).tolist()},
                          {"speed_kt": 100.0, "S0": np.eye(2).tolist()}]}
    assert target_amplitude(doc, 90.0, z0) == pytest.approx(float(np.hypot(*z0)))
    assert target_amplitude(doc, 70.0, z0) == pytest.approx(0.5 * float(np.hypot(*z0)))
    assert target_amplitude(hinf_design.to_json(), 100.0, z0) is None  # no evaluation
    res = RunResult(run, "hinf", "paper", None, [], 1.0, target_N=0.3 * float(np.hypot(*z0)))
    s = res.summary()
    amp = run.amplitude()
    assert s["peak_over_baseline"] == pytest.approx(amp[run.time >= 1.0].max()
                                                    / s["baseline_Fz4_N"])
    k = np.flatnonzero((run.time >= 1.0) & (amp <= s["baseline_Fz4_N"]
                                            * (1 - 0.9 * 0.7)))
    assert s["t90_s"] == (pytest.approx(run.time[k[0]] - 1.0) if k.size else None)
    text = "\n".join(res.lines())
    assert "steady-state target" in text and "peak after engagement" in text


def test_log_every_step_resolves_the_blade_passage(project):
    r = _obc(project, "run", "--duration", "0.5", "--engage", "0.2", "--log-every-step")
    assert r.returncode == 0, r.stderr
    side = json.loads((project / "build" / "runs" / "100kt_engage0.2s_dur0.5s_steps.json")
                      .read_text())
    rev = 2 * np.pi / side["omega_rad_s"]
    assert side["substeps"] == 1
    assert rev / side["communication_step_s"] == pytest.approx(side["steps_per_rev"])
    assert "summary" in side and side["summary"]["baseline_Fz4_N"] > 100.0


def test_no_dependency_warning_reaches_the_user(rotor_models):
    from controller.hinf import design

    with warnings.catch_warnings():
        warnings.simplefilter("error", FutureWarning)
        design([m for m in rotor_models if m.speed_kt == 60.0][0])
