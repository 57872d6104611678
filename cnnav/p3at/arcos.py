"""The emulated robot controller behind :mod:`cnnav.p3at.emulator`: the P3-AT protocol (SPEC
§9) of an ARCOS firmware or of MobileSim (AMRISim), backed by the pymunk world of the
simulator. Transport-agnostic: ``handle(data, now)`` answers one command packet, ``tick(now)``
advances the world by one SIP cycle and returns the packets to send.

What it implements:
  - the handshake: SYNC0 / SYNC1 / SYNC2 answered in order (SYNC2 with name, class "Pioneer"
    and the subclass), then OPEN; CLOSE ends the session (robot stopped, motors off). While
    open, commands 0 / 1 / 2 are PULSE / OPEN / CLOSE, so a client that syncs with a robot
    still open from before gets SIPs and no SYNC answer (``start_open``);
  - motion: VEL / RVEL (velocity mode), HEAD / DHEAD (heading goal in the odometric frame,
    held once reached), MOVE (distance goal along the heading), SETV / SETRV (maximum speeds
    of the goals), SETA / SETRA (the base's accelerations, Stage profile), STOP / E_STOP,
    ENABLE (motion only with motors on); how the base follows them is the profile's
    (:mod:`cnnav.p3at.profiles`): the Stage way (:mod:`cnnav.p3at.stage`: speed limits,
    accelerations, command lag, kinematic contacts) or the pymunk world's physics at once;
  - SIPs (type 0x32) every ``sip_s`` of simulated time: odometry (XPOS / YPOS in counts of the
    subclass' DistConvFactor, 15 bits, wrapping; THPOS in 4096ths of a turn), wheel speeds
    measured from the motion, battery 13.0 V, STALL bits (and, arcos, the bumper segments its
    contacts press: :mod:`cnnav.robot.bumpers`) in the SIP
    of a tick in which the body touched a wall while commanded to move (Stage: in which a
    translation was refused), FLAGS (motors, sonar), the sonar readings (all each SIP, or
    ``sonars_per_sip`` in turn) and the profile's trailing bytes;
  - the watchdog: no command for ``watchdog_s`` (simulated time) stops the robot, or only
    warns;
  - MobileSim's SIM_SET_POSE (teleport; odometry stays continuous), SIM_RESET (back to the
    start pose) and SIM_STAT (reply 0x62 with the true pose, after the profile's delay);
  - CONFIG (reply 0x20 with the motion limits, :class:`cnnav.p3at.codec.RobotMotion`).
"""

from __future__ import annotations

import heapq
import logging
import math
import struct
import time
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from cnnav.arena import Arena
from cnnav.config import ExperimentConfig
from cnnav.p3at import codec
from cnnav.p3at.profiles import P3AT_REAR_SONARS, Profile
from cnnav.p3at.stage import LaggedCommands, StageBase, ray_ranges
from cnnav.robot import world as world_mod
from cnnav.robot.interface import Pose, wrap_deg
from cnnav.robot.sim import SimRobot, rate_command

log = logging.getLogger(__name__)

TOP_V_MM_S = 1500.0  # the arcos base's VEL / RVEL limits, not set by SETV / SETRV
TOP_RV_DEG_S = 360.0
BATTERY_DV = 130  # 13.0 V
STAGE_STEP_S = 0.01  # the Stage base moves in steps of this [s] (commands act at this grain)
#: gripper, analog select, analog, digital in, digital out, battery [dV], charge state,
#: rotational velocity [0.1 deg/s], fault flags, lateral speed, temperature [deg C], charge
_TRAILING = struct.Struct("<BBBBBhBhhhbB")
#: the arcos base's limits as CONFIG reports them: it has no acceleration limit of its own
#: (the pymunk drive changes speed within a step), so the firmware's tops are given
ARCOS_MOTION = codec.RobotMotion(
    trans_vel_top=round(TOP_V_MM_S), rot_vel_top=round(TOP_RV_DEG_S), trans_acc_top=10000,
    rot_acc_top=3600, trans_vel_max=400, rot_vel_max=150, trans_acc=10000, trans_decel=10000,
    rot_acc=3600, rot_decel=3600,
)  # fmt: skip
#: the session settings AMRISim starts with and reports (its tops are placeholders, 9999)
AMRISIM_SETTINGS = codec.RobotMotion(
    trans_vel_top=9999, rot_vel_top=9999, trans_acc_top=9999, rot_acc_top=9999,
    trans_vel_max=3000, rot_vel_max=150, trans_acc=300, trans_decel=300, rot_acc=100,
    rot_decel=100,
)  # fmt: skip
MOTION_COMMANDS = frozenset({
    codec.Cmd.VEL, codec.Cmd.RVEL, codec.Cmd.MOVE, codec.Cmd.HEAD, codec.Cmd.DHEAD,
    codec.Cmd.STOP, codec.Cmd.E_STOP,
})  # fmt: skip


def _wrap_rad(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True, slots=True)
class EmulatorState:
    """A snapshot of the emulated robot, for tests and messages.

    ``open``: a client session is open; ``motors_on``, ``sonar_on``: as in FLAGS; ``pose``:
    the true pose (arena frame); ``sonar``: the true ranges of the ring [m]; ``odometry``:
    (x [mm], y [mm], theta [deg]) in the controller's frame; ``v_mm_s`` [mm/s],
    ``omega_deg_s`` [deg/s]: measured over the last tick; ``commanded``: a velocity or an
    unfinished goal is being driven; ``stalled``: the last SIP's stall bits were set;
    ``watchdog_trips``: silences of ``watchdog_s`` while open; ``sessions``: clients accepted
    (TCP); ``closes``: CLOSE commands (``closed_at``: the last one's ``time.time()``);
    ``sips``: SIPs sent; ``commands``: the last received command numbers.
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
    stalled: bool
    watchdog_trips: int
    sessions: int
    closes: int
    sips: int
    commands: tuple[int, ...]
    closed_at: float | None = None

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
    world by ``sip_s`` and returns the packets to send (if open); ``due(now)`` the delayed
    answers due by ``now``, and ``next_due(now)`` when the next one is [wall s]. ``speed``:
    simulated / wall time. Not thread-safe by itself."""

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
        speed: float = 1.0,
    ):
        self.config = config
        self.profile = profile
        self.subclass = profile.subclass
        self.simulator = profile.simulator
        self.watchdog_s = watchdog_s
        self.sip_s = sip_s
        self.speed = speed
        self.count_offset = count_offset
        self.name = name
        self.conv = codec.dist_conv_factor(profile.subclass)
        self._start = start_pose or arena.start_pose()
        self._sim = SimRobot(config, arena)
        self._sim.reset(rng=np.random.default_rng(seed), pose=self._start, targets=[])
        self._rng = np.random.default_rng([seed, 25])  # lags, sonar noise, answer delays
        self._n_sonars = len(config.robot.sonar.ring)
        self._sonars = (*config.robot.sonar.ring, *P3AT_REAR_SONARS)[: profile.sonars]
        self._start_open = start_open
        self._base = (
            StageBase(self._sim.world, config.robot.body, profile.dynamics,
                      profile.stop_short_mm / 1000.0)
            if profile.stage else None
        )  # fmt: skip
        self._lagged = LaggedCommands(profile.dynamics.lag_s if profile.stage else (0.0, 0.0),
                                      self._rng)
        self._replies: list[tuple[float, int, bytes]] = []  # (due [sim s], order, packet)
        self._t_sim = 0.0  # simulated time at the last tick [s]
        self._t_wall: float | None = None  # wall time of the last tick [s]
        self.m = _Motion()
        self.settings = AMRISIM_SETTINGS if profile.stage else ARCOS_MOTION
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
        self.closed_at: float | None = None  # when the last CLOSE came (time.time) [s]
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
        elif self.profile.hangs_up:  # MobileSim: a fresh robot at home for every client
            self._close_session()
            self._place(self._start)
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
        self._lagged.clear()
        self._replies.clear()
        self._sim_stat_every_sip = False
        self.open = False
        self.stage = 0
        self.motors_on = False

    def _do_open(self) -> None:
        self.open = True
        self.stage = 0
        self.m = _Motion()
        self.settings = AMRISIM_SETTINGS if self.profile.stage else ARCOS_MOTION
        self._odo = [0.0, 0.0, 0.0]
        self._offset = -self._sim.world.body.angle
        self._tripped = False

    def _place(self, pose: Pose) -> None:
        self._sim.world.place(pose)
        if self._base is not None:
            self._base.stop()

    # ------------------------------------------------------------------ time
    def _sim_time(self, now: float) -> float:
        """The simulated time [s] of wall time ``now``: the last tick's, plus the wall time
        since it in simulated seconds (at most one cycle)."""
        if self._t_wall is None:
            return self._t_sim
        return self._t_sim + min(self.sip_s, max(0.0, now - self._t_wall) * self.speed)

    def due(self, now: float) -> list[bytes]:
        """The delayed answers (SIM_STAT) due by wall time ``now``."""
        t = self._sim_time(now)
        out = []
        while self._replies and self._replies[0][0] <= t:
            out.append(heapq.heappop(self._replies)[2])
        return out

    def next_due(self, now: float) -> float | None:
        """Wall time [s] at which the next delayed answer is due (None: none waits)."""
        if not self._replies:
            return None
        return now + max(0.0, self._replies[0][0] - self._sim_time(now)) / self.speed

    # ------------------------------------------------------------------ commands
    def handle(self, data: bytes, now: float) -> list[bytes]:
        """Execute one command packet's data; returns the replies to send at once."""
        try:
            cmd, arg = codec.parse_command(data)
        except codec.DecodeError:
            return []
        self.commands.append(cmd)
        self._last_cmd = now
        self._tripped = False
        if not self.open:
            return self._handle_closed(cmd)
        return self._handle_open(cmd, arg, now)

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

    def _handle_open(self, cmd: int, arg, now: float) -> list[bytes]:
        m = self.m
        value = arg if isinstance(arg, int) else 0
        C = codec.Cmd
        if cmd == C.CLOSE:
            self.closes += 1
            self.closed_at = time.time()
            self._close_session()
            self.hangup = self.profile.hangs_up
        elif cmd == C.ENABLE:
            self.motors_on = bool(value)
            if not self.motors_on:
                m.stop()
                self._lagged.clear()
        elif cmd == C.SONAR:
            self.sonar_on = bool(value)
        elif cmd == C.SETV:
            m.v_max = float(max(0, value))
            self._set(trans_vel_max=max(0, value))
        elif cmd == C.SETRV:
            m.rv_max = float(max(0, value))
            self._set(rot_vel_max=max(0, value))
        elif cmd in (C.SETA, C.SETRA) and value:
            self._set_accel(cmd == C.SETA, value)
        elif cmd == C.CONFIG:
            raw = codec.config_raw(self.settings, name=self.name,
                                   sip_cycle_ms=round(self.sip_s * 1000),
                                   watchdog_ms=round(self.watchdog_s * 1000))
            return [codec.encode_config(codec.ConfigPacket("Pioneer", self.subclass, "SIM", raw))]
        elif self.simulator and cmd in (C.SIM_SET_POSE, C.SIM_RESET, C.SIM_STAT):
            return self._handle_sim(cmd, arg, now)
        elif not self.motors_on:
            pass  # motion commands are ignored while the motors are off
        elif cmd in MOTION_COMMANDS:
            if self._base is not None:  # the Stage way: it acts after the command lag
                self._lagged.push(self._sim_time(now), (cmd, value))
            else:
                self._motion(cmd, value)
        return []

    def _set(self, **changes) -> None:
        self.settings = replace(self.settings, **changes)

    def _set_accel(self, translation: bool, value: int) -> None:
        """SETA / SETRA: > 0 sets the acceleration, < 0 the deceleration (Stage base: its own)."""
        key = ("trans_" if translation else "rot_") + ("acc" if value > 0 else "decel")
        self._set(**{key: abs(value)})
        if self._base is not None:
            field = ("accel_" if value > 0 else "decel_") + ("mm_s2" if translation else "deg_s2")
            self._base.dyn = replace(self._base.dyn, **{field: float(abs(value))})

    def _motion(self, cmd: int, value: int) -> None:
        """A motion command acts: VEL, RVEL, MOVE, HEAD, DHEAD, STOP, E_STOP."""
        m, C = self.m, codec.Cmd
        if cmd in (C.STOP, C.E_STOP):
            m.stop()
        elif not self.motors_on:
            return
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

    def _handle_sim(self, cmd: int, arg, now: float) -> list[bytes]:
        w = self._sim.world
        if cmd == codec.Cmd.SIM_STAT:  # no argument reads as 0: stop sending
            mode = arg if isinstance(arg, int) else codec.SIM_STAT_STOP
            self._sim_stat_every_sip = mode == codec.SIM_STAT_EVERY_SIP
            if mode != codec.SIM_STAT_ONCE:
                return []
            lo, hi = self.profile.sim_stat_delay_s
            if hi <= 0:
                return [self._sim_stat()]
            due = self._sim_time(now) + float(self._rng.uniform(lo, hi))
            heapq.heappush(self._replies, (due, self.sips * 1000 + len(self._replies),
                                           self._sim_stat()))
            return []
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
        if self._base is None and (hits := world_mod.body_overlaps(w.space, w.labels, body,
                                                                   pose)):
            log.warning("SIM_SET_POSE to %s ignored: the body would overlap %s", pose, hits)
            return []
        theta = self._odo_theta()  # (Stage accepts a pose in a wall: the robot is then stuck)
        self._place(pose)
        if cmd == codec.Cmd.SIM_RESET:
            theta = 0.0
            self._odo = [0.0, 0.0, 0.0]
        self._offset = theta - w.body.angle  # odometry stays continuous across a teleport
        self.m.stop()
        self._lagged.clear()
        return []

    def _sim_stat(self) -> bytes:
        """SIM_STAT with the true pose; theta in whole degrees, not normalised (MobileSim)."""
        body = self._sim.world.body
        x, y = body.position
        stat = codec.SimStat(round(x * 1000), round(y * 1000), round(math.degrees(body.angle)))
        return codec.encode_sim_stat(stat)

    # ------------------------------------------------------------------ time
    def tick(self, now: float) -> list[bytes]:
        """Advance the world by ``sip_s`` (watchdog first); the packets to send, if open."""
        silent = (now - self._last_cmd) * self.speed  # simulated seconds without a command
        if self.open and not self._tripped and silent > self.watchdog_s:
            self._tripped = True
            self.watchdog_trips += 1
            if self.profile.watchdog_stops:
                self.m.stop()
                log.info("watchdog: no command for %.1f s, robot stopped", silent)
            else:  # MobileSim warns and goes on
                log.warning("no command for %.1f s: the client may be gone", silent)
        self._advance(self.sip_s)
        self._t_sim += self.sip_s
        self._t_wall = now
        if not self.open or self.sips_paused:
            return []
        self.sips += 1
        out = [self._sim_stat()] if self._sim_stat_every_sip else []
        return [*out, codec.encode_sip(self._sip())]

    def _odo_theta(self) -> float:
        return self._sim.world.body.angle + self._offset

    def _rates(self, h: float) -> tuple[float, float]:
        """(v [m/s], omega [rad/s]) to command for the next step of ``h`` [s]."""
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
            if self._base is not None:
                along = self._base.v_mm_s / 1000.0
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
        step_s = STAGE_STEP_S if self._base is not None else self.config.sim.substep_s
        n = max(1, math.ceil(dt / step_s - 1e-9))
        h = dt / n
        x0, y0 = body.position
        a0 = body.angle
        touched = False
        commanded = False
        w.bumps = w.contact_bumpers() if w.in_contact else 0  # pressed now, or in this tick
        for k in range(n):
            if self._base is not None:
                for cmd, value in self._lagged.due(self._t_sim + k * h):
                    self._motion(cmd, value)
            v, omega = self._rates(h)
            if abs(v) > 1e-6 or abs(omega) > 1e-6:
                commanded = True
            hx, hy = body.rotation_vector
            px, py = body.position
            if self._base is not None:
                # Stage: stall bits only while it tries to translate, never for a rotation
                touched |= self._base.step(v * 1000.0, math.degrees(omega), h) and v != 0.0
            else:
                touched |= w.drive(v, omega, h) and commanded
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
        if touched:
            bits = codec.LEFT_STALL | codec.RIGHT_STALL
        if self.profile.bumpers:  # the segments the contacts of this tick pressed
            bits |= w.bumps
        self._bits = bits

    # ------------------------------------------------------------------ sensing
    def _ranges_mm(self, noise: bool = True) -> list[int]:
        """Every sonar's range [mm]: Stage's rays (with their noise), or the simulator's beams
        for the ring and nothing near (5 m) for the rest."""
        prof = self.profile
        if self._base is not None:
            body = self._sim.world.body
            x, y = body.position
            rng = self._rng if noise else np.random.default_rng(0)
            return ray_ranges(self._sim.world.space, x, y, body.angle, self._sonars,
                              prof.sonar_range_m, prof.sonar_noise_mm if noise else 0.0, rng)
        ranges = [min(0xFFFF, round(r * 1000.0)) for r in self._sim.sense().sonar]
        return ranges + [5000] * (prof.sonars - len(ranges))

    def _trailing(self) -> bytes:
        if not self.profile.trailing:
            return b""
        rot = round(math.degrees(self._omega) * 10.0)
        return _TRAILING.pack(0, 0, 0, 0, 0, BATTERY_DV, 0, rot, 0, 0, -127, 0)

    def _sip(self) -> codec.Sip:
        prof = self.profile
        theta = _wrap_rad(self._odo_theta())
        if prof.whole_degrees:
            theta = math.radians(round(math.degrees(theta)))
        half = math.degrees(self._omega) * prof.wheel_mm_s_per_deg_s
        sonars: tuple[tuple[int, int], ...] = ()
        if self.sonar_on:
            ranges = self._ranges_mm()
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
            extra=self._trailing(),
        )

    # ------------------------------------------------------------------ inspection
    def snapshot(self) -> EmulatorState:
        w = self._sim.world
        ring = self._ranges_mm(noise=False)[: self._n_sonars]
        sonar = (tuple(r / 1000.0 for r in ring) if self._base is not None
                 else self._sim.sense().sonar)  # fmt: skip
        return EmulatorState(
            open=self.open,
            motors_on=self.motors_on,
            sonar_on=self.sonar_on,
            pose=w.pose(),
            sonar=sonar,
            odometry=(self._odo[0], self._odo[1], math.degrees(_wrap_rad(self._odo_theta()))),
            v_mm_s=self._v,
            omega_deg_s=math.degrees(self._omega),
            commanded=self._commanded,
            stalled=bool(self._bits & (codec.LEFT_STALL | codec.RIGHT_STALL)),
            watchdog_trips=self.watchdog_trips,
            sessions=self.sessions,
            closes=self.closes,
            sips=self.sips,
            commands=tuple(self.commands),
            closed_at=self.closed_at,
        )
