"""Real signals to a running ``cnnav compare`` (SIGINT to the parent alone, SIGTERM): the
workers stop (none survives), what finished is kept and tabulated, the manifest says
``interrupted`` and the exit code is 128 + the signal. (A terminal's Ctrl-C to the whole
process group: tests/jobs/test_learn_sigint.py.)"""

import json
import os
import signal
import time

import pytest
from procs import compare_args, none_alive, pids, start
from waiting import wait_for

from cnnav.modelfile import load_model

pytestmark = pytest.mark.slow  # started first (see tests/conftest.py)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_to_the_parent_stops_the_workers_and_keeps_what_finished(
    tmp_path, default_config_path, sig
):
    out, pid_file = tmp_path / "cmp", tmp_path / "pids"
    proc = start(
        compare_args(default_config_path, out, "learning.max_actions=200000",
                     "test.max_actions=30", "test.headings_deg=[0]",
                     "test.third_arena=null"),
        pid_file,
    )
    # the learning run is under way in one worker, episodes finish in the other
    wait_for(lambda: len(pids(pid_file)) == 2, what="two workers")
    workers = pids(pid_file)
    log = out / "learn" / "seed-0" / "log.mcap"  # acting: its log grows past its header
    wait_for(lambda: log.exists() and log.stat().st_size > 20_000, what="learning")
    time.sleep(0.5)
    os.kill(proc.pid, sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, stderr
    assert "compare interrupted, partial results" in stdout and "Traceback" not in stderr
    assert none_alive(workers), "a worker survived its parent's stop"
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "interrupted" and manifest["ended"]
    # the learning run came back from its worker cut short; the parent wrote it
    learn = out / "learn" / "seed-0"
    assert json.loads((learn / "manifest.json").read_text())["status"] == "interrupted"
    summary = json.loads((learn / "summary.json").read_text())
    assert 0 < summary["actions"] < 200000 and summary["stop_reason"] == "interrupted"
    assert sum(p.count for p in load_model(learn / "model.json").patterns) == summary["actions"]
    # the episodes that finished are kept and tabulated; none is the learned policy's
    episodes = json.loads((out / "episodes.json").read_text())
    assert episodes and {e["policy"] for e in episodes} <= {"random", "fixed", "ceiling"}
    assert all(e["stop_reason"] != "interrupted" for e in episodes)
    t2 = json.loads((out / "table2.json").read_text())
    assert sum(c["n"] for row in t2.values() for c in row["ours"].values()) == sum(
        e["sequence_name"] not in ("table4", "table5") for e in episodes
    )
    # --no-figures: tables only, in the compare run and its learning run
    assert not list(out.rglob("*.png")) and summary["figures"] == []
