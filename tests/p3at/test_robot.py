"""P3atRobot against the emulator: the conformance check over TCP, the serial path over a pty,
and a short run that sees the sonars change, finds a target and hits a wall."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from pydantic import ValidationError

from cnnav.config import ExperimentConfig
from cnnav.errors import CnnavError
from cnnav.p3at import open_robot
from cnnav.p3at.codec import Odometry
from cnnav.p3at.robot import odometry_pose
from cnnav.robot.conformance import check_robot
from cnnav.robot.interface import Action, Pose

pytestmark = pytest.mark.slow  # started first (see tests/conftest.py)

# in three_rooms: faces north with free space ahead; target 6 is 1.9 m away (through a wall)
POSE = Pose(2.2, 1.2, 90.0)


def _near(a: Pose, b: Pose, tol_m: float, tol_deg: float = 0.5) -> bool:
    return a.distance_to(b.x, b.y) <= tol_m and abs(a.theta_deg - b.theta_deg) <= tol_deg


def test_odometry_pose_maps_the_controller_frame_onto_the_arena():
    ref = Odometry(100.0, 50.0, math.radians(30.0))
    at = Pose(2.0, 1.0, 90.0)
    # 1 m along the controller's heading at the reference is 1 m along the arena heading
    odo = Odometry(100.0 + 1000 * math.cos(math.radians(30)), 50.0 + 1000 * math.sin(math.radians(30)),
                   math.radians(75.0))  # fmt: skip
    p = odometry_pose(ref, at, odo)
    assert p.x == pytest.approx(2.0) and p.y == pytest.approx(2.0)
    assert p.theta_deg == pytest.approx(135.0)


def test_conformance_over_tcp(emulators, config, three_rooms):
    # three times real time: the checks are about where the robot ends, not how fast
    host = f"127.0.0.1:{emulators(config, three_rooms, speed=6.0).serve_tcp(0)}"
    passed = check_robot(
        lambda: open_robot("mobilesim", config, three_rooms, host=host),
        sonar=config.robot.sonar,
        pose=POSE,
        targets=[6, 1],
    )
    assert len(passed) == 8


def test_serial_path_over_a_pty(emulators, config, three_rooms):
    # XPOS / YPOS start 300 counts below the 15-bit wrap: the first move wraps
    emu = emulators(config, three_rooms, start_pose=POSE, count_offset=0x7FFF - 300, speed=6.0)
    path = emu.serve_pty()
    with open_robot("p3at", config, three_rooms, port=path, baud=9600) as robot:
        info = robot.link.info
        assert (info.subclass, info.dist_conv) == ("p3at-sh", 1.0)  # ARCOS firmware
        r0 = robot.reset(rng=np.random.default_rng(0), pose=POSE, targets=[6])
        assert len(robot.link.latest().sip.sonars) == 3  # a few sonars per SIP, like the robot
        truth = emu.snapshot().sonar
        assert r0.sonar == pytest.approx(truth, abs=1e-3)  # every sonar kept from earlier SIPs
        for rot, fwd in ((0.0, 0.3), (-60.0, 0.25)):
            robot.act(Action(rot, fwd))
        r = robot.sense()
        true = emu.snapshot().pose
        assert r.pose == robot.odometry()  # no SIM_STAT on a robot: the pose is odometry
        assert r.pose.distance_to(true.x, true.y) < 0.01
        assert abs(r.pose.theta_deg - true.theta_deg) < 0.5
        assert true.distance_to(POSE.x, POSE.y) > 0.4  # it did move, across the wrap
        assert r.sonar == pytest.approx(emu.snapshot().sonar, abs=1e-3)
        assert robot.pose_log[-1].truth is None


def test_a_short_run_over_tcp(emulators, config, corridor):
    # six times real time; blocked (no progress) after 0.5 s of wall time, not 1 s
    config = config.model_copy(update={"link": config.link.model_copy(update={"stall_s": 0.5})})
    emu = emulators(config, corridor, speed=6.0)
    port = emu.serve_tcp(0)
    with open_robot("mobilesim", config, corridor, host=f"127.0.0.1:{port}") as robot:
        r = robot.reset(rng=np.random.default_rng(0), targets=[1, 2])
        assert r.active_target == 1 and r.target_detected
        assert r.target_phase_deg == pytest.approx(0.0, abs=0.5)
        fronts, found, times = [r.d_front], [], []
        for _ in range(3):
            t = time.monotonic()
            robot.act(Action(0.0, 0.25))
            times.append(time.monotonic() - t)
            r = robot.sense()
            fronts.append(r.d_front)
            found += r.targets_found
            assert not r.collided
            sip = robot.link.latest().sip  # MobileSim's SIP: 16 sonars, then 16 more bytes
            assert [n for n, _ in sip.sonars] == list(range(16)) and len(sip.extra) == 16
        assert np.diff(fronts) == pytest.approx([-0.25] * 3, abs=0.02)  # the wall comes closer
        assert found == [1] and r.active_target == 2
        assert _near(r.pose, Pose(1.75, 1.5, 0.0), 0.005)
        assert robot.pose_log[-1].truth == r.pose  # MobileSim: the pose is SIM_STAT's
        assert r.pose.distance_to(robot.odometry().x, robot.odometry().y) < 0.005
        assert max(times) < 0.5  # 0.25 m in ~1 s of the robot's time (0.17 s at speed 6)
        robot.act(Action(0.0, 1.5))  # into the wall at x = 2.95
        r = robot.sense()
        assert r.collided and r.moved_m < 1.0  # MobileSim: stall bits, never a bumper
        assert r.pose.x + 0.313 == pytest.approx(2.95, abs=0.02)  # the body's nose at the wall
        assert r.new_contact  # bumps after an action without: a contact event
        robot.act(Action(0.0, 0.25))  # pressing on: in contact again, the same contact
        r = robot.sense()
        assert r.collided and not r.new_contact
        robot.act(Action(180.0, 0.0))
        r = robot.sense()
        assert r.d_front > 1.5  # facing back into the room (its corners brushed the wall)
        assert r.target_phase_deg is not None and r.target_phase_deg < 0  # target 2 to the right


def test_odometry_pose_when_true_pose_is_off(emulators, config, corridor):
    cfg = config.model_copy(update={"link": config.link.model_copy(update={"true_pose": False})})
    emu = emulators(cfg, corridor, speed=6.0)
    port = emu.serve_tcp(0)
    with open_robot("mobilesim", cfg, corridor, host=f"127.0.0.1:{port}") as robot:
        robot.reset(rng=np.random.default_rng(0), pose=Pose(1.0, 1.0, 45.0))
        assert _near(emu.snapshot().pose, Pose(1.0, 1.0, 45.0), 1e-6, 1e-6)  # teleported
        robot.act(Action(-45.0, 0.2))
        r = robot.sense()
        assert robot.pose_log[-1].truth is None and r.pose == robot.odometry()
        assert _near(r.pose, Pose(1.2, 1.0, 0.0), 0.01, 1.0)  # THPOS in whole degrees


def test_hearing_board_is_rejected_clearly():
    with pytest.raises(ValidationError, match="'hearing' is not available"):
        ExperimentConfig(link={"target_source": "hearing"})


@pytest.mark.parametrize(
    ("kind", "kw", "message"),
    [
        ("pioneer", {}, "unknown robot 'pioneer'"),
        ("p3at", {}, "needs --port"),
        ("p3at", {"host": "x"}, "--host is for --robot mobilesim"),
        ("mobilesim", {"port": "/dev/ttyUSB0"}, "--port is for --robot p3at"),
        ("p3at", {"port": "/dev/nonexistent-cnnav"}, "cannot open serial port"),
    ],
)
def test_open_robot_argument_errors(config, three_rooms, kind, kw, message):
    with pytest.raises(CnnavError, match=message):
        open_robot(kind, config, three_rooms, **kw)


@pytest.mark.parametrize("profile", ["mobilesim", "arcos"])
def test_actions_end_on_their_goal_at_rest_within_two_seconds(emulators, config, corridor_free,
                                                              profile):
    """Velocity control closed on odometry: MobileSim's proportional MOVE took ~14 s for
    250 mm and was counted done 10 mm short, the rest creeping into the next rotation;
    whole-degree THPOS left rotations ~1 deg short after a 1 s 'no progress' STOP."""
    # three times real time, not six: the robot's time per action is the same at any speed
    # while the client answers every SIP in time (-83 deg on arcos: 2.0 s, at the limit, at
    # speeds 2 to 10), and one SIP answered late makes it 2.1 s; at speed 3 a late answer is
    # one 33 ms after its SIP, not 17 ms (a loaded 2-core machine made the latter, rarely)
    emu = emulators(config, corridor_free, speed=3.0, profile=profile)
    host = f"127.0.0.1:{emu.serve_tcp(0)}"
    with open_robot("mobilesim", config, corridor_free, host=host) as robot:
        robot.simulator = profile == "mobilesim"  # the firmware has no SIM_* commands
        robot.reset(rng=np.random.default_rng(0))
        for rot in (-83.0, 37.0, 4.0):
            before, count = emu.snapshot().pose, robot.link.latest().count
            robot.act(Action(rot, 0.25))
            robot_s = (robot.link.latest().count - count) * 0.1  # SIPs: the robot's time
            after = emu.snapshot().pose
            turn_err = math.remainder(after.theta_deg - before.theta_deg - rot, 360)
            move_err = after.distance_to(before.x, before.y) - 0.25
            print(f"{profile} {rot}: turn error {turn_err:+.2f} deg, move error "
                  f"{1000 * move_err:+.1f} mm, {robot_s:.1f} s of the robot's time")
            assert abs(turn_err) <= 2.0 and abs(move_err) <= 0.010 and robot_s <= 2.0
            robot.link.wait_new(robot.link.latest().count + 1, 1.0)  # two cycles later ...
            assert emu.snapshot().pose == after  # ... nothing creeps on
