"""The link: handshake failures, the "still open from before" recovery, keep-alive and
watchdog, and every exit path leaving the emulated robot stopped and disabled."""

from __future__ import annotations

import _thread
import socket
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest
from waiting import until

from cnnav.config import ExperimentConfig
from cnnav.errors import CnnavError
from cnnav.p3at import codec, open_robot
from cnnav.p3at.link import LinkError, LinkLostError, P3atLink, parse_host
from cnnav.robot.interface import Action

pytestmark = pytest.mark.slow  # started first (see tests/conftest.py)

STOP, ENABLE, CLOSE = int(codec.Cmd.STOP), int(codec.Cmd.ENABLE), int(codec.Cmd.CLOSE)


def _fast(config: ExperimentConfig, **link) -> ExperimentConfig:
    return config.model_copy(update={"link": config.link.model_copy(update=link)})


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ends_safely(commands: tuple[int, ...]) -> bool:
    """STOP, ENABLE (0), CLOSE are the last three commands received."""
    return commands[-3:] == (STOP, ENABLE, CLOSE)


# --------------------------------------------------------------------------- handshake
def test_parse_host():
    assert parse_host("10.0.0.2:9000", 8101) == ("10.0.0.2", 9000)
    assert parse_host("localhost", 8101) == ("localhost", 8101)
    with pytest.raises(LinkError, match="HOST:PORT"):
        parse_host("a:b", 8101)


def test_connection_refused_is_a_clear_error(config):
    port = _free_port()
    t = time.monotonic()
    with pytest.raises(LinkError, match=f"127.0.0.1:{port}: connection refused") as err:
        P3atLink.tcp(f"127.0.0.1:{port}", config.link)
    assert isinstance(err.value, CnnavError)
    assert time.monotonic() - t < 2.0


def test_a_server_that_never_answers_sync_times_out(config):
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    received = bytearray()

    def serve():
        conn, _ = srv.accept()
        with conn:
            while chunk := conn.recv(100):
                received.extend(chunk)

    th = threading.Thread(target=serve, daemon=True)
    th.start()
    cfg = _fast(config, sync_timeout_s=0.2, sync_tries=3)
    t = time.monotonic()
    with pytest.raises(LinkError, match="no answer to SYNC0 after 3 tries"):
        P3atLink.tcp(f"127.0.0.1:{srv.getsockname()[1]}", cfg.link)
    assert 0.5 < time.monotonic() - t < 2.0
    th.join(2.0)
    srv.close()
    assert bytes(received) == codec.sync_cmd(0) * 3  # it did ask, three times


def test_no_sip_after_open_is_a_clear_error(emulators, config, three_rooms):
    emu = emulators(config, three_rooms)
    port = emu.serve_tcp(0)
    emu.pause_sips()
    with pytest.raises(LinkError, match="no SIP"):
        P3atLink.tcp(f"127.0.0.1:{port}", _fast(config, sip_timeout_s=0.5).link)
    assert until(lambda: _ends_safely(emu.snapshot().commands))


def test_still_open_from_before_is_closed_and_synced_again(emulators, config, three_rooms):
    emu = emulators(config, three_rooms, start_open=True, profile="arcos")
    port = emu.serve_tcp(0)
    with P3atLink.tcp(f"127.0.0.1:{port}", config.link) as link:
        s = emu.snapshot()
        assert s.open and s.closes == 1  # the link sent CLOSE once ...
        i = s.commands.index(CLOSE)
        assert s.commands[i + 1 : i + 5] == (0, 1, 2, 1)  # ... then SYNC0-2 and OPEN
        assert link.info.subclass == "p3at-sh" and link.info.dist_conv == 1.0
        assert link.wait_new(link.latest().count, 1.0)
    assert until(lambda: not emu.snapshot().open)


# --------------------------------------------------------------------------- keep-alive
def _raw_open(port: int) -> socket.socket:
    """A client that syncs and opens by hand, drives at 300 mm/s, and sends no keep-alive."""
    sock, _ = _raw_synced(port)
    sock.sendall(codec.enable_cmd(True) + codec.vel_cmd(300))
    return sock


def _raw_synced(port: int) -> tuple[socket.socket, codec.Receiver]:
    """A client that syncs and opens by hand: the socket and its receiver."""
    sock = socket.create_connection(("127.0.0.1", port))
    rx = codec.Receiver()
    for n in (0, 1, 2):
        sock.sendall(codec.sync_cmd(n))
        while not any(d[0] == n for d in rx.feed(sock.recv(4096))):
            pass
    sock.sendall(codec.open_cmd())
    return sock, rx


def test_the_firmware_watchdog_stops_the_robot_when_commands_stop(emulators, config, three_rooms):
    emu = emulators(config, three_rooms, watchdog_s=0.5, profile="arcos")
    sock = _raw_open(emu.serve_tcp(0))
    try:
        assert until(lambda: emu.snapshot().v_mm_s > 250, 1.0)
        moving_at = time.monotonic()
        assert until(lambda: emu.snapshot().watchdog_trips == 1, 2.0)
        assert time.monotonic() - moving_at > 0.3
        assert until(lambda: not emu.snapshot().moving, 1.0)  # stopped ...
        assert emu.snapshot().open  # ... and still open
    finally:
        sock.close()


def test_mobilesim_only_warns_when_its_client_goes_silent(emulators, config, three_rooms):
    emu = emulators(config, three_rooms, watchdog_s=0.3, speed=3.0, profile="mobilesim")
    sock = _raw_open(emu.serve_tcp(0))
    try:
        assert until(lambda: emu.snapshot().watchdog_trips == 1, 2.0)
        time.sleep(0.3)
        s = emu.snapshot()
        assert s.moving and s.v_mm_s > 250 and s.open  # VEL 300 goes on through the silence
    finally:
        sock.close()
    assert until(lambda: not emu.snapshot().moving, 1.0)  # a client gone: the robot stops


def test_keepalive_prevents_the_watchdog(emulators, config, three_rooms):
    emu = emulators(config, three_rooms, watchdog_s=0.5, profile="arcos")
    port = emu.serve_tcp(0)
    with P3atLink.tcp(f"127.0.0.1:{port}", config.link) as link:
        link.send(codec.vel_cmd(100))
        time.sleep(0.9)
        s = emu.snapshot()
        assert s.watchdog_trips == 0 and s.moving
        assert s.commands[-3:] == (0, 0, 0)  # PULSEs kept it alive
    assert until(lambda: not emu.snapshot().moving, 1.0)


# --------------------------------------------------------------------------- exit paths
def test_an_exception_in_the_control_loop_leaves_the_robot_stopped(mobilesim, config, three_rooms):
    emu, host = mobilesim
    with pytest.raises(RuntimeError, match="controller bug"):
        with open_robot("mobilesim", config, three_rooms, host=host) as robot:
            robot.reset(rng=np.random.default_rng(0))
            robot.link.send(codec.vel_cmd(300))
            assert until(lambda: emu.snapshot().v_mm_s > 250, 2.0)  # 300 mm/s^2, 0.2 s lag
            raise RuntimeError("controller bug")
    assert until(lambda: _ends_safely(emu.snapshot().commands), 1.0)
    s = emu.snapshot()
    assert not s.open and not s.motors_on
    assert until(lambda: not emu.snapshot().moving, 1.0)
    rest = emu.snapshot().pose
    time.sleep(0.3)
    assert emu.snapshot().pose == rest  # and it stays there


def test_ctrl_c_during_an_action_sends_stop_enable_0_and_close_at_once(mobilesim, config,
                                                                       three_rooms):
    emu, host = mobilesim
    robot = open_robot("mobilesim", config, three_rooms, host=host)
    try:
        robot.reset(rng=np.random.default_rng(0))
        timer = threading.Timer(0.6, _thread.interrupt_main)
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            robot.act(Action(0.0, 1.0))  # 4 s of driving, interrupted

        def after_move() -> tuple[int, ...]:  # what came after the last VEL, PULSEs aside
            cmds = emu.snapshot().commands
            return tuple(c for c in cmds[len(cmds) - cmds[::-1].index(int(codec.Cmd.VEL)) :]
                         if c != int(codec.Cmd.PULSE))

        # the robot's signal handler, before the interrupt reached the loop
        assert until(lambda: after_move()[:3] == (STOP, ENABLE, CLOSE), 1.0)
        assert until(lambda: not emu.snapshot().open, 1.0)
        assert until(lambda: not emu.snapshot().moving, 1.5)
    finally:
        robot.close()
    assert after_move()[3:] == ()  # and nothing after CLOSE


def test_silent_robot_is_a_lost_link(mobilesim, config, three_rooms):
    emu, host = mobilesim
    cfg = _fast(config, sip_timeout_s=0.5)
    robot = open_robot("mobilesim", cfg, three_rooms, host=host)
    robot.reset(rng=np.random.default_rng(0))
    robot.act(Action(0.0, 0.1))
    before = robot.sense()
    emu.pause_sips()
    t = time.monotonic()
    with pytest.raises(LinkLostError, match="link lost: .*no SIP for") as err:
        robot.act(Action(0.0, 1.0))
    assert time.monotonic() - t < 2.0
    assert isinstance(err.value, CnnavError)  # the CLI prints it, exit 2
    assert until(lambda: not emu.snapshot().commanded, 0.5)  # STOP sent on loss
    with pytest.raises(LinkLostError):
        robot.sense()
    assert robot.pose_log[-1].truth == before.pose  # what was done is still there
    robot.close()
    robot.close()
    assert until(lambda: _ends_safely(emu.snapshot().commands), 1.0)


def test_dropped_connection_is_a_lost_link(mobilesim, config, three_rooms):
    emu, host = mobilesim
    with open_robot("mobilesim", config, three_rooms, host=host) as robot:
        robot.reset(rng=np.random.default_rng(0))
        threading.Timer(0.3, emu.drop_client).start()
        with pytest.raises(LinkLostError, match="connection closed by the robot"):
            robot.act(Action(0.0, 1.0))
    assert until(lambda: not emu.snapshot().open, 1.0)
    assert until(lambda: not emu.snapshot().moving, 1.0)  # a client gone: the robot stops


def test_interpreter_exit_closes_the_link(mobilesim, repo):
    emu, host = mobilesim
    script = textwrap.dedent(
        f"""
        from cnnav.config import ExperimentConfig
        from cnnav.p3at import codec
        from cnnav.p3at.link import P3atLink
        link = P3atLink.tcp("{host}", ExperimentConfig().link)
        link.send(codec.vel_cmd(300))
        import time; time.sleep(0.3)
        print("exiting without close")
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", script], cwd=repo, capture_output=True, text=True, timeout=30
    )
    assert out.returncode == 0, out.stderr
    assert "exiting" in out.stdout
    assert until(lambda: not emu.snapshot().open, 1.0)
    s = emu.snapshot()
    assert _ends_safely(s.commands) and not s.open and not s.motors_on
    assert s.sessions == 1 and s.closes == 1  # CLOSE came from atexit, not from a disconnect


# --------------------------------------------------------------------------- MobileSim's ways
@pytest.mark.parametrize("profile", ["mobilesim", "arcos"])
def test_a_lost_link_hangs_up_and_the_robot_stops(emulators, config, three_rooms, profile):
    """SIPs stop and nothing sent reaches the robot any more (STOP included): MobileSim stops
    only because the link closes the connection; a robot's firmware watchdog stops it."""
    emu = emulators(config, three_rooms, watchdog_s=0.3, profile=profile)
    port = emu.serve_tcp(0)
    link = P3atLink.tcp(f"127.0.0.1:{port}", _fast(config, sip_timeout_s=0.3).link)
    try:
        link.send(codec.vel_cmd(200))
        assert until(lambda: emu.snapshot().v_mm_s > 150, 1.0)
        emu.deafen()
        emu.pause_sips()
        assert until(lambda: link.lost is not None, 1.5)
        assert until(lambda: not emu.snapshot().moving, 1.0)
        assert emu.snapshot().open is (profile == "arcos")  # MobileSim: the session ended
        if profile == "arcos":
            assert emu.snapshot().watchdog_trips == 1  # the watchdog did it
    finally:
        link.close()


def _types(sock: socket.socket, rx: codec.Receiver, seconds: float) -> list[int]:
    """Packet types received within ``seconds``."""
    out, deadline = [], time.monotonic() + seconds
    sock.settimeout(0.05)
    while time.monotonic() < deadline:
        try:
            chunk = sock.recv(4096)
        except TimeoutError:
            continue
        if not chunk:
            out.append(-1)  # closed
            break
        out += [d[0] for d in rx.feed(chunk)]
    return out


@pytest.mark.parametrize("profile", ["mobilesim", "arcos"])
def test_sim_stat_wants_its_argument_and_close_hangs_up_on_mobilesim(
    emulators, config, three_rooms, profile
):
    emu = emulators(config, three_rooms, speed=5.0, profile=profile)
    sock, rx = _raw_synced(emu.serve_tcp(0))
    try:
        sim = profile == "mobilesim"
        sock.sendall(codec.command(codec.Cmd.SIM_STAT))  # no argument: read as 0
        assert codec.SIM_STAT_TYPE not in _types(sock, rx, 0.1)
        sock.sendall(codec.sim_stat_cmd())
        assert _types(sock, rx, 0.1).count(codec.SIM_STAT_TYPE) == (1 if sim else 0)
        sock.sendall(codec.sim_stat_cmd(codec.SIM_STAT_EVERY_SIP))
        got = _types(sock, rx, 0.2)
        assert (got.count(codec.SIM_STAT_TYPE) >= 3) is sim  # one before every SIP
        sock.sendall(codec.close_cmd())
        got = _types(sock, rx, 0.3)
        assert (got[-1:] == [-1]) is sim  # MobileSim closes the connection after CLOSE
        if not sim:
            sock.sendall(codec.sync_cmd(0))  # the robot's line stays up for the next session
            assert 0 in _types(sock, rx, 0.2)
    finally:
        sock.close()


def test_an_idle_client_is_timed_out_and_the_next_one_told_plainly(emulators, config, three_rooms):
    """One client at a time on a robot's line (arcos); MobileSim serves more (below)."""
    emu = emulators(config, three_rooms, idle_s=0.6, profile="arcos")
    port = emu.serve_tcp(0)
    idle = socket.create_connection(("127.0.0.1", port))  # connects, then says nothing
    try:
        time.sleep(0.1)
        with pytest.raises(LinkError, match="closed the connection during the handshake .*busy"):
            P3atLink.tcp(f"127.0.0.1:{port}", config.link)
        assert emu.refused == 1
        assert until(lambda: idle.recv(10) == b"", 1.5)  # the idle client was let go ...
        with P3atLink.tcp(f"127.0.0.1:{port}", config.link) as link:  # ... and the next served
            assert link.info.subclass == "p3at-sh"
    finally:
        idle.close()


def test_a_second_client_gets_a_second_robot_at_home(emulators, config, three_rooms):
    emu = emulators(config, three_rooms, speed=4.0)
    host = f"127.0.0.1:{emu.serve_tcp(0)}"
    home = three_rooms.start_pose()
    with P3atLink.tcp(host, config.link) as first:
        first.send(codec.vel_cmd(200))
        assert until(lambda: emu.snapshot(0).pose.distance_to(home.x, home.y) > 0.05, 2.0)
        with P3atLink.tcp(host, config.link) as second:  # AMRISim: a second robot at home
            assert emu.robots == 2 and emu.refused == 0
            assert second.wait_new(second.latest().count, 1.0)
            assert emu.snapshot(1).pose == home and emu.snapshot(1).open
            assert emu.snapshot(0).moving  # the first goes on
        assert until(lambda: not emu.snapshot(1).open, 1.0)
    assert until(lambda: not emu.snapshot(0).open, 1.0)


def test_mobilesim_warns_after_2_s_of_silence_and_keeps_the_client_for_18_s(emulators, config,
                                                                            three_rooms):
    emu = emulators(config, three_rooms, speed=20.0)  # 18 s of its time: 0.9 s of ours
    sock, rx = _raw_synced(emu.serve_tcp(0))
    try:
        time.sleep(1.0)  # 20 s of silence
        s = emu.snapshot()
        assert s.watchdog_trips == 1 and s.open  # a warning after 2 s, still served
        assert codec.SIP_TYPES & set(_types(sock, rx, 0.2))  # SIPs still come
        assert emu.idle_s == 60.0  # AMRISim lets a silent client go after a minute
    finally:
        sock.close()


def test_the_link_reads_the_robots_limits_and_sends_the_configs_overrides(emulators, config,
                                                                          three_rooms):
    emu = emulators(config, three_rooms, speed=4.0)
    host = f"127.0.0.1:{emu.serve_tcp(0)}"
    with P3atLink.tcp(host, config.link) as link:  # the defaults: the robot's accelerations
        reported = link.robot_motion
        assert (reported.trans_acc, reported.trans_decel, reported.rot_acc, reported.rot_decel) \
            == (300, 300, 100, 100)  # AMRISim's session settings, in its CONFIG packet
        assert (reported.trans_vel_max, reported.rot_vel_max) == (3000, 150)  # before SETV, SETRV
        lim = link.limits
        assert (lim.trans.decel, lim.rot.decel, lim.trans.top, lim.rot.top) == (300, 100, 500, 180)
        assert lim.source == "CONFIG" and lim.lag_s == 0.2
    assert int(codec.Cmd.SETA) not in emu.snapshot().commands  # nothing overridden
    over = _fast(config, decel_mm_s2=600.0, accel_deg_s2=50.0).link
    with P3atLink.tcp(host, over) as link:
        assert link.limits.trans.decel == 600 and link.limits.rot.accel == 50
        assert (link.robot_motion.trans_decel, link.robot_motion.rot_acc) == (300, 100)
        dyn = lambda: emu.controller._base.dyn  # noqa: E731
        assert until(lambda: dyn().decel_mm_s2 == 600.0 and dyn().accel_deg_s2 == 50.0, 2.0)
