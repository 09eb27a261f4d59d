"""The command line and the examples run and write what they promise."""

import json
import math
import runpy
import sys
from pathlib import Path

import pytest

from cosim.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_obc_trim_writes_table(tmp_path, capsys):
    out = tmp_path / "trim.json"
    assert main(["trim", "--speeds", "0", "60", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert [c["speed_kt"] for c in data["conditions"]] == [0.0, 60.0]
    for c in data["conditions"]:
        for key in ("theta_0", "theta_1c", "theta_1s", "alpha_shaft", "Fz_mean", "residual",
                    "Fz4_amplitude"):
            assert math.isfinite(c[key]), key
        assert c["residual"] < 1e-6
        assert len(c["x0"]) == 24
    assert "60" in capsys.readouterr().out


def test_obc_run_open_loop(tmp_path, capsys):
    trim_path = tmp_path / "trim.json"
    assert main(["trim", "--speeds", "100", "--out", str(trim_path)]) == 0
    assert main(["run", "--no-control", "--duration", "1", "--trim", str(trim_path),
                 "--figures", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "4/rev |Fz_4|" in out
    assert (tmp_path / "openloop_100kt.png").stat().st_size > 10_000


def test_trim_error_is_reported(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["trim", "--speeds", "abc"])


def test_flap_step_example(tmp_path):
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        mod = runpy.run_path(str(ROOT / "examples" / "flap_step.py"))
        amp = mod["main"](60.0, tmp_path / "step.png")
    finally:
        sys.path.pop(0)
    assert 4000 < amp < 6000
    assert (tmp_path / "step.png").exists()
