"""The emulator's ``mobilesim`` profile against what AMRISim (MobileSim's fork) was measured to do
(issue 25), the issue's figures as the expected values. The controller is driven directly, in
simulated time: ``tick`` advances 0.1 s, commands arrive between ticks."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from cnnav.p3at import codec
from cnnav.p3at.arcos import ArcosController
from cnnav.p3at.profiles import AMRISIM_P3AT, PROFILES
from cnnav.p3at.stage import LaggedCommands, ramp
from cnnav.robot.interface import Pose

WALL_FACE_X = 2.95  # the corridor's wall across (conftest.corridor)
NOSE_M = 0.313  # the P3-AT body's front, ahead of its centre


class Robot:
    """An open, enabled mobilesim controller and a clock: ``send`` a command packet halfway
    between two ticks, ``run`` ticks (0.1 s each) and keep the SIPs."""

    def __init__(self, config, arena, pose: Pose | None = None, seed: int = 0):
        self.ctl = ArcosController(config, arena, profile=PROFILES["mobilesim"],
                                   start_pose=pose, seed=seed)
        self.now = 0.0
        self.sips: list[codec.Sip] = []
        for packet in (codec.sync_cmd(0), codec.sync_cmd(1), codec.sync_cmd(2),
                       codec.open_cmd(), codec.enable_cmd(True), codec.sonar_cmd(True)):
            self.send(packet)
        self.run(0.1)

    def send(self, packet: bytes) -> list:
        return [codec.decode(p[3:-2]) for p in self.ctl.handle(packet[3:-2], self.now + 0.05)]

    def run(self, seconds: float) -> list[codec.Sip]:
        new = []
        for _ in range(round(seconds / 0.1)):
            self.now += 0.1
            for p in self.ctl.tick(self.now):
                pkt = codec.decode(p[3:-2])
                if isinstance(pkt, codec.Sip):
                    new.append(pkt)
        self.sips += new
        return new

    @property
    def state(self):
        return self.ctl.snapshot()

    def speeds(self, ticks: int, which: str = "v_mm_s") -> list[float]:
        """The speed measured over each of the next ``ticks`` ticks."""
        out = []
        for _ in range(ticks):
            self.run(0.1)
            out.append(getattr(self.state, which))
        return out


def test_the_robot_turns_at_most_0_75_rad_s_whatever_rvel_or_setrv_ask(config, corridor_free):
    bot = Robot(config, corridor_free)
    bot.send(codec.setrv_cmd(360))
    bot.send(codec.rvel_cmd(180))
    bot.run(2.0)
    assert bot.state.omega_deg_s == pytest.approx(math.degrees(0.75), abs=0.05)  # 43 deg/s
    assert bot.state.omega_deg_s < 43.0


def test_accelerations_decelerations_and_the_command_lag(config, corridor_free):
    bot = Robot(config, corridor_free)
    bot.send(codec.vel_cmd(500))
    v = bot.speeds(12)
    assert v[0] == 0.0  # the command sent 0.05 s before this tick acts 0.1-0.2 s after it
    ramp_up = np.diff(v[4:10]) / 0.1
    assert ramp_up == pytest.approx(300.0, abs=1.0)  # 300 mm/s^2
    bot.send(codec.stop_cmd())
    bot.run(0.3)
    down = bot.speeds(3)
    assert np.diff(down) / 0.1 == pytest.approx(-600.0, abs=1.0)  # brakes at 600 mm/s^2
    bot.run(1.0)
    bot.send(codec.rvel_cmd(40))
    w = bot.speeds(6, "omega_deg_s")
    assert max(np.diff(w)) / 0.1 == pytest.approx(math.degrees(1.74), abs=0.5)  # ~100 deg/s^2


def test_commands_act_0_1_to_0_2_s_after_they_arrive_in_order():
    q = LaggedCommands(AMRISIM_P3AT.lag_s, np.random.default_rng(0))
    lags = []
    for k in range(200):
        q.push(k * 1.0, k)
        t = k * 1.0
        while not q.due(t):
            t += 0.001
        lags.append(t - k)
    assert 0.1 <= min(lags) and max(lags) <= 0.2 + 0.001
    assert np.mean(lags) == pytest.approx(0.15, abs=0.01)
    q = LaggedCommands(AMRISIM_P3AT.lag_s, np.random.default_rng(1))
    q.push(0.0, "a")
    q.push(0.0, "b")  # if drawn a shorter lag, it still acts after "a"
    assert q.due(0.099) == [] and q.due(0.2) == ["a", "b"]
    assert ramp(100.0, 0.0, 300.0, 600.0, 0.1) == pytest.approx(40.0)  # slowing: at decel


def test_one_ray_per_sonar_with_half_a_millimetre_of_noise_and_a_real_rear_ring(config,
                                                                                corridor):
    bot = Robot(config, corridor, Pose(2.0, 1.5, 0.0))
    sips = bot.run(3.0)
    readings = np.array([[r for _, r in s.sonars] for s in sips], dtype=float)
    assert readings.shape[1] == 16 and all(len(s.extra) == 16 for s in sips)
    # sonar 3: 245 mm ahead, 27 mm left, 10 deg left: its ray meets the wall's face at x = 2.95
    expected_3 = (WALL_FACE_X - 2.0 - 0.245) / math.cos(math.radians(10)) * 1000
    assert np.abs(readings[:, 3] - expected_3).max() <= 1.0  # 0.5 mm noise, 0.5 mm rounding
    assert readings[:, 3].std() > 0.0  # noisy ...
    assert readings[:, 3].std() < 0.6  # ... by half a millimetre, not 3 cm
    # sonars 11 and 12 look backwards (170 / -170 deg) at the room's wall at x = 0 (face 0.05)
    expected_12 = (2.0 - 0.241 - 0.05) / math.cos(math.radians(10)) * 1000
    assert np.abs(readings[:, 12] - expected_12).max() <= 1.0
    assert (readings[:, 8:] < 5000).all()  # every rear sonar sees a wall: none is a dummy


def test_the_16_trailing_sip_bytes_are_filled(config, corridor_free):
    bot = Robot(config, corridor_free)
    bot.send(codec.rvel_cmd(30))
    sip = bot.run(1.5)[-1]
    gripper, _, _, _, _, battery, _, rot10, faults, _, temp, _ = \
        struct.unpack("<BBBBBhBhhhbB", sip.extra)  # fmt: skip
    assert (battery, faults, temp) == (130, 0, -127)  # 13.0 V, no fault, no thermometer
    assert rot10 == pytest.approx(300, abs=3)  # the rotational velocity, x 10


def _gap_mm(pose: Pose) -> float:
    return (WALL_FACE_X - pose.x - NOSE_M) * 1000.0


def test_a_wall_stops_it_10_mm_short_with_its_speed_zeroed_and_stalls_only_while_translating(
        config, corridor):
    bot = Robot(config, corridor, Pose(2.3, 1.5, 0.0))
    bot.send(codec.vel_cmd(250))
    bot.run(3.0)
    s = bot.state
    assert _gap_mm(s.pose) == pytest.approx(10.0, abs=0.5)  # ~10 mm short of the wall
    assert s.v_mm_s == 0.0 and s.stalled  # speed zeroed, stall bits while VEL goes on
    assert bot.sips[-1].stall_bumpers == codec.LEFT_STALL | codec.RIGHT_STALL  # 0x101
    bot.send(codec.vel_cmd(0))
    bot.run(0.5)
    assert not bot.state.stalled
    heading = bot.state.pose.theta_deg
    bot.send(codec.rvel_cmd(30))  # turning by the wall: its corners swing into it
    sips = bot.run(2.0)
    assert bot.state.pose.theta_deg - heading > 40  # a rotation is never refused ...
    assert not any(s.stall_bumpers for s in sips)  # ... nor does it stall


def test_nothing_slides_along_a_wall(config, corridor):
    bot = Robot(config, corridor, Pose(2.2, 1.5, 30.0))  # at 30 deg to the wall
    bot.send(codec.vel_cmd(200))
    bot.run(4.0)
    stopped = bot.state.pose
    bot.run(2.0)  # VEL 200 goes on against the wall
    assert bot.state.pose == stopped and bot.state.stalled  # it does not slide sideways


def test_sim_set_pose_into_a_wall_is_accepted_and_the_robot_is_then_stuck(config, corridor):
    bot = Robot(config, corridor)
    inside = Pose(2.9, 1.5, 0.0)  # the body half in the wall
    bot.send(codec.sim_set_pose_cmd(2900, 1500, 0))
    bot.run(0.2)
    assert bot.state.pose == inside  # accepted
    for v in (200, -200):  # forwards or backwards: every step collides
        bot.send(codec.vel_cmd(v))
        bot.run(1.5)
        assert bot.state.pose == inside and bot.state.stalled
    bot.send(codec.vel_cmd(0))
    bot.send(codec.rvel_cmd(30))
    bot.run(1.0)
    assert bot.state.pose.theta_deg > 10  # it can still turn


def test_sim_stat_is_answered_after_about_80_ms(config, corridor_free):
    bot = Robot(config, corridor_free)
    delays = []
    for _ in range(100):
        sent = bot.now + 0.05
        assert bot.send(codec.sim_stat_cmd()) == []  # not at once
        t, answer = sent, []
        while not answer:  # wall time in 1 ms steps; the ticks every 0.1 s
            t += 0.001
            if t >= bot.now + 0.1:
                bot.run(0.1)
            answer = bot.ctl.due(t)
        assert [codec.decode(p[3:-2]).__class__ for p in answer] == [codec.SimStat]
        delays.append(t - sent)
        bot.run(0.2)
    assert np.mean(delays) == pytest.approx(0.080, abs=0.012)  # ~80 ms
    assert max(delays) <= 0.153 and min(delays) >= 0.01  # up to 153 ms measured
