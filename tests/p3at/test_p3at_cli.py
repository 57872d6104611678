"""``cnnav robot check`` and ``cnnav emulate``."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys

import pytest
from armap import read_armap
from typer.testing import CliRunner
from waiting import until

from cnnav.cli import app
from cnnav.p3at import check_lines

runner = CliRunner()


def test_robot_check_prints_the_robot_and_disconnects(mobilesim, default_config_path):
    emu, host = mobilesim
    res = runner.invoke(
        app, ["robot", "check", "--host", host, "--config", str(default_config_path)]
    )
    assert res.exit_code == 0, res.output
    out = res.stdout
    assert "name: cnnav-emulator" in out and "class: Pioneer" in out
    assert "subclass: p3at (DistConvFactor 0.465)" in out  # what MobileSim reports
    assert "battery: 13.0 V" in out and "motors: enabled" in out and "sonar: on" in out
    line = next(ln for ln in out.splitlines() if ln.startswith("sonar ranges"))
    ranges = [float(x) for x in line.split()[4::2]]
    assert len(ranges) == 8 and all(0.15 <= r <= 5.0 for r in ranges)
    assert until(lambda: not emu.snapshot().open)  # the emulator has handled the CLOSE
    assert emu.snapshot().commands[-3:] == (29, 4, 2)  # STOP, ENABLE 0, CLOSE
    assert not emu.snapshot().motors_on


def test_robot_check_connection_failure_is_one_line_exit_2(default_config_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    res = runner.invoke(
        app, ["robot", "check", "--host", f"127.0.0.1:{port}", "--config", str(default_config_path)]
    )
    assert res.exit_code == 2
    assert res.stderr.strip().splitlines() == [
        f"error: cannot connect to 127.0.0.1:{port}: connection refused (is MobileSim or "
        f"'cnnav emulate --tcp {port}' running?)"
    ]
    res = runner.invoke(app, ["robot", "check", "--config", str(default_config_path)])
    assert res.exit_code == 2 and "exactly one of --port" in res.stderr


@pytest.mark.parametrize("mode", ["--tcp", "--pty"])
def test_emulate_serves_until_ctrl_c(mode, repo, config):
    args = [sys.executable, "-m", "cnnav", "emulate", "--config", "configs/default.yaml"]
    args += ["--tcp", "0"] if mode == "--tcp" else ["--pty"]
    proc = subprocess.Popen(
        args, cwd=repo, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        first = proc.stdout.readline()  # "... on WHERE: cnnav robot check --host|--port WHERE"
        option, where = first.split()[-2:]
        if mode == "--tcp":
            assert option == "--host" and where.startswith("127.0.0.1:")
            lines = check_lines(config, host=where)
            assert "subclass: p3at (DistConvFactor 0.465)" in lines[1]
            # AMRISim's CONFIG: its session's accelerations; the config's speed caps
            assert "500 mm/s, 300 / 300 mm/s^2; 180 deg/s, 100 / 100 deg/s^2 (CONFIG)" in lines[4]
        else:
            assert option == "--port" and where.startswith("/dev/")
            lines = check_lines(config, port=where)
            assert "subclass: p3at-sh (DistConvFactor 1.0)" in lines[1]
        assert lines[-1].startswith("disconnected")
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            out, err = proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:  # never left running after the test
            proc.kill()
            proc.communicate()
            raise
    assert proc.returncode == 0, err
    assert "stopped" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--tcp", "0", "--profile", "stage"], "unknown emulator profile 'stage': expected one of "
                                               "mobilesim, arcos"),
        (["--tcp", "70000"], "'--tcp': Input should be less than or equal to 65535"),
        (["--tcp", "-1"], "'--tcp': Input should be greater than or equal to 0"),
    ],
)  # fmt: skip
def test_emulate_bad_options_are_one_line_exit_2(args, message, default_config_path):
    res = runner.invoke(app, ["emulate", *args, "--config", str(default_config_path)])
    assert res.exit_code == 2
    (line,) = res.stderr.strip().splitlines()
    assert line.startswith("error: ") and message in line


def test_arena_export_map_writes_a_mobilesim_map(tmp_path):
    out = tmp_path / "arena.map"
    res = runner.invoke(app, ["arena", "export-map", "three_rooms", "--out", str(out)])
    assert res.exit_code == 0, res.output
    lines = out.read_text().splitlines()
    read = read_armap(out.read_text())  # what AMRISim refused (NumPoints: 0) fails here
    assert read["head"]["NumPoints:"] == [1] and lines[-2] == "DATA"
    assert 'Cairn: RobotHome 2200 1200 90.0 "" ICON "start"' in lines
    again = runner.invoke(app, ["arena", "export-map", "three_rooms", "--out", str(out)])
    assert again.exit_code == 2 and "exists" in again.stderr  # never overwritten
    assert out.read_text().splitlines() == lines
    bad = runner.invoke(app, ["arena", "export-map", "three_rooms", "--out", str(out / "a.map")])
    assert bad.exit_code == 2 and "is a file" in bad.stderr
