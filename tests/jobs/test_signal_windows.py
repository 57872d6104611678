"""SIGTERM at any moment of a real ``cnnav compare``'s start (issue 26: at 0.9 s it was the
default death, leaving a run directory with only ``config.yaml`` or a stray temporary file):
while the command line's modules are imported, while the config is read, while the run
directories are made. Every time: exit 143, no traceback, and no half-made directory: none
at all, or one whose every run says ``interrupted`` (the compare's and its learning run's)
without a temporary file. (The same in this process, to the action: tests/test_signals.py.)
"""

import json
import os
import signal
import time

import pytest
from procs import compare_args, start

pytestmark = pytest.mark.slow  # started first (see tests/conftest.py)

#: when each run is sent its SIGTERM: while the command line's modules are imported (a fresh
#: process takes ~0.5 s of CPU for them), as soon as the compare's run directory is there
#: (the issue's "only config.yaml"), as soon as its learning run's directory is
MOMENTS = {
    "importing": lambda out, t: time.monotonic() - t > 0.25,
    "run directory": lambda out, t: out.exists(),
    "learning run": lambda out, t: (out / "learn" / "seed-0").exists(),
}


def test_sigterm_at_any_moment_of_the_start_leaves_no_half_made_run(tmp_path,
                                                                   default_config_path):
    procs = {}
    for moment in MOMENTS:  # all at once: the waits overlap
        out = tmp_path / moment.replace(" ", "-")
        args = compare_args(default_config_path, out, "learning.max_actions=200000",
                            "test.headings_deg=[0]", "test.third_arena=null")
        args[args.index("--jobs") + 1] = "1"  # everything in the parent: no pool to start
        procs[moment] = [start(args, tmp_path / "pids"), out, time.monotonic()]
    waiting = set(MOMENTS)
    while waiting:
        for moment in list(waiting):
            proc, out, t0 = procs[moment]
            if MOMENTS[moment](out, t0) or proc.poll() is not None:
                os.kill(proc.pid, signal.SIGTERM)
                waiting.discard(moment)
        time.sleep(0.002)
    for moment, (proc, out, _) in procs.items():
        _, stderr = proc.communicate(timeout=60)
        assert proc.returncode == 143, (moment, stderr)
        assert "Traceback" not in stderr, (moment, stderr)
        if not out.exists():  # before it, or while it was made: removed, not left half made
            continue
        runs = [m.parent for m in out.rglob("config.yaml")]
        assert runs and not list(out.rglob("*.tmp")), (moment, sorted(out.rglob("*")))
        for run in runs:
            manifest = json.loads((run / "manifest.json").read_text())
            assert manifest["status"] == "interrupted", (moment, run, manifest["status"])
