"""A real Ctrl-C (SIGINT) to a running ``cnnav learn``: everything done so far is saved."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from procs import compare_args
from waiting import wait_for

from cnnav.draw.learning import LEARN_FIGURES
from cnnav.modelfile import load_model
from cnnav.recording.inspect import log_info

pytestmark = pytest.mark.slow  # started first (see tests/conftest.py)


def test_sigint_saves_model_figures_and_a_valid_log(tmp_path, default_config_path):
    out = tmp_path / "run"
    cmd = [
        sys.executable,
        "-m",
        "cnnav",
        "learn",
        "-c",
        str(default_config_path),
        "--quiet",
        "--out",
        str(out),
        "--set",
        "learning.max_actions=200000",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    log = out / "log.mcap"
    # wait until the run is acting (its log grows past its header: a chunk of 500 actions)
    wait_for(lambda: log.exists() and log.stat().st_size > 20_000, 60, "the run's actions")
    os.kill(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "interrupted, saved" in stdout and "Traceback" not in stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "interrupted" and manifest["ended"]
    summary = json.loads((out / "summary.json").read_text())
    assert 0 < summary["actions"] < 200000 and summary["stop_reason"] == "interrupted"
    model = load_model(out / "model.json")
    assert sum(p.count for p in model.patterns) == summary["actions"]
    info = log_info(out / "log.mcap")
    counts = {c["topic"]: c["messages"] for c in info["channels"]}
    assert info["complete"] and counts["/metrics"] == summary["actions"]
    assert summary["figures"] == list(LEARN_FIGURES) and (out / "state.json").exists()
    for png in LEARN_FIGURES:
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_ctrl_c_on_compare_keeps_partial_results(tmp_path, default_config_path):
    out = tmp_path / "cmp"
    cmd = [sys.executable, "-m", "cnnav",
           *compare_args(default_config_path, out, "learning.max_actions=200000",
                         "test.headings_deg=[0]", "test.max_actions=30",
                         "test.third_arena=null")]
    # a terminal's Ctrl-C signals the whole process group: the workers too
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    log = out / "learn" / "seed-0" / "log.mcap"
    # wait until the learning run has started acting (its log grows past its header)
    wait_for(lambda: log.exists() and log.stat().st_size > 20_000, 90, "the run's actions")
    time.sleep(0.5)
    os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "compare interrupted, partial results" in stdout
    assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"
    learn = out / "learn" / "seed-0"
    assert json.loads((learn / "manifest.json").read_text())["status"] == "interrupted"
    model = load_model(learn / "model.json")
    assert model.patterns
    info = log_info(log)
    actions = json.loads((learn / "summary.json").read_text())["actions"]
    assert 0 < actions < 200000 and sum(p.count for p in model.patterns) == actions
    assert (
        info["complete"]
        and {c["topic"]: c["messages"] for c in info["channels"]}["/metrics"] == actions
    )
    assert (out / "table2.md").exists() and (out / "episodes.json").exists()
