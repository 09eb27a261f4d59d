"""Test tool: ``obc`` run as a user runs it, and the check of a one-line error."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path


def obc(cwd: Path, *args, timeout: float = 180.0) -> subprocess.CompletedProcess:
    """``python -m cosim.cli ARGS`` in ``cwd`` (without ``OBC_TRACEBACK``), captured."""
    env = {k: v for k, v in os.environ.items() if k != "OBC_TRACEBACK"}
    return subprocess.run([sys.executable, "-m", "cosim.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


def one_line_error(r: subprocess.CompletedProcess, command: str, *words: str) -> str:
    """Exit code 2, one stderr line ``obc <command>: error: ...`` holding ``words``."""
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith(f"obc {command}: error: "), r.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def default_sigint() -> None:
    """``preexec_fn`` of a child that is sent SIGINT: the default disposition, so that Python
    turns it into KeyboardInterrupt.  A test run started as a background job of a
    non-interactive shell has SIGINT ignored, the child inherits that, and Python then leaves
    it ignored (as a background job should)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
