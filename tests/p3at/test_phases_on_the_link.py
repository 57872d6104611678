"""The phase commands drive the emulated MobileSim over the real link code (issue 6)."""

import json

import pytest
from mcap.reader import make_reader
from typer.testing import CliRunner
from waiting import until

from cnnav.cli import app
from cnnav.config import load_config
from cnnav.connect import RobotSpec
from cnnav.errors import CnnavError
from cnnav.jobs.learn import run_learn
from cnnav.p3at.emulator import Emulator
from cnnav.recording.inspect import log_info

pytestmark = pytest.mark.slow  # started first (see tests/conftest.py)

runner = CliRunner()


def test_cnnav_test_over_mobilesim_completes(
    emulators, three_rooms, tmp_path, default_config_path, no_figures
):
    cfg = load_config(default_config_path)
    emu = emulators(cfg, three_rooms, speed=5.0)
    port = emu.serve_tcp(0)
    out = tmp_path / "run"
    res = runner.invoke(
        app,
        [
            "test",
            "--robot",
            "mobilesim",
            "--host",
            f"127.0.0.1:{port}",
            "--sequence",
            "P0",
            "--policy",
            "fixed",
            "-c",
            str(default_config_path),
            "--set",
            "test.max_actions=8",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    assert "test fixed P0 (1,2,3,4,5,6): 8 actions" in res.stdout
    result = json.loads((out / "result.json").read_text())
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["robot"] == "mobilesim" and result["actions"] == 8
    counts = {c["topic"]: c["messages"] for c in log_info(out / "log.mcap")["channels"]}
    assert counts["/metrics"] == 8
    link = result["link"]  # how the link drove them: in result.json, the log and the output
    assert link["actions"] == 8 and link["outside_tolerance"] == 0 and link["oscillations"] == 0
    assert f"{link['outside_tolerance']} outside tolerance" in res.stdout
    with open(out / "log.mcap", "rb") as fh:
        meta = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}
    assert meta["link"]["blocked"] == str(link["blocked"]) and meta["link"]["actions"] == "8"
    # the robot really moved in the emulated world: 8 actions of up to 0.25 m
    assert 0.3 < result["path_length_m"] <= 8 * 0.25 + 0.05
    # the link closed safely: STOP, ENABLE 0, CLOSE (handled by the emulator's thread)
    assert until(lambda: not emu.snapshot().open)
    state = emu.snapshot()
    assert not state.motors_on
    start = three_rooms.start_pose()
    assert state.pose.distance_to(start.x, start.y) > 0.3


def test_learning_over_mobilesim_and_a_lost_link_saves_what_was_done(
    emulators, three_rooms, tmp_path, default_config_path, no_figures
):
    cfg = load_config(default_config_path, [f"output_dir={tmp_path}", "learning.max_actions=1000"])
    emu = emulators(cfg, three_rooms, speed=5.0)
    port = emu.serve_tcp(0)
    spec = RobotSpec(kind="mobilesim", host=f"127.0.0.1:{port}")
    done = []

    def drop(rec, result):
        done.append(rec.step)
        if rec.step == 4:
            emu.drop_client()  # the link goes away mid-run

    with pytest.raises(CnnavError) as e:
        run_learn(cfg, tmp_path / "run", robot=spec, progress=drop)
    assert "what was done is saved in" in str(e.value)
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert manifest["status"] == "failed" and manifest["robot"] == "mobilesim"
    assert summary["stop_reason"] == "error" and summary["actions"] == len(done) >= 5
    assert (tmp_path / "run" / "model.json").exists()


def test_unreachable_robot_leaves_no_run(tmp_path, default_config_path):
    res = runner.invoke(
        app,
        [
            "test",
            "--robot",
            "mobilesim",
            "--host",
            "127.0.0.1:1",
            "--policy",
            "fixed",
            "-c",
            str(default_config_path),
            "--out",
            str(tmp_path / "run"),
        ],
    )
    assert res.exit_code == 2 and "connection refused" in res.stderr
    assert not (tmp_path / "run").exists()


def test_robot_options_are_checked(default_config_path, tmp_path):
    res = runner.invoke(app, ["learn", "--robot", "p3at", "-c", str(default_config_path)])
    assert res.exit_code == 2 and "--robot p3at needs --port" in res.stderr
    res = runner.invoke(
        app, ["test", "--port", "/dev/ttyUSB0", "--policy", "fixed", "-c", str(default_config_path)]
    )
    assert res.exit_code == 2 and "need --robot p3at" in res.stderr
    assert Emulator  # the emulator is importable for the fixtures above


def test_ctrl_c_stops_a_real_robot_at_once(emulators, corridor_free, tmp_path):
    """On a real robot the first Ctrl-C is not deferred: it interrupts the action, which
    sends STOP; the robot does not finish a 2 m move."""
    import os
    import signal
    import threading
    import time

    import numpy as np

    from cnnav.config import ExperimentConfig
    from cnnav.model.controller import Controller
    from cnnav.model.policies import make_policy
    from cnnav.p3at import open_robot
    from cnnav.phases import Phase

    cfg = ExperimentConfig()
    cfg = cfg.model_copy(
        update={"behaviours": cfg.behaviours.model_copy(update={"forward_m": 2.0})}
    )
    emu = emulators(cfg, corridor_free)
    port = emu.serve_tcp(0)
    with open_robot("mobilesim", cfg, corridor_free, host=f"127.0.0.1:{port}") as robot:
        rng = np.random.default_rng(0)
        reading = robot.reset(rng=rng, targets=[1])
        start = emu.snapshot().pose
        ctl = Controller(cfg, rng, make_policy("fixed", cfg))
        timer = threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT))
        timer.start()
        t0 = time.monotonic()
        result = Phase(robot, ctl, "test", max_actions=3).run(reading)
        elapsed = time.monotonic() - t0
        assert result.stop_reason == "interrupted" and result.actions == 0
        assert elapsed < 3.0  # the 2 m move alone takes 5 s at 400 mm/s
        assert result.error is None  # interrupted, not a lost link
        assert until(lambda: not emu.snapshot().moving, 1.5)  # braking at 600 mm/s^2
        state = emu.snapshot()
        assert state.pose.distance_to(start.x, start.y) < 1.0
        assert not state.open and not state.motors_on  # the signal closed the session at once
