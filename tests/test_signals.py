"""SIGTERM does what Ctrl-C does, in every command (issue 26), in this process: the signal is
sent to this process from inside the command (``os.kill`` at a chosen action or step), so
it lands exactly there. A phase loop stops after its action and everything is saved (exit
128 + the signal); elsewhere the command stops at once, one line, 128 + the signal; a run
directory interrupted while it is made is not left behind. (Real signals to real processes,
also while the command line's modules are imported: tests/jobs/test_signal_windows.py.)"""

from __future__ import annotations

import json
import os
import signal

import pytest
from runner import invoke

import cnnav.phases
import cnnav.runs

SIGNALS = pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM],
                                  ids=["SIGINT", "SIGTERM"])


def signal_at_action(monkeypatch, sig, at: int) -> None:
    """``sig`` to this process during action ``at`` of any phase loop."""
    step = cnnav.phases.loop_step

    def loop_step(robot, controller, reading, i, phase):
        if i == at:
            os.kill(os.getpid(), sig)
        return step(robot, controller, reading, i, phase)

    monkeypatch.setattr(cnnav.phases, "loop_step", loop_step)


@SIGNALS
@pytest.mark.usefixtures("no_figures")
def test_learn_stops_after_the_action_and_saves(tmp_path, monkeypatch, sig):
    signal_at_action(monkeypatch, sig, 6)
    out = tmp_path / "run"
    res = invoke(["learn", "--out", str(out), "--no-log", "--quiet", "--set",
                  "learning.max_actions=50"])
    assert res.exit_code == 128 + sig
    name = "Ctrl-C" if sig == signal.SIGINT else "SIGTERM"
    assert f"stopping after this action ({name} again to stop at once)" in res.stderr
    assert "learn interrupted, saved: 7 actions" in res.stdout
    assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["actions"] == 7 and summary["stop_reason"] == "interrupted"
    assert json.loads((out / "state.json").read_text())["step"] == 7


@SIGNALS
@pytest.mark.usefixtures("no_figures")
def test_test_stops_after_the_action_and_saves(tmp_path, monkeypatch, sig):
    signal_at_action(monkeypatch, sig, 3)
    out = tmp_path / "run"
    res = invoke(["test", "--policy", "fixed", "--out", str(out), "--no-log"])
    assert res.exit_code == 128 + sig
    assert "UNFINISHED (interrupted)" in res.stdout
    assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"
    result = json.loads((out / "result.json").read_text())
    assert result["actions"] == 4 and result["stop_reason"] == "interrupted"


@SIGNALS
def test_a_command_without_a_loop_stops_at_once_with_one_line(tmp_path, monkeypatch, sig):
    import cnnav.robot.placement

    def check(*args, **kwargs):
        os.kill(os.getpid(), sig)

    monkeypatch.setattr(cnnav.robot.placement, "check_runnable", check)
    before = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    res = invoke(["config", "validate", "configs/default.yaml"])
    assert res.exit_code == 128 + sig
    assert res.stderr.splitlines() == [f"interrupted ({signal.Signals(sig).name})"]
    assert res.stdout == ""
    # the handlers are those of before (a Ray started in this process leaves its own)
    assert (signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)) == before


@pytest.mark.parametrize("existed", [False, True], ids=["new", "empty"])
def test_a_run_directory_interrupted_while_it_is_made_is_not_left(tmp_path, monkeypatch,
                                                                   existed):
    out = tmp_path / "parent" / "run"
    if existed:
        out.mkdir(parents=True)
    write = cnnav.runs.atomic_write_bytes

    def half(path, data):  # config.yaml is written, the signal comes before the manifest
        if path.name == "manifest.json":
            os.kill(os.getpid(), signal.SIGTERM)
        return write(path, data)

    monkeypatch.setattr(cnnav.runs, "atomic_write_bytes", half)
    res = invoke(["learn", "--out", str(out), "--no-log"])
    assert res.exit_code == 143
    assert res.stderr.splitlines() == ["interrupted (SIGTERM)"]
    if existed:  # the empty directory given is left as it was
        assert out.is_dir() and not list(out.iterdir())
    else:  # and what it made is gone, the parent too
        assert not (tmp_path / "parent").exists()


@pytest.mark.usefixtures("no_figures")
def test_an_interrupted_compare_marks_its_learning_run_interrupted(tmp_path, monkeypatch):
    signal_at_action(monkeypatch, signal.SIGTERM, 10)  # the first loop: seed 0's learning
    out = tmp_path / "cmp"
    res = invoke(["compare", "--seeds", "1", "--jobs", "1", "--out", str(out), "--quiet",
                  "--no-figures", "--set", "learning.max_actions=40", "--set",
                  "test.max_actions=5", "--set", "test.headings_deg=[0]", "--set",
                  "test.third_arena=null"])
    assert res.exit_code == 143
    assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"
    learn = out / "learn" / "seed-0"
    assert json.loads((learn / "manifest.json").read_text())["status"] == "interrupted"
    assert json.loads((learn / "summary.json").read_text())["actions"] == 11
