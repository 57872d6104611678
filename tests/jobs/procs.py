"""Helpers of the signal tests: run ``python -m cnnav`` with its worker pids recorded, wait
for a condition, tell whether a process is still alive (a zombie is not)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from waiting import until


def start(args: list[str], pid_file: Path) -> subprocess.Popen:
    """``python -m cnnav ARGS`` in its own session (so a group signal is like a terminal's
    Ctrl-C); its workers append their pids to ``pid_file``."""
    env = {**os.environ, "CNNAV_WORKER_PIDS": str(pid_file)}
    return subprocess.Popen(
        [sys.executable, "-m", "cnnav", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
    )


def compare_args(config: Path, out: Path, *sets: str) -> list[str]:
    """``cnnav compare`` arguments of the signal tests: one seed, two workers, the learning
    log written, no figures, and ``--set`` for each of ``sets``."""
    return ["compare", "-c", str(config), "--seeds", "1", "--jobs", "2", "--out",
            str(out), "--logs", "--no-figures", *[a for s in sets for a in ("--set", s)]]


def pids(pid_file: Path) -> list[int]:
    return [int(x) for x in pid_file.read_text().split()] if pid_file.exists() else []


def alive(pid: int) -> bool:
    """Whether ``pid`` runs (exists and is not a zombie), from /proc."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def none_alive(pid_list: list[int], timeout: float = 10.0) -> bool:
    """Whether every process of ``pid_list`` is gone within ``timeout`` seconds."""
    return until(lambda: not any(alive(p) for p in pid_list), timeout, 0.05)
