import json
import os
import socket
import subprocess
import sys

import pytest
from waiting import until

from cnnav.config import ExperimentConfig
from cnnav.errors import CnnavError
from cnnav.runs import (
    BackgroundWriter,
    Run,
    _process_start,
    _process_state,
    atomic_write_text,
    fresh_run_dir,
    read_manifest,
    still_running,
    this_process,
)


def test_fresh_run_dirs_never_collide(tmp_path):
    a = fresh_run_dir(tmp_path, "basins")
    b = fresh_run_dir(tmp_path, "basins")
    assert a != b and a.is_dir() and b.is_dir()
    assert a.name.endswith("-basins")


def test_out_must_be_new_or_empty(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert fresh_run_dir(tmp_path, "x", empty) == empty
    full = tmp_path / "full"
    full.mkdir()
    (full / "result.json").write_text("keep me")
    with pytest.raises(CnnavError, match="not empty"):
        fresh_run_dir(tmp_path, "x", full)
    assert (full / "result.json").read_text() == "keep me"


def test_run_writes_config_and_manifest(tmp_path):
    cfg = ExperimentConfig(output_dir=str(tmp_path), seed=11)
    with Run.create(cfg, "demo", grid=3) as run:
        m = json.loads((run.path / "manifest.json").read_text())
        assert m["status"] == "running" and m["ended"] is None
    m = json.loads((run.path / "manifest.json").read_text())
    assert m["status"] == "complete" and m["seed"] == 11 and m["grid"] == 3
    assert m["command"] == "demo" and m["cnnav_version"] and m["ended"]
    assert "seed: 11" in (run.path / "config.yaml").read_text()


def test_interrupted_run_is_marked(tmp_path):
    cfg = ExperimentConfig(output_dir=str(tmp_path))
    with pytest.raises(KeyboardInterrupt):
        with Run.create(cfg, "demo") as run:
            raise KeyboardInterrupt
    assert json.loads((run.path / "manifest.json").read_text())["status"] == "interrupted"


def test_atomic_write_leaves_no_temporaries(tmp_path):
    p = tmp_path / "a.txt"
    atomic_write_text(p, "one")
    atomic_write_text(p, "two")
    assert p.read_text() == "two"
    assert [f.name for f in tmp_path.iterdir()] == ["a.txt"]


def _manifest_of(path, process, command="learn"):
    m = {"command": command, "seed": 0, "started": "x", "status": "running", "process": process}
    atomic_write_text(path / "manifest.json", json.dumps(m))
    return path


def test_a_run_whose_process_is_gone_reads_as_died(tmp_path):
    cfg = ExperimentConfig(output_dir=str(tmp_path))
    run = Run.create(cfg, "learn")  # written, never closed: as a process killed outright
    m = read_manifest(run.path)
    assert m["status"] == "running" and m["process"] == this_process()
    assert still_running(m) == f"pid {os.getpid()} on {socket.gethostname()}"
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    dead = {**this_process(), "pid": int(gone.stdout)}
    m = read_manifest(_manifest_of(run.path, dead))
    assert (m["status"], m["status_written"]) == ("died", "running") and still_running(m) is None
    # killed and not yet reaped by its parent (a zombie: SIGKILL, then the reader looks at
    # once): gone too
    zombie = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        started = _process_start(zombie.pid)
        zombie.kill()
        assert until(lambda: _process_state(zombie.pid) == "Z", 5, 0.01)
        killed = {**this_process(), "pid": zombie.pid, "started": started}
        assert read_manifest(_manifest_of(run.path, killed))["status"] == "died"
    finally:
        zombie.wait()
    # the pid reused by another process (this one): not the run's process either
    reused = {**this_process(), "started": "another-boot:123"}
    assert read_manifest(_manifest_of(run.path, reused))["status"] == "died"
    # another host, or a manifest from before processes were recorded: cannot tell
    elsewhere = {**this_process(), "host": "elsewhere.invalid"}
    assert read_manifest(_manifest_of(run.path, elsewhere))["status"] == "running"
    assert read_manifest(_manifest_of(run.path, None))["status"] == "running"
    assert read_manifest(tmp_path / "nowhere") is None


def test_reopen_refuses_a_run_still_running_and_takes_one_that_died(tmp_path):
    cfg = ExperimentConfig(output_dir=str(tmp_path))
    run = Run.create(cfg, "sweep")
    with pytest.raises(CnnavError, match=r"still running \(pid \d+ on "):
        Run.reopen(run.path, "sweep")
    _manifest_of(run.path, {**this_process(), "started": "another-boot:123"}, "sweep")
    again = Run.reopen(run.path, "sweep")
    m = json.loads((again.path / "manifest.json").read_text())
    assert m["status"] == "running" and m["process"] == this_process() and m["resumed"]
    assert "status_written" not in m


def test_background_writer_writes_in_order_and_hands_errors_back(tmp_path):
    w = BackgroundWriter()
    w.submit(lambda: [(tmp_path / "a.txt", b"one")])
    w.submit(lambda: [(tmp_path / "a.txt", b"two"), (tmp_path / "b.txt", b"three")])
    w.close()
    assert (tmp_path / "a.txt").read_bytes() == b"two" and (tmp_path / "b.txt").exists()

    def broken():
        raise OSError("disk full")

    w.submit(broken)
    with pytest.raises(OSError, match="disk full"):
        w.close()
    w.close()  # handed back once
    assert sorted(f.name for f in tmp_path.iterdir()) == ["a.txt", "b.txt"]
