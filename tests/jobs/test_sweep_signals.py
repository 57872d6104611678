"""Real signals to a running ``cnnav sweep``, one sweep through three processes: Ctrl-C to
the process group stops the workers (none survives) and keeps the finished tasks; the
resumed sweep, SIGKILLed, loses only the task in flight and its worker dies with it; resumed
again (inline), it ends with the tables of an uninterrupted sweep of the same plan, computed
here: so the local pool's tasks are those of this process. Tables only (``--no-figures``;
the sweep's figure: test_sweep.py). SIGTERM and SIGINT to the parent alone take the same
path in the parent: test_compare_signals.py."""

import json
import os
import signal

import pytest
from procs import none_alive, pids, start
from waiting import wait_for

from cnnav.jobs.sweep import build_plan, load_plan, read_task, run_sweep, task_path

pytestmark = pytest.mark.slow  # started first (see tests/conftest.py)

#: five tasks on two workers: Ctrl-C comes once one is done, when the other worker's is about
#: done too (they started together), and a loaded machine may let a third end first; the
#: SIGKILLed resume needs two left (one to finish, one in flight when the kill comes)
SEEDS = 5
SETS = [
    "learning.max_actions=300",
    "test.max_actions=20",
    "test.headings_deg=[0]",
    "test.sequences={P0: [1, 2]}",
    "test.third_arena=null",  # signals, not tables, are tested here
]


def task_files(out):
    return sorted((out / "tasks").glob("*/seed-*.json")) if (out / "tasks").exists() else []


def test_ctrl_c_then_sigkill_then_resume_gives_the_tables_of_an_uninterrupted_sweep(
    tmp_path, default_config_path
):
    out = tmp_path / "sw"
    # 1. Ctrl-C (the whole process group) once a task is done; two workers
    proc = start(
        [
            "sweep",
            "-c",
            str(default_config_path),
            "--quiet",
            "--grid",
            "learning.sigma0=1.0",
            "--seeds",
            str(SEEDS),
            "--jobs",
            "2",
            "--out",
            str(out),
            "--no-figures",
            *[a for s in SETS for a in ("--set", s)],
        ],
        tmp_path / "pids1",
    )
    # both workers up (a task can finish before the second worker has started) and a task done
    wait_for(lambda: task_files(out) and len(pids(tmp_path / "pids1")) == 2,
             what="a finished task and two workers")
    os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "sweep interrupted, partial results" in stdout and "Traceback" not in stderr
    workers = pids(tmp_path / "pids1")
    assert len(workers) == 2 and none_alive(workers), "a worker survived Ctrl-C"
    assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"
    plan = load_plan(out)
    done = [k for k in plan.tasks() if read_task(task_path(out, *k)) is not None]
    assert 1 <= len(done) <= SEEDS - 2 and len(task_files(out)) == len(done)
    saved = json.loads((out / "sweep.json").read_text())
    assert saved["tasks_done"] == len(done) and saved["tasks_total"] == SEEDS
    assert saved["rows"][0]["seeds"] == [s for _, s in done]
    table4 = json.loads((out / "cells" / plan.cells[0].id / "table4.json").read_text())
    assert table4["steps"]["ours"]["learned"]["n"] == len(done)
    # 2. resume with one worker, SIGKILL the parent once one more task is done
    first = {p.name: p.read_text() for p in task_files(out)}
    proc = start(["sweep", "--resume", str(out), "--quiet", "--jobs", "1", "--no-figures"],
                 tmp_path / "pids2")
    wait_for(lambda: len(task_files(out)) > len(first), what="a resumed task")
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    workers = pids(tmp_path / "pids2")
    assert len(workers) == 1 and none_alive(workers), "a worker outlived its SIGKILLed parent"
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "running" and len(manifest["resumed"]) == 1
    before = {p.name: p.read_text() for p in task_files(out)}
    assert len(before) < SEEDS and all(before[k] == v for k, v in first.items())
    # 3. resume to the end, in the sweep's own process (a resumed sweep may change executor)
    proc = start(["sweep", "--resume", str(out), "--quiet", "--executor", "inline",
                  "--no-figures"], tmp_path / "pids3")
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    assert f"sweep done: {SEEDS}/{SEEDS} tasks" in stdout
    assert {p.name: p.read_text() for p in task_files(out) if p.name in before} == before
    assert pids(tmp_path / "pids3") == []  # no worker
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "complete" and len(manifest["resumed"]) == 2
    # the same plan, uninterrupted, in this process
    plan = build_plan(
        [("learning.sigma0", (1.0,))], config=default_config_path, sets=SETS, seeds=SEEDS
    )
    assert load_plan(out).to_json() == plan.to_json()
    ref, _ = run_sweep(plan, out=tmp_path / "ref", executor="inline", figures=False)
    cell = plan.cells[0].id
    for name in ("table2.json", "table3.json", "table4.json"):
        assert (out / "cells" / cell / name).read_text() == (
            ref / "cells" / cell / name
        ).read_text()
    a, b = (json.loads((d / "sweep.json").read_text()) for d in (out, ref))
    assert a["rows"] == b["rows"] and a["tasks_done"] == b["tasks_done"] == SEEDS
    assert a["figure"] is None and not list(out.rglob("*.png"))  # --no-figures: tables only
    for k in plan.tasks():
        assert (
            read_task(task_path(out, *k)).without_timing()
            == read_task(task_path(ref, *k)).without_timing()
        )
