"""A ``cnnav learn`` killed outright (SIGKILL): its last checkpoint survives, its manifest
reads ``died`` to whatever reads it, and ``--resume`` goes on from the checkpoint."""

import json
import os
import signal
import subprocess
import sys

import pytest
from waiting import wait_for

from cnnav.config import load_config
from cnnav.errors import CnnavError
from cnnav.jobs.learn import load_resume, run_learn
from cnnav.jobs.test import check_finished_run, latest_model
from cnnav.modelfile import load_model
from cnnav.runs import read_manifest

EVERY = 100


def _step(run):
    try:
        return json.loads((run / "state.json").read_text())["step"]
    except (OSError, ValueError):
        return 0


def test_sigkill_then_resume(tmp_path, default_config_path, no_figures):
    base = tmp_path / "runs"
    killed = base / "20250101-000000-learn"
    proc = subprocess.Popen(
        [sys.executable, "-m", "cnnav", "learn", "-c", str(default_config_path), "--quiet",
         "--no-log", "--out", str(killed), "--set", "learning.max_actions=1000000",
         "--set", f"checkpoint_every={EVERY}", "--set", f"output_dir={base}"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: _step(killed) >= 2 * EVERY, 60, "a second checkpoint")
        with pytest.raises(CnnavError, match=rf"still running \(pid {proc.pid} on "):
            load_resume(killed, [])
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == -signal.SIGKILL
    manifest = read_manifest(killed)
    assert (manifest["status"], manifest["status_written"]) == ("died", "running")
    checkpoint = load_model(killed / "model.json")
    # the state that goes with model.json: state.json, or, if the kill fell between the two
    # files' replacements, the newer state left pending beside it
    _, resumable, state = load_resume(killed, [])
    step = state.step
    assert step % EVERY == 0 and step >= 2 * EVERY and step in (_step(killed), _step(killed) + EVERY)
    assert resumable == checkpoint and sum(p.count for p in checkpoint.patterns) == step
    assert not (killed / "summary.json").exists()  # only the checkpoint: the run never ended

    # the readers of manifests pass it over or refuse it, naming it died
    c = load_config(default_config_path, [f"output_dir={base}"])
    with pytest.raises(CnnavError, match="no complete learn run under .*passed over: 1 died"):
        latest_model(c)
    with pytest.raises(CnnavError, match="the learn run died .* only its last checkpoint"):
        check_finished_run(killed)  # cnnav test --model RUN and compare --model RUN
    check_finished_run(killed / "model.json")  # the file: taken as it is

    resumed, s = run_learn(None, base / "20250102-000000-learn", resume=killed, log=False,
                           resume_overrides=[f"learning.max_actions={step + 50}"])
    assert (s.actions, s.total_actions) == (50, step + 50)
    m = json.loads((resumed / "manifest.json").read_text())
    assert m["status"] == "complete" and m["first_step"] == step
    assert (m["resumed_from"], m["resumed_from_status"]) == (str(killed), "died")
    model = load_model(resumed / "model.json")
    assert sum(p.count for p in model.patterns) == step + 50
    before = {p.code: p for p in checkpoint.patterns}
    # the checkpoint's patterns go on: those left unused since keep their entry unchanged
    kept = [p for p in model.patterns if p.code in before and p.last_step < step]
    assert kept and all(before[p.code] == p for p in kept)
    assert set(before) <= {p.code for p in model.patterns}
    assert latest_model(c) == resumed / "model.json"
