"""Safe exits on a robot (issue 25): SIGTERM and Ctrl-C during ``test``, ``learn`` or
``compare`` on the (emulated) MobileSim send STOP, ENABLE 0 and CLOSE before anything else, the
run is marked interrupted and saved, and the exit code is 143 / 130."""

from __future__ import annotations

import json
import signal
import subprocess
import sys

import pytest
from waiting import until, wait_for

from cnnav.config import load_config
from cnnav.p3at import codec

pytestmark = pytest.mark.slow  # started first (see tests/conftest.py)

MOTION = {int(codec.Cmd.VEL), int(codec.Cmd.RVEL)}
STOP, ENABLE, CLOSE = int(codec.Cmd.STOP), int(codec.Cmd.ENABLE), int(codec.Cmd.CLOSE)

EXTRA = {
    "test": ["--policy", "fixed", "--sequence", "P0"],
    "learn": ["--quiet"],
    "compare": ["--seeds", "1", "--no-figures", "--quiet"],
}
#: what each run writes once it has saved what was done
SAVED = {"test": "result.json", "learn": "summary.json", "compare": "summary.json"}


@pytest.mark.parametrize(
    ("command", "sig"),
    [("test", signal.SIGTERM), ("learn", signal.SIGINT), ("compare", signal.SIGTERM)],
)  # fmt: skip
def test_a_signal_stops_the_robot_first_then_the_run_saves_as_interrupted(
        emulators, three_rooms, tmp_path, default_config_path, repo, command, sig):
    emu = emulators(load_config(default_config_path), three_rooms, speed=2.0)
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "cnnav", command, "--robot", "mobilesim", "--host",
           f"127.0.0.1:{emu.serve_tcp(0)}", "-c", str(default_config_path), "--out", str(out),
           *EXTRA[command]]  # fmt: skip
    proc = subprocess.Popen(cmd, cwd=repo, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        wait_for(lambda: MOTION & set(emu.snapshot().commands), 60, "the robot driving")
        proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 128 + sig, stderr  # 143 for SIGTERM, 130 for Ctrl-C
    assert "Traceback" not in stderr
    assert until(lambda: not emu.snapshot().open, 1.0)
    state = emu.snapshot()
    cmds = state.commands
    last = max(i for i, c in enumerate(cmds) if c in MOTION)
    after = [c for c in cmds[last + 1 :] if c != int(codec.Cmd.PULSE)]
    assert after == [STOP, ENABLE, CLOSE]  # the first thing sent after the signal, and the last
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "interrupted"
    saved = out / SAVED[command]
    assert saved.stat().st_mtime >= state.closed_at  # the robot was stopped before the saving
    if command == "test":
        result = json.loads(saved.read_text())
        assert result["stop_reason"] == "interrupted" and "link" in result
    if command == "learn":
        assert json.loads(saved.read_text())["stop_reason"] == "interrupted"
    if command == "compare":
        learned = json.loads((out / "learn" / "seed-0" / "manifest.json").read_text())
        assert learned["status"] == "interrupted"
