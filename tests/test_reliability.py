"""Issue 14: bad input, interruption, stale artefacts, concurrent builds, figures, benchmarks.

Every CLI test runs ``python -m cosim.cli`` as a subprocess in its own folder and checks the
exit code, the message and the files left behind.  The folders with a ``build/`` get the
session's artefacts (FMUs, trim table, plants, controller), copied without stamps: the
pipeline adopts them, so no test trims, identifies or designs from scratch.
"""

import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from obc_cli import default_sigint, obc, one_line_error

from cosim.sim.master import CoSimError, read_log, run_closed_loop

ROOT = Path(__file__).resolve().parents[1]


def _obc(cwd: Path, *args, timeout: float = 120.0) -> subprocess.CompletedProcess:
    return obc(cwd, *args, timeout=timeout)



@pytest.fixture
def project(tmp_path, session_build):
    """A working folder whose build/ holds the session's artefacts."""
    shutil.copytree(session_build, tmp_path / "build")
    return tmp_path


# ---------------------------------------------------------------------------- 1. bad speeds
@pytest.mark.parametrize("args, option", [
    (("run", "--speed", "-10"), "--speed -10"),
    (("run", "--speed", "400"), "--speed 400"),
    (("run", "--speed", "nan"), "--speed nan"),
    (("campaign", "--speeds", "400"), "--speeds 400"),
])
def test_bad_speed_is_refused_before_anything_is_built(tmp_path, args, option):
    r = _obc(tmp_path, *args)
    one_line_error(r, args[0], option, "0..200 kt")
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "build").exists()  # refused before the pipeline started


def test_master_surfaces_the_fmus_own_error(rotor_fmu, controller_fmu, tmp_path):
    # the rotor FMU's trim does not converge at 400 kt and says so; the master passes it on
    with pytest.raises(CoSimError, match=r"rotor FMU failed .*trim at 400 kt did not converge"):
        run_closed_loop(rotor_fmu, controller_fmu, 400.0, 0.1)
    # a parameter the FMU rejects at initialisation: its own message, no ZeroDivisionError
    with pytest.raises(CoSimError, match=r"flap_limit: must be > 0"):
        run_closed_loop(rotor_fmu, controller_fmu, 60.0, 0.1, rotor_params={"flap_limit": -1})
    # non-finite or negative input: ValueError naming it, before any FMU is loaded
    for kw, name in (({"speed_kt": math.nan}, "speed_kt"), ({"speed_kt": -5.0}, "speed_kt"),
                     ({"duration": -1.0}, "duration"), ({"log_every": 0}, "log_every")):
        with pytest.raises(ValueError, match=name):
            run_closed_loop(tmp_path / "missing.fmu", tmp_path / "missing.fmu", **kw)


# ---------------------------------------------------------------------------- 2. bad times
@pytest.mark.parametrize("args, words", [
    (("run", "--duration", "0"), ("--duration 0", "> 0 s")),
    (("run", "--duration", "-1"), ("--duration -1", "> 0 s")),
    (("run", "--engage", "100", "--duration", "5"), ("--engage 100", "never engage")),
    (("run", "--log-every", "0"), ("--log-every 0", ">= 1")),
    (("export-ssp", "--speed", "-5"), ("--speed -5", "0..200 kt")),
])
def test_bad_times_are_refused_and_the_good_log_stays(tmp_path, args, words):
    runs = tmp_path / "build" / "runs"
    runs.mkdir(parents=True)
    good = runs / "100kt.csv"
    good.write_text("time,Fz\n0,1\n")
    r = _obc(tmp_path, *args)
    one_line_error(r, args[0], *words)
    assert good.read_text() == "time,Fz\n0,1\n"
    assert sorted(p.name for p in (tmp_path / "build").rglob("*")) == ["100kt.csv", "runs"]


# ---------------------------------------------------------------------------- 3. SIGINT
def test_ctrl_c_stops_the_run_cleanly(project):
    """SIGINT to the whole process group, as a terminal's Ctrl-C: the CSV helper keeps
    writing, the master stops at the next step, exit 130, no traceback."""
    env = {k: v for k, v in os.environ.items() if k != "OBC_TRACEBACK"}
    # the run is named by its non-default duration: it never overwrites the default run's log
    log = project / "build" / "runs" / "100kt_dur2000s.csv"
    # 2000 s would take about 25 s here: it is interrupted long before its end
    proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", "--duration", "2000"],
                            cwd=project, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=default_sigint)
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 60:
            if log.exists() and log.stat().st_size > 100_000:  # stepping and logging
                break
            if proc.poll() is not None:
                break
            time.sleep(0.05)
        assert proc.poll() is None, proc.communicate()
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, (out, err)
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert re.search(r"obc run: interrupted at t = [0-9.]+ s of 2000 s", err), err
    meta = json.loads(log.with_suffix(".json").read_text())
    assert meta["status"] == "interrupted"
    names, data = read_log(log)
    # the log holds every communication point up to the interruption, and nothing after
    h = meta["communication_step_s"]
    assert data.shape[0] == int(round(meta["interrupted_at_s"] / h)) + 1
    assert data[-1, 0] == pytest.approx(meta["interrupted_at_s"], rel=1e-12)
    assert np.all(np.isfinite(data[:, names.index("Fz")]))
    assert 0 < meta["interrupted_at_s"] < 2000
    assert not list((project / "build" / "figures").glob("run_*"))  # no figures of it


def test_ctrl_c_during_a_local_campaign(project):
    """Ctrl-C (SIGINT to the process group: client, LocalCluster workers, CSV helpers) after
    the first run finished: exit 130, one line naming finished and cancelled runs, no worker
    tracebacks, no campaign.json."""
    pytest.importorskip("distributed")
    env = {k: v for k, v in os.environ.items() if k != "OBC_TRACEBACK"}
    speeds = ["0", "20", "40", "60", "80", "100"]
    proc = subprocess.Popen([sys.executable, "-u", "-m", "cosim.cli", "campaign", "--speeds",
                             *speeds, "--duration", "2", "--engage", "1", "--workers", "1"],
                            cwd=project, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=default_sigint)
    try:
        for line in proc.stdout:
            if "kt done" in line:
                os.killpg(proc.pid, signal.SIGINT)
                break
        out, err = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith("obc campaign: interrupted"), err
    assert "finished: " in lines[0] and "cancelled the runs at" in lines[0]
    assert not (project / "build" / "campaign.json").exists()


def test_ctrl_c_elsewhere_is_one_line_and_130(monkeypatch, capsys):
    import cosim.cli as cli

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "cmd_compare", interrupted)
    monkeypatch.delenv("OBC_TRACEBACK", raising=False)
    assert cli.main(["compare"]) == 130
    err = capsys.readouterr().err.strip()
    assert err.startswith("obc compare: interrupted") and "Traceback" not in err


# ---------------------------------------------------------------------------- 4. Dask
def test_unreachable_scheduler_is_one_line_within_the_timeout(tmp_path):
    t0 = time.monotonic()
    r = _obc(tmp_path, "campaign", "--scheduler", "tcp://127.0.0.1:1", "--connect-timeout",
             "2", "--duration", "2", "--engage", "1")
    wall = time.monotonic() - t0
    one_line_error(r, "campaign", "tcp://127.0.0.1:1", "within 2 s")
    # port 1 refuses at once; the bound is the 2 s timeout plus the interpreter start
    assert wall < 10
    assert not (tmp_path / "build").exists()


def test_scheduler_timeout_names_the_address():
    import socket

    from cosim.cluster import check_scheduler
    from cosim.errors import SchedulerUnreachable

    with socket.socket() as srv:  # a port that listens but is no Dask scheduler: refused
        srv.bind(("127.0.0.1", 0))
        srv.listen(1)
        port = srv.getsockname()[1]
        t0 = time.monotonic()
        with pytest.raises(SchedulerUnreachable, match=f"127.0.0.1:{port} is not a Dask "
                           "scheduler: no Dask handshake within 1 s"):
            check_scheduler(f"tcp://127.0.0.1:{port}", 1.0)
        assert time.monotonic() - t0 < 5  # the TCP check and the handshake, 1 s each at most
    with pytest.raises(SchedulerUnreachable, match=f"tcp://127.0.0.1:{port} within 1 s"):
        check_scheduler(f"tcp://127.0.0.1:{port}", 1.0)


def test_an_http_server_is_not_taken_for_a_scheduler(tmp_path):
    """--scheduler at a port where an HTTP server listens: one line, exit 2, within the
    timeout (it used to hang: the old check only opened a TCP connection)."""
    import http.server
    import threading

    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    try:
        address = f"tcp://127.0.0.1:{srv.server_address[1]}"
        t0 = time.monotonic()
        r = _obc(tmp_path, "campaign", "--scheduler", address, "--connect-timeout", "2",
                 "--duration", "2", "--engage", "1")
        assert time.monotonic() - t0 < 30
    finally:
        srv.shutdown()
    one_line_error(r, "campaign", "is not a Dask scheduler")
    assert not (tmp_path / "build").exists()


# ---------------------------------------------------------------------------- 5. staleness
def test_steps_per_rev_is_validated_and_used(project):
    r = _obc(project, "--steps-per-rev", "0", "run")
    one_line_error(r, "run", "--steps-per-rev 0", "8..2048")
    r = _obc(project, "--steps-per-rev", "24", "run")
    one_line_error(r, "run", "multiple of 16")
    r = _obc(project, "--steps-per-rev", "32", "run", "--duration", "0.5", "--engage", "0.2")
    assert r.returncode == 0, r.stderr
    meta = json.loads((project / "build" / "runs" / "100kt_engage0.2s_dur0.5s_n32.json"
                       ).read_text())
    assert meta["steps_per_rev"] == 32 and meta["substeps"] == 2
    # the communication step stays 1/16 revolution whatever the grid
    rev = 2 * math.pi / meta["omega_rad_s"]
    assert meta["communication_step_s"] == pytest.approx(rev / 16, rel=1e-12)
    # the build's FMUs were adopted, not rebuilt
    assert "[1/" not in r.stdout


def test_changed_or_corrupt_controller_json_is_noticed(project):
    from cosim.pipeline import Pipeline

    build = project / "build"
    pipe = Pipeline(build, progress=None)
    plan = pipe.plan(["hinf_fmu"])
    assert [v for _, v, _ in plan] == ["adopt"] * 5  # session artefacts, no stamps yet
    pipe.ensure(["hinf_fmu", "hhc_fmu"])
    assert {v for _, v, _ in pipe.plan(["hinf_fmu", "hhc_fmu"])} == {"fresh"}
    old_fmu = (build / "HinfController.fmu").read_bytes()
    # a valid hand edit: kept, and the controller FMU made from it is rebuilt
    ctrl = json.loads((build / "controller.json").read_text())
    ctrl["note"] = "edited by hand"
    (build / "controller.json").write_text(json.dumps(ctrl))
    plan = dict((n, (v, why)) for n, v, why in pipe.plan(["hinf_fmu"]))
    assert plan["controller"][0] == "edited"
    assert plan["hinf_fmu"] == ("stale", "controller.json changed")
    pipe.ensure(["hinf_fmu"])
    assert (build / "HinfController.fmu").read_bytes() != old_fmu
    assert {v for _, v, _ in pipe.plan(["hinf_fmu"])} == {"fresh"}
    # corrupt: the design is redone (reason names the file and the parse error)
    (build / "controller.json").write_text("")
    plan = dict((n, (v, why)) for n, v, why in pipe.plan(["hinf_fmu"]))
    assert plan["controller"][0] == "stale"
    assert "controller.json is not valid JSON" in plan["controller"][1]
    assert plan["hinf_fmu"] == ("stale", "controller.json is remade first")
    # an explicit corrupt input to build-fmus: one line naming the file and the fix
    (project / "bad.json").write_text("{")
    r = _obc(project, "build-fmus", "--controller", "bad.json", "--dest", "other")
    line = one_line_error(r, "build-fmus", "bad.json is not valid JSON", "fix it")
    assert "Expecting" in line
    assert not (project / "other").exists()


def test_trim_merges_and_the_rotor_fmu_follows(project):
    from cosim.pipeline import Pipeline

    build = project / "build"
    pipe = Pipeline(build, progress=None)
    pipe.ensure(["rotor_fmu"])  # adopt
    before = json.loads((build / "trim.json").read_text())["conditions"]
    r = _obc(project, "trim", "--speeds", "30")
    assert r.returncode == 0, r.stderr
    after = json.loads((build / "trim.json").read_text())["conditions"]
    assert [c["speed_kt"] for c in after] == [0.0, 20.0, 30.0, 40.0, 60.0, 80.0, 100.0]
    # the speeds it had are kept as they were, bit for bit
    old = {c["speed_kt"]: c for c in before}
    assert all(c == old[c["speed_kt"]] for c in after if c["speed_kt"] != 30.0)
    plan = dict((n, (v, why)) for n, v, why in pipe.plan(["rotor_fmu"]))
    assert plan["trim"][0] == "fresh"
    assert plan["rotor_fmu"] == ("stale", "trim.json changed")
    # a table at another grid is not merged into the pipeline's: one line, file untouched
    r = _obc(project, "--steps-per-rev", "32", "trim", "--speeds", "30")
    one_line_error(r, "trim", "build/trim.json holds trims at 64", "--out")
    assert json.loads((build / "trim.json").read_text())["conditions"] == after


# ---------------------------------------------------------------------------- 6. concurrency
def test_two_builds_at_once_share_the_lock(project):
    build = project / "build"
    (build / "HinfController.fmu").unlink()
    env = {k: v for k, v in os.environ.items() if k != "OBC_TRACEBACK"}
    # two commands that need the FMUs at once (as two `obc run`, without sharing a log)
    procs = [subprocess.Popen([sys.executable, "-m", "cosim.cli", "export-ssp", "--out",
                               f"loop{i}.ssp"], cwd=project, env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for i in range(2)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    assert all((project / f"loop{i}.ssp").stat().st_size > 100_000 for i in range(2))
    built = [o for o, _ in outs if "H-infinity controller FMU (build/HinfController.fmu" in o]
    assert len(built) == 1, outs  # one built it, the other found it fresh
    # the announced number of steps is the number of steps run
    steps = re.findall(r"^\[(\d+)/(\d+)\] ", built[0], re.M)
    assert [int(k) for k, _ in steps] == list(range(1, len(steps) + 1))
    assert {int(n) for _, n in steps} == {len(steps)}
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(build / "HinfController.fmu")) == []
    assert not [p for p in build.iterdir() if ".tmp" in p.name]


# ---------------------------------------------------------------------------- 7. figures
def test_run_figures_are_one_per_run_and_say_what_ran(rotor_fmu, controller_fmu, hhc_fmu,
                                                        tmp_path):
    from cosim.plots.run import plot_run, run_label

    names = set()
    for ctrl, key, enabled in ((controller_fmu, "hinf", True), (hhc_fmu, "hhc", True),
                               (controller_fmu, "hinf", False)):
        run = run_closed_loop(rotor_fmu, ctrl, 100.0, 0.6, engage_time=0.2, enabled=enabled)
        label = run_label(run, key)
        if enabled:
            assert {"hinf": "H-infinity", "hhc": "HHC"}[key] in label and "engaged" in label
        else:
            assert "open loop" in label and "engaged" not in label
        paths = plot_run(run, tmp_path, 100.0, controller=key)
        assert all(p.stat().st_size > 10_000 for p in paths)
        names |= {p.name for p in paths}
    assert names == {f"run_100kt_{t}_{k}.png" for t in ("hinf", "hhc", "open")
                     for k in ("harmonics", "Fz")}


# ---------------------------------------------------------------------------- 8. benchmarks
#: the benchmarks of issue 14 (bench/fuzz_fmus.py came later, from another issue)
BENCHES = ("campaign_cluster.py", "cosim_speed.py", "fmu_overhead.py", "hinf_speed.py",
           "identify_speed.py", "native_fmu_speed.py", "rotor_speed.py", "vibration_speed.py")


def _bench_verdict_templates(path: Path) -> list[str]:
    """The f-string templates (values as ``{}``) of the print calls in a benchmark that
    say ``measured``."""
    import ast

    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if (isinstance(node, ast.Call) and getattr(node.func, "id", None) == "print"
                and node.args and isinstance(node.args[0], ast.JoinedStr)):
            t = "".join(v.value if isinstance(v, ast.Constant) else "{}"
                        for v in node.args[0].values)
            if "measured" in t:
                out.append(t)
    return out


def test_benchmarks_end_with_one_uniform_line():
    """Each benchmark's verdict lines read ``NAME: measured X, target Y, PASS|FAIL`` (with
    the direction, "higher/lower is better", in NAME and a comparison in the target)."""
    form = re.compile(r"[^:]+[(; ](higher|lower) is better\): measured \{\}[^,]*, "
                      r"target (>=|<=) [^,]+, \{\}")
    for name in BENCHES:
        path = ROOT / "bench" / name
        templates = _bench_verdict_templates(path)
        assert templates, path.name
        for t in templates:
            m = form.fullmatch(t)
            assert m, (path.name, t)
            # the comparison matches the direction
            assert (m.group(1), m.group(2)) in (("higher", ">="), ("lower", "<=")), t


def test_unstamped_rotor_fmu_from_other_sources_is_rebuilt(project):
    # an FMU left in build/ by another version has no stamp: adopted only when its bundled
    # rotor core is byte for byte this tree's fmu_rotor, otherwise remade (a stale FMU
    # without the current parameters would fail later with no clue)
    import zipfile

    from cosim.pipeline import Pipeline

    build = project / "build"
    pipe = Pipeline(build, progress=None)
    assert dict((n, v) for n, v, _ in pipe.plan(["rotor_fmu"]))["rotor_fmu"] == "adopt"
    fmu = build / "EC145Rotor.fmu"
    with zipfile.ZipFile(fmu) as zf:
        items = {n: zf.read(n) for n in zf.namelist()}
    items["resources/ec145rotor_core/station/kernel.py"] += b"\n# another version\n"
    with zipfile.ZipFile(fmu, "w") as zf:
        for n, data in items.items():
            zf.writestr(n, data)
    plan = dict((n, (v, why)) for n, v, why in pipe.plan(["rotor_fmu"]))
    assert plan["rotor_fmu"][0] == "stale"
    assert "other rotor sources (station/kernel.py differs)" in plan["rotor_fmu"][1]
