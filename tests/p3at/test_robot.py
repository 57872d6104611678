"""P3atRobot against the emulator: the conformance check over TCP, the serial path over a pty,
and a short run that sees the sonars change, finds a target and hits a wall."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from pydantic import ValidationError

from cnnav.config import ExperimentConfig
from cnnav.errors import CnnavError
from cnnav.p3at import open_robot
from cnnav.p3at.codec import Odometry
from cnnav.p3at.motion import nominal_s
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
    emu = emulators(config, corridor, speed=6.0)
    port = emu.serve_tcp(0)
    with open_robot("mobilesim", config, corridor, host=f"127.0.0.1:{port}") as robot:
        r = robot.reset(rng=np.random.default_rng(0), targets=[1, 2])
        assert r.active_target == 1 and r.target_detected
        assert r.target_phase_deg == pytest.approx(0.0, abs=0.5)
        fronts, found, sips = [r.d_front], [], []
        for _ in range(3):
            count = robot.link.latest().count
            robot.act(Action(0.0, 0.25))
            sips.append(robot.link.latest().count - count)
            r = robot.sense()
            fronts.append(r.d_front)
            found += r.targets_found
            assert not r.collided
            sip = robot.link.latest().sip  # MobileSim's SIP: 16 sonars, then 16 more bytes
            assert [n for n, _ in sip.sonars] == list(range(16)) and len(sip.extra) == 16
        assert np.diff(fronts) == pytest.approx([-0.25] * 3, abs=0.012)  # the wall comes closer
        assert found == [1] and r.active_target == 2
        assert _near(r.pose, Pose(1.75, 1.5, 0.0), 0.015)  # three moves within 5 mm each
        assert robot.pose_log[-1].truth == r.pose  # MobileSim: the pose is SIM_STAT's
        assert r.pose.distance_to(robot.odometry().x, robot.odometry().y) < 0.005
        # 0.25 m at 300 mm/s^2 up, 300 planned down, 0.2 s lag: ~1.9 s of the robot's time
        assert max(sips) * 0.1 <= nominal_s(250.0, robot.link.limits.trans) + 0.8
        before = r.pose
        robot.act(Action(0.0, 1.5))  # into the wall at x = 2.95
        r = robot.sense()
        assert r.collided and r.moved_m < 1.0  # MobileSim: stall bits, never a bumper
        assert r.pose.x + 0.313 == pytest.approx(2.95 - 0.010, abs=0.002)  # 10 mm short
        assert r.moved_m == pytest.approx(r.pose.x - before.x, abs=0.003)  # net displacement
        assert r.new_contact  # bumps after an action without: a contact event
        assert robot.tally.blocked == 1 and robot.tally.outside == 0  # a block, not a failure
        robot.act(Action(0.0, 0.25))  # pressing on: in contact again, the same contact
        r = robot.sense()
        assert r.collided and not r.new_contact and r.moved_m == pytest.approx(0.0, abs=0.001)
        robot.act(Action(180.0, 0.0))
        r = robot.sense()
        assert r.d_front > 1.5  # facing back into the room (its corners swept through the wall)
        assert r.target_phase_deg is not None and r.target_phase_deg < 0  # target 2 to the right


def test_the_corner_trap(emulators, config, corridor, caplog):
    """Stage never refuses a rotation, so turning by a wall swings a corner of the body into
    it; then every translation collides: the moves are blocked (a contact, no warning) until
    a rotation frees the body. AMRISim traps the robot so (issue 25)."""
    start = Pose(2.36, 1.5, 0.0)
    emu = emulators(config, corridor, speed=6.0, start_pose=start)
    with open_robot("mobilesim", config, corridor,
                    host=f"127.0.0.1:{emu.serve_tcp(0)}") as robot:
        robot.reset(rng=np.random.default_rng(0), pose=start)
        robot.act(Action(0.0, 0.25))  # to 27 mm from the wall
        assert robot.phase_ends[-1].reason == "done" and not robot.sense().collided
        caplog.clear()
        robot.act(Action(45.0, 0.25))  # the front right corner turns 36 mm out: into the wall
        r = robot.sense()
        assert [p.reason for p in robot.phase_ends] == ["done", "blocked"]
        assert r.collided and abs(r.turned_deg - 45.0) <= 2.0 and r.moved_m == 0.0
        robot.act(Action(-20.0, 0.25))  # still in the wall: stuck
        assert robot.phase_ends[-1].reason == "blocked" and robot.sense().moved_m == 0.0
        robot.act(Action(155.0, 0.25))  # turned away, the body is free again
        r = robot.sense()
        assert robot.phase_ends[-1].reason == "done" and r.moved_m == pytest.approx(0.25, abs=0.01)
        assert robot.tally.blocked == 2 and robot.tally.outside == 0
        assert not [rec for rec in caplog.records if rec.levelname == "WARNING"]


def test_an_action_outside_tolerance_warns_once_and_is_counted(emulators, config, corridor_free,
                                                               caplog):
    """A robot that does not follow its commands (motors off behind the link's back): no stall
    bit, no motion: "not moving", not a block. One warning for the action, counted."""
    cfg = config.model_copy(update={"link": config.link.model_copy(update={"stall_s": 0.5})})
    emu = emulators(cfg, corridor_free, speed=4.0)
    with open_robot("mobilesim", cfg, corridor_free,
                    host=f"127.0.0.1:{emu.serve_tcp(0)}") as robot:
        robot.reset(rng=np.random.default_rng(0))
        with emu._lock:
            emu.controller.motors_on = False
        caplog.clear()
        robot.act(Action(30.0, 0.25))
        warnings = [rec.getMessage() for rec in caplog.records if rec.levelname == "WARNING"]
        assert len(warnings) == 1 and "ended outside" in warnings[0]
        assert "not moving" in warnings[0] and "heading -30.0 deg" in warnings[0]
        summary = robot.motion_summary()
        assert (summary["outside_tolerance"], summary["not_moving"], summary["blocked"]) == (1, 2, 0)
        assert summary["largest_heading_error_deg"] == 30.0
        assert summary["largest_distance_error_mm"] == 250.0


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
def test_actions_end_within_tolerance_without_reversing_in_the_time_the_dynamics_allow(
        emulators, config, corridor_free, profile):
    """Velocity control planned for the robot's limits: on AMRISim's P3-AT (43 deg/s at most,
    ~100 deg/s^2, 300 mm/s^2 up and 600 down, 0.1-0.2 s lag) the earlier control (180 deg/s,
    720 deg/s^2, 1,500 mm/s^2) overshot, reversed and read its oscillation as a block."""
    # the robot's time is counted in SIPs; twice real time (the client answers in time)
    lag = {} if profile == "mobilesim" else {"lag_s": 0.05}  # the firmware's, over TCP here
    cfg = config.model_copy(update={"link": config.link.model_copy(update=lag)})
    emu = emulators(cfg, corridor_free, speed=2.0, profile=profile)
    host = f"127.0.0.1:{emu.serve_tcp(0)}"
    with open_robot("mobilesim", cfg, corridor_free, host=host) as robot:
        robot.simulator = profile == "mobilesim"  # the firmware has no SIM_* commands
        robot.reset(rng=np.random.default_rng(0))
        lim = robot.link.limits
        for rot in (-83.0, 37.0, 4.0, -12.0):
            before, count = emu.snapshot().pose, robot.link.latest().count
            robot.act(Action(rot, 0.25))
            robot_s = (robot.link.latest().count - count) * 0.1  # SIPs: the robot's time
            after = emu.snapshot().pose
            turn_err = math.remainder(after.theta_deg - before.theta_deg - rot, 360)
            move_err = after.distance_to(before.x, before.y) - 0.25
            # the fastest motions its limits allow, at the tops it reaches (43 deg/s on AMRISim)
            rot_axis = replace(lim.rot, top=min(lim.rot.top, 43.0 if robot.simulator else 360))
            allowed = (nominal_s(abs(rot), rot_axis) + nominal_s(250.0, lim.trans)
                       + 4 * lim.lag_s + 1.0)  # two lags a motion; coming to rest, the sonars
            print(f"{profile} {rot}: turn error {turn_err:+.2f} deg, move error "
                  f"{1000 * move_err:+.1f} mm, {robot_s:.1f} s of the robot's time "
                  f"(allowed {allowed:.1f} s)")
            assert abs(turn_err) <= 2.0 and abs(move_err) <= 0.010 and robot_s <= allowed
            robot.link.wait_new(robot.link.latest().count + 1, 1.0)  # two cycles later ...
            assert _near(emu.snapshot().pose, after, 0.0005, 0.1)  # ... nothing creeps on
            # (at most what braking from the 15 mm/s of 'at rest' leaves: 0.2 mm)
        t = robot.tally
        assert (t.oscillations, t.outside, t.blocked) == (0, 0, 0)
        assert t.reversals == 0 or t.late > 0  # a reversal only if this side fell behind
