"""An ARCOS / MobileSim emulator: the P3-AT protocol (SPEC §9) served over TCP or a pty,
backed by the pymunk world of the simulator.

What it implements (an :class:`ArcosController` per emulator, transport-agnostic):
  - the handshake: SYNC0 / SYNC1 / SYNC2 answered in order (SYNC2 with name, class "Pioneer"
    and the subclass), then OPEN; CLOSE ends the session (robot stopped, motors off). While
    open, commands 0 / 1 / 2 are PULSE / OPEN / CLOSE, so a client that syncs with a robot
    still open from before gets SIPs and no SYNC answer (``start_open``);
  - motion as the controller does it: VEL / RVEL (velocity mode), HEAD / DHEAD (heading goal in
    the odometric frame, held once reached), MOVE (distance goal along the heading), SETV /
    SETRV (maximum speeds of the goals), STOP / E_STOP, ENABLE (motion only with motors on);
  - SIPs (type 0x32) every ``sip_s`` of simulated time: odometry (XPOS / YPOS in counts of the
    subclass' DistConvFactor, 15 bits, wrapping; THPOS in 4096ths of a turn), wheel speeds
    measured from the motion, battery 13.0 V, STALL bits (both sides) in every SIP of a tick in
    which the body touched a wall while commanded to move and, on the firmware's profile, the
    bumper segments the body's contacts pressed in that tick (:mod:`cnnav.robot.bumpers`), FLAGS (motors, sonar), and sonar readings: all eight each
    SIP over TCP (like MobileSim), ``sonars_per_sip`` (3, in turn) over a pty (like the robot);
  - the watchdog: no command for ``watchdog_s`` (wall clock) stops the robot;
  - MobileSim's SIM_SET_POSE (teleport; odometry stays continuous), SIM_RESET (back to the
    start pose) and SIM_STAT (reply 0x62 with the true pose, layout in
    :class:`cnnav.p3at.codec.SimStat`) when ``simulator`` (TCP mode); a pty robot ignores them;
  - CONFIG (reply 0x20: "Pioneer", the subclass, serial "EMU-0001", then zero bytes).

Profiles (:data:`PROFILES`, ``profile=``): "mobilesim" behaves as MobileSim was observed to
(issue 13: subclass "p3at", proportional MOVE / HEAD, THPOS in whole degrees, 16 sonars plus
16 trailing bytes in every SIP, SIM_STAT only with argument 1 or 2, a watchdog that only warns,
CLOSE closing the connection, a fresh robot at the start for every client); "arcos" as a
P3-AT's firmware (subclass "p3at-sh", 3 sonars per SIP, the watchdog stops the motors, bumper
bits, no SIM_* commands, the session survives a disconnect). Transports: TCP (``serve_tcp``,
127.0.0.1 only, one client at a time; default profile mobilesim) or a pty (``serve_pty``;
default profile arcos). The descriptions above the profiles are the arcos ways.

Time: every tick advances the world by ``sip_s`` of simulated time; ticks come every
``sip_s / speed`` seconds of wall time (``speed`` 1 = real time).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import select
import socket
import threading
import time
import tty
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from cnnav.arena import Arena
from cnnav.config import ExperimentConfig
from cnnav.p3at import codec
from cnnav.robot import world as world_mod
from cnnav.robot.interface import Pose, wrap_deg
from cnnav.robot.sim import SimRobot, rate_command

log = logging.getLogger(__name__)

TOP_V_MM_S = 1500.0  # VEL / RVEL limits (the robot's top speeds), not set by SETV / SETRV
TOP_RV_DEG_S = 360.0
TRACK_M = 0.4  # virtual wheel track for the reported wheel speeds [m]
BATTERY_DV = 130  # 13.0 V


def _wrap_rad(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True, slots=True)
class Profile:
    """Where MobileSim and a P3-AT's ARCOS firmware differ (observed on MobileSim, issue 13).

    ``subclass``: SYNC2's (its DistConvFactor scales XPOS / YPOS); ``simulator``: SIM_SET_POSE,
    SIM_RESET, SIM_STAT are served; ``sonars``: numbered sonars (the ring of the config first,
    the rest report ``REAR_RANGE_MM``), ``sonars_per_sip`` of them per SIP (0: all);
    ``sonar_flags``: FLAGS bits while the sonars are on; ``trailing``: bytes after the sonar
    readings; ``proportional``: MOVE / HEAD slow down in proportion to what remains (gains
    ``move_gain``, ``head_gain`` [1/s], at least ``head_min_rad_s``), else they end on the goal
    at full speed; ``whole_degrees``: THPOS carries the heading rounded to whole degrees;
    ``watchdog_stops``: silence for ``watchdog_s`` stops the robot (else a warning only);
    ``hangs_up``: CLOSE closes the TCP connection, and a disconnect stops the robot and gives
    the next client a fresh one at the start pose (MobileSim's -R); ``bumpers``: the bumper
    segments that the body's contacts press (:mod:`cnnav.robot.bumpers`) are reported besides
    the stall bits; ``wheel_mm_s_per_deg_s``: L / R VEL per deg/s of
    rotation [mm/s per deg/s].
    """

    name: str
    subclass: str
    simulator: bool
    sonars: int
    sonars_per_sip: int
    sonar_flags: int
    trailing: bytes
    proportional: bool
    whole_degrees: bool
    watchdog_stops: bool
    hangs_up: bool
    bumpers: bool
    wheel_mm_s_per_deg_s: float
    move_gain: float = 0.4
    head_gain: float = 1.0
    head_min_rad_s: float = 0.007


PROFILES = {
    "mobilesim": Profile(
        "mobilesim", "p3at", simulator=True, sonars=16, sonars_per_sip=0, sonar_flags=0x1E,
        trailing=bytes(16), proportional=True, whole_degrees=True, watchdog_stops=False,
        hangs_up=True, bumpers=False, wheel_mm_s_per_deg_s=5.1,
    ),
    "arcos": Profile(
        "arcos", "p3at-sh", simulator=False, sonars=8, sonars_per_sip=3, sonar_flags=0x02,
        trailing=b"", proportional=False, whole_degrees=False, watchdog_stops=True,
        hangs_up=False, bumpers=True, wheel_mm_s_per_deg_s=TRACK_M / 2 * 1000 * math.pi / 180,
    ),
}  # fmt: skip
REAR_RANGE_MM = 5000  # sonars beyond the config's ring (MobileSim's rear ring): nothing near


def profile_named(name: str) -> Profile:
    """The profile ``name``; ValueError naming the known ones."""
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(
            f"unknown emulator profile {name!r}: expected one of {', '.join(PROFILES)}"
        ) from None


@dataclass(frozen=True, slots=True)
class EmulatorState:
    """A snapshot of the emulated robot, for tests and messages.

    ``open``: a client session is open; ``motors_on``, ``sonar_on``: as in FLAGS; ``pose``:
    the true pose (arena frame); ``sonar``: the true ranges of the ring [m]; ``odometry``: (x [mm], y [mm], theta [deg]) in the controller's
    frame; ``v_mm_s`` [mm/s], ``omega_deg_s`` [deg/s]: measured over the last tick;
    ``commanded``: a velocity or an unfinished goal is being driven; ``watchdog_trips``:
    silences of ``watchdog_s`` while open; ``sessions``: clients accepted (TCP); ``closes``:
    CLOSE commands; ``sips``: SIPs sent; ``commands``: the last received command numbers.
    """

    open: bool
    motors_on: bool
    sonar_on: bool
    pose: Pose
    sonar: tuple[float, ...]
    odometry: tuple[float, float, float]
    v_mm_s: float
    omega_deg_s: float
    commanded: bool
    watchdog_trips: int
    sessions: int
    closes: int
    sips: int
    commands: tuple[int, ...]

    @property
    def moving(self) -> bool:
        return self.commanded or abs(self.v_mm_s) > 1.0 or abs(self.omega_deg_s) > 0.5


@dataclass(slots=True)
class _Motion:
    """The controller's motion state: velocities or goals, and the goals' maximum speeds."""

    v_max: float = 400.0  # SETV [mm/s]
    rv_max: float = 150.0  # SETRV [deg/s]
    vel: float | None = None  # VEL [mm/s]
    rvel: float | None = None  # RVEL [deg/s]
    move_goal: float | None = None  # MOVE [mm]
    moved: float = 0.0  # progress along the heading since MOVE [mm]
    head_goal: float | None = None  # HEAD / DHEAD, odometric frame [rad]

    def stop(self) -> None:
        self.vel = self.rvel = self.move_goal = self.head_goal = None


class ArcosController:
    """The robot's controller: protocol state, motion, odometry and the world (see the module
    docstring). ``handle(data, now)`` answers one command packet; ``tick(now)`` advances the
    world by ``sip_s`` and returns the SIP to send (if open). Not thread-safe by itself."""

    def __init__(
        self,
        config: ExperimentConfig,
        arena: Arena,
        *,
        profile: Profile,
        start_pose: Pose | None = None,
        start_open: bool = False,
        watchdog_s: float = 2.0,
        sip_s: float = 0.1,
        count_offset: int = 0,
        name: str = "cnnav-emulator",
        seed: int = 0,
    ):
        self.config = config
        self.profile = profile
        self.subclass = profile.subclass
        self.simulator = profile.simulator
        self.watchdog_s = watchdog_s
        self.sip_s = sip_s
        self.count_offset = count_offset
        self.name = name
        self.conv = codec.dist_conv_factor(profile.subclass)
        self._start = start_pose or arena.start_pose()
        self._sim = SimRobot(config, arena)
        self._sim.reset(rng=np.random.default_rng(seed), pose=self._start, targets=[])
        self._n_sonars = len(config.robot.sonar.ring)
        self._start_open = start_open
        self.m = _Motion()
        self.open = False
        self.stage = 0  # 0 none, 1 SYNC0 answered, 2 SYNC1 answered, 3 synced
        self.motors_on = False
        self.sonar_on = False
        self.sips_paused = False
        self._odo = [0.0, 0.0, 0.0]  # controller frame: x [mm], y [mm], theta [rad]
        self._offset = -self._sim.world.body.angle  # odo theta - body angle [rad]
        self._bits = 0
        self._v = 0.0
        self._omega = 0.0
        self._commanded = False
        self._next_sonar = 0
        self._last_cmd = 0.0
        self._tripped = False
        self.watchdog_trips = 0
        self.sessions = 0
        self.closes = 0
        self.sips = 0
        self.hangup = False  # CLOSE under a profile that hangs up: the server closes the socket
        self._sim_stat_every_sip = False
        self.commands: deque[int] = deque(maxlen=256)

    # ------------------------------------------------------------------ sessions
    def connect(self, now: float) -> None:
        """A client connected (TCP): a fresh session, or still open from before (the first
        client, with ``start_open``)."""
        self.sessions += 1
        self._last_cmd = now
        self.hangup = False
        if self._start_open and self.sessions == 1:
            self._do_open()
            self.motors_on = self.sonar_on = True
        elif self.profile.hangs_up:  # MobileSim -R: a fresh robot at home for every client
            self._close_session()
            self._sim.world.place(self._start)
        elif not self.open:
            self.stage = 0

    def disconnect(self) -> None:
        """The client went away (TCP). MobileSim stops the robot and ends the session; a
        robot's serial line has no such thing: its session stays open (the next client finds
        it still open from before) and only its watchdog stops it."""
        if self.profile.hangs_up:
            self._close_session()

    def _close_session(self) -> None:
        self.m.stop()
        self._sim_stat_every_sip = False
        self.open = False
        self.stage = 0
        self.motors_on = False

    def _do_open(self) -> None:
        self.open = True
        self.stage = 0
        self.m = _Motion()
        self._odo = [0.0, 0.0, 0.0]
        self._offset = -self._sim.world.body.angle
        self._tripped = False

    # ------------------------------------------------------------------ commands
    def handle(self, data: bytes, now: float) -> list[bytes]:
        """Execute one command packet's data; returns the reply packets."""
        try:
            cmd, arg = codec.parse_command(data)
        except codec.DecodeError:
            return []
        self.commands.append(cmd)
        self._last_cmd = now
        self._tripped = False
        if not self.open:
            return self._handle_closed(cmd)
        return self._handle_open(cmd, arg)

    def _handle_closed(self, cmd: int) -> list[bytes]:
        if cmd == 0:
            self.stage = 1
            return [codec.encode_sync_reply(codec.SyncReply(0))]
        if cmd == 1 and self.stage == 1:
            self.stage = 2
            return [codec.encode_sync_reply(codec.SyncReply(1))]
        if cmd == 2 and self.stage == 2:
            self.stage = 3
            reply = codec.SyncReply(2, self.name, "Pioneer", self.subclass)
            return [codec.encode_sync_reply(reply)]
        if cmd == 1 and self.stage == 3:
            self._do_open()
            return []
        self.stage = 0
        return []

    def _handle_open(self, cmd: int, arg) -> list[bytes]:
        m = self.m
        value = arg if isinstance(arg, int) else 0
        C = codec.Cmd
        if cmd == C.CLOSE:
            self.closes += 1
            self._close_session()
            self.hangup = self.profile.hangs_up
        elif cmd == C.ENABLE:
            self.motors_on = bool(value)
            if not self.motors_on:
                m.stop()
        elif cmd == C.SONAR:
            self.sonar_on = bool(value)
        elif cmd == C.SETV:
            m.v_max = float(max(0, value))
        elif cmd == C.SETRV:
            m.rv_max = float(max(0, value))
        elif cmd in (C.STOP, C.E_STOP):
            m.stop()
        elif cmd == C.CONFIG:
            cfg = codec.ConfigPacket("Pioneer", self.subclass, "EMU-0001", bytes(8))
            return [codec.encode_config(cfg)]
        elif self.simulator and cmd in (C.SIM_SET_POSE, C.SIM_RESET, C.SIM_STAT):
            return self._handle_sim(cmd, arg)
        elif not self.motors_on:
            pass  # motion commands are ignored while the motors are off
        elif cmd == C.VEL:
            m.vel, m.move_goal = float(value), None
        elif cmd == C.RVEL:
            m.rvel, m.head_goal = float(value), None
        elif cmd == C.MOVE:
            m.move_goal, m.moved, m.vel = float(value), 0.0, None
        elif cmd == C.HEAD:
            m.head_goal, m.rvel = _wrap_rad(math.radians(value)), None
        elif cmd == C.DHEAD:
            m.head_goal, m.rvel = _wrap_rad(self._odo_theta() + math.radians(value)), None
        return []

    def _handle_sim(self, cmd: int, arg) -> list[bytes]:
        w = self._sim.world
        if cmd == codec.Cmd.SIM_STAT:  # no argument reads as 0: stop sending
            mode = arg if isinstance(arg, int) else codec.SIM_STAT_STOP
            self._sim_stat_every_sip = mode == codec.SIM_STAT_EVERY_SIP
            return [self._sim_stat()] if mode == codec.SIM_STAT_ONCE else []
        if cmd == codec.Cmd.SIM_RESET:
            pose = self._start
        else:
            try:
                x, y, th = codec.parse_sim_set_pose(arg)
            except codec.DecodeError as exc:
                log.warning("SIM_SET_POSE ignored: %s", exc)
                return []
            pose = Pose(x / 1000.0, y / 1000.0, wrap_deg(th))
        body = self.config.robot.body
        if hits := world_mod.body_overlaps(w.space, w.labels, body, pose):
            log.warning("SIM_SET_POSE to %s ignored: the body would overlap %s", pose, hits)
            return []
        theta = self._odo_theta()
        w.place(pose)
        if cmd == codec.Cmd.SIM_RESET:
            theta = 0.0
            self._odo = [0.0, 0.0, 0.0]
        self._offset = theta - w.body.angle  # odometry stays continuous across a teleport
        self.m.stop()
        return []

    def _sim_stat(self) -> bytes:
        """SIM_STAT with the true pose; theta in whole degrees, not normalised (MobileSim)."""
        body = self._sim.world.body
        x, y = body.position
        stat = codec.SimStat(round(x * 1000), round(y * 1000), round(math.degrees(body.angle)))
        return codec.encode_sim_stat(stat)

    # ------------------------------------------------------------------ time
    def tick(self, now: float) -> list[bytes]:
        """Advance the world by ``sip_s`` (watchdog first); the SIP to send, if open."""
        if self.open and not self._tripped and now - self._last_cmd > self.watchdog_s:
            self._tripped = True
            self.watchdog_trips += 1
            if self.profile.watchdog_stops:
                self.m.stop()
                log.info("watchdog: no command for %.1f s, robot stopped", now - self._last_cmd)
            else:  # MobileSim warns and goes on
                log.warning("no command for %.1f s: the client may be gone", now - self._last_cmd)
        self._advance(self.sip_s)
        if not self.open or self.sips_paused:
            return []
        self.sips += 1
        out = [self._sim_stat()] if self._sim_stat_every_sip else []
        return [*out, codec.encode_sip(self._sip())]

    def _odo_theta(self) -> float:
        return self._sim.world.body.angle + self._offset

    def _rates(self, h: float) -> tuple[float, float]:
        """(v [m/s], omega [rad/s]) to command for the next physics step of ``h`` [s]."""
        m, body = self.m, self._sim.world.body
        if not self.motors_on:
            return 0.0, 0.0
        omega = 0.0
        prof = self.profile
        if m.head_goal is not None:
            rem = _wrap_rad(m.head_goal - self._odo_theta())
            if prof.proportional:
                if abs(rem) > 1e-3:
                    rate = max(prof.head_gain * abs(rem), prof.head_min_rad_s)
                    omega = math.copysign(min(rate, math.radians(m.rv_max)), rem)
            elif abs(rem) > 1e-4 or abs(body.angular_velocity) > 1e-3:
                omega = rate_command(rem, body.angular_velocity, math.radians(m.rv_max), h)
        elif m.rvel is not None:
            omega = math.radians(max(-TOP_RV_DEG_S, min(TOP_RV_DEG_S, m.rvel)))
        v = 0.0
        hx, hy = body.rotation_vector
        if m.move_goal is not None:
            rem = (m.move_goal - m.moved) / 1000.0
            along = body.velocity.x * hx + body.velocity.y * hy
            if abs(rem) <= 5e-4 and abs(along) < 5e-3:
                m.move_goal = None
            elif prof.proportional:
                v = math.copysign(min(prof.move_gain * abs(rem), m.v_max / 1000.0), rem)
            else:
                v = rate_command(rem, along, m.v_max / 1000.0, h)
        elif m.vel is not None:
            v = max(-TOP_V_MM_S, min(TOP_V_MM_S, m.vel)) / 1000.0
        return v, omega

    def _advance(self, dt: float) -> None:
        w = self._sim.world
        body = w.body
        n = max(1, math.ceil(dt / self.config.sim.substep_s - 1e-9))
        h = dt / n
        x0, y0 = body.position
        a0 = body.angle
        touched = False
        commanded = False
        w.bumps = w.contact_bumpers() if w.in_contact else 0  # pressed now, or in this cycle
        for _ in range(n):
            v, omega = self._rates(h)
            if abs(v) > 1e-6 or abs(omega) > 1e-6:
                commanded = True
            hx, hy = body.rotation_vector
            px, py = body.position
            touched |= w.drive(v, omega, h)
            qx, qy = body.position
            if self.m.move_goal is not None:
                self.m.moved += ((qx - px) * hx + (qy - py) * hy) * 1000.0
        x1, y1 = body.position
        dx, dy, da = x1 - x0, y1 - y0, body.angle - a0
        c, s = math.cos(self._offset), math.sin(self._offset)
        self._odo[0] += (c * dx - s * dy) * 1000.0
        self._odo[1] += (s * dx + c * dy) * 1000.0
        self._v = (dx * math.cos(a0) + dy * math.sin(a0)) * 1000.0 / dt
        self._omega = da / dt
        self._commanded = commanded
        bits = 0
        if touched and commanded:
            bits = codec.LEFT_STALL | codec.RIGHT_STALL
        if self.profile.bumpers:  # the segments the contacts of this cycle pressed
            bits |= w.bumps
        self._bits = bits

    def _sip(self) -> codec.Sip:
        prof = self.profile
        theta = _wrap_rad(self._odo_theta())
        if prof.whole_degrees:
            theta = math.radians(round(math.degrees(theta)))
        half = math.degrees(self._omega) * prof.wheel_mm_s_per_deg_s
        sonars: tuple[tuple[int, int], ...] = ()
        if self.sonar_on:
            ring = self._sim.sense().sonar
            ranges = [min(0xFFFF, round(r * 1000.0)) for r in ring]
            ranges += [REAR_RANGE_MM] * (prof.sonars - len(ranges))
            n = len(ranges)
            k = min(prof.sonars_per_sip or n, n)
            idx = [(self._next_sonar + j) % n for j in range(k)]
            self._next_sonar = (self._next_sonar + k) % n
            sonars = tuple((i, ranges[i]) for i in sorted(idx))
        head = self.m.head_goal
        return codec.Sip(
            xpos=(round(self._odo[0] / self.conv) + self.count_offset) & codec.XY_MASK,
            ypos=(round(self._odo[1] / self.conv) + self.count_offset) & codec.XY_MASK,
            thpos=round(theta / codec.ANGLE_CONV),
            l_vel=round(self._v - half),
            r_vel=round(self._v + half),
            battery=BATTERY_DV,
            stall_bumpers=self._bits,
            control=0 if head is None else round(math.degrees(head)),
            flags=(codec.MOTORS_ON if self.motors_on else 0)
            | (prof.sonar_flags if self.sonar_on else 0),
            sonars=sonars,
            extra=prof.trailing,
        )

    # ------------------------------------------------------------------ inspection
    def snapshot(self) -> EmulatorState:
        w = self._sim.world
        return EmulatorState(
            open=self.open,
            motors_on=self.motors_on,
            sonar_on=self.sonar_on,
            pose=w.pose(),
            sonar=self._sim.sense().sonar,
            odometry=(self._odo[0], self._odo[1], math.degrees(_wrap_rad(self._odo_theta()))),
            v_mm_s=self._v,
            omega_deg_s=math.degrees(self._omega),
            commanded=self._commanded,
            watchdog_trips=self.watchdog_trips,
            sessions=self.sessions,
            closes=self.closes,
            sips=self.sips,
            commands=tuple(self.commands),
        )


class Emulator:
    """The emulator server: an :class:`ArcosController` behind TCP or a pty, in a thread.

    ``serve_tcp(port=0) -> port`` (127.0.0.1 only; 0 picks a free port) and ``serve_pty() ->
    slave path`` start serving and return at once; ``stop()`` ends it (idempotent); ``wait()``
    blocks until it ends. ``snapshot()`` tells what the robot is doing; ``pause_sips()``
    silences the SIPs, ``deafen()`` ignores what the client sends and ``drop_client()`` closes
    the TCP connection (to test lost links).

    TCP serves one client at a time: a client that sends nothing for ``idle_s`` [s] is
    disconnected, and a second client is accepted and disconnected at once (its link says the
    emulator is busy) instead of waiting unanswered behind the first.

    Parameters: ``profile`` ("mobilesim" or "arcos", see :data:`PROFILES`; default mobilesim
    over TCP, arcos over a pty), ``speed`` (simulated / wall time, 1 = real time), ``start_pose`` (default the
    arena's start), ``start_open`` (the robot is still open from an earlier session when the
    first client arrives), ``watchdog_s`` [s], ``sip_s`` [s], ``count_offset`` (added to XPOS /
    YPOS counts, to exercise the 15-bit wrap), ``seed`` (sonar noise), and overrides of the
    mode's ``subclass``, ``sonars_per_sip`` and ``simulator``.
    """

    def __init__(
        self,
        config: ExperimentConfig,
        arena: Arena,
        *,
        profile: str | None = None,
        speed: float = 1.0,
        start_pose: Pose | None = None,
        start_open: bool = False,
        watchdog_s: float = 2.0,
        idle_s: float = 10.0,
        sip_s: float = 0.1,
        count_offset: int = 0,
        seed: int = 0,
        subclass: str | None = None,
        sonars_per_sip: int | None = None,
        simulator: bool | None = None,
    ):
        if not 0.05 <= speed <= 100:
            raise ValueError(f"speed {speed} is not in [0.05, 100]")
        self.profile = None if profile is None else profile_named(profile)
        self.idle_s = idle_s
        self.config = config
        self.arena = arena
        self.speed = speed
        self._kw = dict(
            start_pose=start_pose,
            start_open=start_open,
            watchdog_s=watchdog_s,
            sip_s=sip_s,
            count_offset=count_offset,
            seed=seed,
        )
        self._over = (subclass, sonars_per_sip, simulator)
        self.controller: ArcosController | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._fds: list[int] = []
        self._sockets: list[socket.socket] = []
        self._drop = False
        self._deaf = False
        self.refused = 0  # clients turned away while another was served
        self.address: str | None = None

    # ------------------------------------------------------------------ start
    def _make(self, default: str) -> None:
        if self._thread is not None:
            raise RuntimeError("the emulator is already serving")
        s, k, sim = self._over
        prof = self.profile or PROFILES[default]
        prof = replace(
            prof,
            subclass=s or prof.subclass,
            sonars_per_sip=prof.sonars_per_sip if k is None else k,
            simulator=prof.simulator if sim is None else sim,
        )
        self.profile = prof
        self.controller = ArcosController(self.config, self.arena, profile=prof, **self._kw)

    def serve_tcp(self, port: int = 0) -> int:
        """Listen on 127.0.0.1:``port`` (MobileSim mode) in a thread; returns the bound port."""
        self._make("mobilesim")
        lsock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        lsock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            lsock.bind(("127.0.0.1", port))
        except OSError:
            lsock.close()
            raise
        lsock.listen(4)
        self._sockets.append(lsock)
        bound = lsock.getsockname()[1]
        self.address = f"127.0.0.1:{bound}"
        self._start(self._serve_tcp, lsock)
        return bound

    def serve_pty(self) -> str:
        """Create a pseudo-terminal (robot mode) and serve on its master; returns the slave's
        path, for ``--port``."""
        self._make("arcos")
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        self._fds += [master, slave]
        self.address = os.ttyname(slave)
        self._start(self._serve_pty, master)
        return self.address

    def _start(self, fn, arg) -> None:
        self._thread = threading.Thread(target=fn, args=(arg,), name="p3at-emulator", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ loops
    def _period(self) -> float:
        return self.controller.sip_s / self.speed

    def _serve_tcp(self, lsock: socket.socket) -> None:
        ctl = self.controller
        conn: socket.socket | None = None
        rx = codec.Receiver()
        period = self._period()
        next_tick = time.monotonic() + period
        heard = 0.0  # when the client last sent something

        def drop() -> None:
            nonlocal conn
            with self._lock:
                ctl.disconnect()
            with contextlib.suppress(OSError):
                conn.close()
            conn = None

        def send(packets: list[bytes]) -> None:
            if conn is not None and packets:
                try:
                    conn.sendall(b"".join(packets))
                except OSError:
                    drop()

        try:
            while not self._stop.is_set():
                wait = max(0.0, min(next_tick - time.monotonic(), 0.05))
                watched = [lsock] if conn is None else [lsock, conn]
                ready = select.select(watched, [], [], wait)[0]
                now = time.monotonic()
                if lsock in ready:
                    new, _ = lsock.accept()
                    if conn is not None:  # busy: say so at once rather than never answer
                        self.refused += 1
                        new.close()
                    else:
                        conn, heard = new, now
                        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                        rx = codec.Receiver()
                        with self._lock:
                            ctl.connect(now)
                elif conn is not None and conn in ready:
                    try:
                        data = conn.recv(4096)
                    except OSError:
                        data = b""
                    if not data:
                        drop()
                    elif not self._deaf:
                        heard = now
                        for pkt in rx.feed(data):
                            with self._lock:
                                replies = ctl.handle(pkt, now)
                            send(replies)
                            if ctl.hangup and conn is not None:  # MobileSim after CLOSE
                                drop()
                                break
                if conn is not None and (self._drop or now - heard > self.idle_s):
                    if not self._drop:
                        log.warning("client silent for %.1f s: disconnected", now - heard)
                    self._drop = False
                    drop()
                now = time.monotonic()
                if now >= next_tick:
                    with self._lock:
                        out = ctl.tick(now)
                    send(out)
                    next_tick = max(next_tick + period, now)
        finally:
            if conn is not None:
                with self._lock:
                    ctl.disconnect()
                conn.close()
            lsock.close()

    def _serve_pty(self, master: int) -> None:
        ctl = self.controller
        with self._lock:
            ctl.connect(time.monotonic())  # the line is up (open from before with start_open)
        rx = codec.Receiver()
        period = self._period()
        next_tick = time.monotonic() + period

        def send(packets: list[bytes]) -> None:
            if packets:
                with contextlib.suppress(BlockingIOError, OSError):
                    os.write(master, b"".join(packets))  # nobody reading: dropped

        while not self._stop.is_set():
            wait = max(0.0, min(next_tick - time.monotonic(), 0.05))
            ready = select.select([master], [], [], wait)[0]
            now = time.monotonic()
            if ready:
                try:
                    data = os.read(master, 4096)
                except (BlockingIOError, OSError):
                    data = b""
                for pkt in rx.feed(data):
                    with self._lock:
                        replies = ctl.handle(pkt, now)
                    send(replies)
            now = time.monotonic()
            if now >= next_tick:
                with self._lock:
                    out = ctl.tick(now)
                send(out)
                next_tick = max(next_tick + period, now)

    # ------------------------------------------------------------------ control
    def snapshot(self) -> EmulatorState:
        if self.controller is None:
            raise RuntimeError("the emulator is not serving")
        with self._lock:
            return self.controller.snapshot()

    def pause_sips(self, paused: bool = True) -> None:
        """Stop (or resume) sending SIPs while staying connected: a silent robot."""
        with self._lock:
            self.controller.sips_paused = paused

    def deafen(self, deaf: bool = True) -> None:
        """Ignore (or hear again) what the client sends: commands, STOP and CLOSE included."""
        self._deaf = deaf

    def drop_client(self) -> None:
        """Close the current TCP connection (the robot goes away)."""
        self._drop = True

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the server ends (or ``timeout`` [s]); True if it has ended."""
        if self._thread is None:
            return True
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def stop(self) -> None:
        """End serving, close the connection / pty; idempotent."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        for fd in self._fds:
            with contextlib.suppress(OSError):
                os.close(fd)
        self._fds.clear()

    def __enter__(self) -> Emulator:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def run_emulator(
    config: ExperimentConfig,
    arena: Arena,
    *,
    tcp: int | None = None,
    pty: bool = False,
    profile: str | None = None,
    speed: float = 1.0,
    start_pose: Pose | None = None,
    echo=print,
) -> None:
    """The ``cnnav emulate`` command: serve until Ctrl-C; ``echo`` prints the address.
    ``profile``: "mobilesim" or "arcos" (default: mobilesim over TCP, arcos over a pty)."""
    from cnnav.errors import CnnavError

    if (tcp is None) == (not pty):
        raise CnnavError("give exactly one of --tcp PORT and --pty")
    if tcp is not None and not 0 <= tcp <= 65535:
        raise CnnavError(f"--tcp {tcp}: a port is 0..65535 (0: any free port)")
    try:
        emu = Emulator(config, arena, profile=profile, speed=speed, start_pose=start_pose)
    except ValueError as exc:
        raise CnnavError(f"--profile / --speed: {exc}") from None
    with emu:
        if pty:
            where = emu.serve_pty()
            option = f"--port {where}"
        else:
            try:
                port = emu.serve_tcp(tcp)
            except OSError as exc:
                raise CnnavError(f"cannot listen on 127.0.0.1:{tcp}: {exc.strerror}") from None
            where = f"127.0.0.1:{port}"
            option = f"--host {where}"
        prof = emu.profile
        echo(
            f"emulated {prof.name} (subclass {prof.subclass}) on {where}: "
            f"cnnav robot check {option}"
        )
        try:
            while not emu.wait(0.5):
                pass
        except KeyboardInterrupt:
            echo("stopped")
