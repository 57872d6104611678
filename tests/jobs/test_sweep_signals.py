"""Real signals to a running ``cnnav sweep``: Ctrl-C to the process group and SIGTERM to the
parent stop the workers (none survives) and keep the finished tasks; a SIGKILLed sweep loses
only the tasks in flight, its workers die with it, and ``--resume`` completes it to the same
tables as an uninterrupted sweep of the same plan."""

import json
import os
import signal

import pytest
from procs import none_alive, pids, start, wait_for

from cnnav.jobs.sweep import build_plan, load_plan, read_task, run_sweep, task_path

SEEDS = 3
SETS = ["learning.max_actions=400", "test.max_actions=20", "test.headings_deg=[0]",
        "test.sequences={P0: [1, 2]}"]


def sweep_args(config, out, seeds=SEEDS):
    return ["sweep", "-c", str(config), "--quiet", "--grid", "learning.sigma0=1.0",
            "--seeds", str(seeds), "--jobs", "2", "--out", str(out),
            *[a for s in SETS for a in ("--set", s)]]


def task_files(out):
    return sorted((out / "tasks").glob("*/seed-*.json")) if (out / "tasks").exists() else []


@pytest.mark.parametrize("how", ["ctrl-c", "sigterm"])
def test_a_signal_stops_the_workers_and_keeps_the_finished_tasks(tmp_path, default_config_path,
                                                                  how):
    out, pid_file = tmp_path / "sw", tmp_path / "pids"
    proc = start(sweep_args(default_config_path, out, seeds=8), pid_file)
    wait_for(lambda: task_files(out), what="a finished task")
    workers = pids(pid_file)
    if how == "ctrl-c":
        os.killpg(proc.pid, signal.SIGINT)
        sig = signal.SIGINT
    else:
        os.kill(proc.pid, signal.SIGTERM)
        sig = signal.SIGTERM
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, stderr
    assert "sweep interrupted, partial results" in stdout and "Traceback" not in stderr
    assert len(workers) == 2 and none_alive(workers), "a worker survived its parent's stop"
    assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"
    plan = load_plan(out)
    done = [k for k in plan.tasks() if read_task(task_path(out, *k)) is not None]
    assert 1 <= len(done) < 8 and len(task_files(out)) == len(done)
    saved = json.loads((out / "sweep.json").read_text())
    assert saved["tasks_done"] == len(done) and saved["tasks_total"] == 8
    assert saved["rows"][0]["seeds"] == [s for _, s in done]
    cell = plan.cells[0].id
    assert json.loads((out / "cells" / cell / "table4.json").read_text())[
        "steps"]["ours"]["learned"]["n"] == len(done)


def test_sigkill_then_resume_gives_the_tables_of_an_uninterrupted_sweep(
        tmp_path, default_config_path):
    out, pid_file = tmp_path / "sw", tmp_path / "pids"
    proc = start(sweep_args(default_config_path, out), pid_file)
    wait_for(lambda: task_files(out), what="a finished task")
    workers = pids(pid_file)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert len(workers) == 2 and none_alive(workers), "a worker outlived its SIGKILLed parent"
    assert json.loads((out / "manifest.json").read_text())["status"] == "running"
    before = {p.name: p.read_text() for p in task_files(out)}
    assert 1 <= len(before) < SEEDS
    res = start(["sweep", "--resume", str(out), "--quiet", "--jobs", "2"], pid_file)
    stdout, stderr = res.communicate(timeout=120)
    assert res.returncode == 0, stderr
    assert f"sweep done: {SEEDS}/{SEEDS} tasks" in stdout
    assert {p.name: p.read_text() for p in task_files(out) if p.name in before} == before
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "complete" and len(manifest["resumed"]) == 1
    # the same plan, uninterrupted, in this process
    plan = build_plan([("learning.sigma0", (1.0,))], config=default_config_path, sets=SETS,
                      seeds=SEEDS)
    assert load_plan(out).to_json() == plan.to_json()
    ref, _ = run_sweep(plan, out=tmp_path / "ref", executor="inline")
    cell = plan.cells[0].id
    for name in ("table2.json", "table3.json", "table4.json"):
        assert (out / "cells" / cell / name).read_text() == (ref / "cells" / cell / name).read_text()
    a, b = (json.loads((d / "sweep.json").read_text()) for d in (out, ref))
    assert a["rows"] == b["rows"] and a["tasks_done"] == b["tasks_done"] == SEEDS
    for k in plan.tasks():
        assert read_task(task_path(out, *k)).without_timing() == read_task(
            task_path(ref, *k)).without_timing()
