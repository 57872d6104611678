"""The P3-AT (or MobileSim) behind the :class:`~cnnav.robot.Robot` interface, over a
:class:`~cnnav.p3at.link.P3atLink`.

Action ``act(Action(rotation_deg, forward_m, reverse_m))``, driven with velocity commands
closed on odometry (:mod:`cnnav.p3at.motion`; MobileSim's MOVE and HEAD are proportional
controllers with tails of many seconds):
    0. back off: VEL backwards by ``reverse_m`` (the bumper reflex's; skipped when 0), as the
       drive below;
    1. rotate: RVEL toward the odometric heading + ``rotation_deg`` (unwrapped: the robot turns
       the commanded way) at up to ``link.turn_deg_s``, slowing down on the braking curve of
       ``link.decel_deg_s2``; done within half of ``link.heading_tol_deg``;
    2. drive: VEL toward ``forward_m`` along the heading at up to ``link.speed_mm_s``, braking
       at ``link.decel_mm_s2``; done within half of ``link.distance_tol_mm`` with both wheels
       below ``link.still_mm_s``;
    either gives up with a STOP when it makes no progress for ``link.stall_s`` (blocked) or after
    ``link.action_timeout_s`` plus twice its nominal duration; on MobileSim an action of the
    default size takes about 1.5 s;
    3. wait for every sonar to report again (``link.sonar_fresh_s``); the moving target steps.
    Any STALL or BUMPER bit in a SIP during the action sets ``collided``, and the bumper
    bits of all its SIPs are the reading's ``bumpers``; ``new_contact`` is
    its rising edge (collided after an action, or a reset, without): the robot reports bumps,
    not contacts, so two touches within one action, or a contact that ends and begins again
    between two colliding actions, count as one. The active target is
    checked against the pose after every SIP, like the simulator's sub-steps. Any exception
    (including Ctrl-C) inside ``act`` sends STOP before it propagates.

Observation ``sense() -> Reading``:
    ``sonar``: the last range of every ring sonar (the robot reports only the sonars fired since
    the last SIP; MobileSim all of them), clipped to [min_m, max_m]; pair minima per config;
    the target sensor (``link.target_source = "odometry"``): bearing and distance of the active
    target's arena position from the odometric pose, within ``robot.target`` range and cone.

Poses: odometry is integrated from the SIPs and mapped into the arena frame so that at
``reset(pose=P)`` it reads P (the robot is put at P: by SIM_SET_POSE with MobileSim, by the
operator on the real robot). ``Reading.pose`` is MobileSim's true pose (SIM_STAT) when
``link.true_pose`` and the simulator answers SIM_STAT consistently at reset; otherwise the
odometric pose. Ground truth (target bearing, targets found) uses ``Reading.pose``; the target
sensor always uses odometry, as on the real robot. Every :meth:`sense` appends
(time, odometry, true pose or None) to ``pose_log`` (cleared at every reset).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from cnnav.arena import Arena
from cnnav.config import ExperimentConfig
from cnnav.p3at import codec
from cnnav.p3at.link import LinkState, P3atLink
from cnnav.p3at.motion import along_mm, approach_speed, predict_remaining
from cnnav.robot.bumpers import FRONT_MASK, REAR_MASK
from cnnav.robot.interface import (
    Action,
    Pose,
    Reading,
    Robot,
    RobotClosedError,
    check_action,
    wrap_deg,
)
from cnnav.robot.reading import ActionOutcome, assemble_reading
from cnnav.robot.targets import Point, TargetQueue

log = logging.getLogger(__name__)

COLLISION_BITS = codec.LEFT_STALL | codec.RIGHT_STALL | codec.REAR_BUMPERS | codec.FRONT_BUMPERS
TRUTH_TOL_M = 0.1  # at reset, SIM_STAT must agree with the requested pose within this [m] ...
TRUTH_TOL_DEG = 5.0  # ... and this [deg], else the true pose is not used


def odometry_pose(ref: codec.Odometry, at: Pose, odo: codec.Odometry) -> Pose:
    """The arena pose of odometry ``odo``, given that odometry ``ref`` was at arena pose ``at``.

    The controller's frame is rotated by ``phi = at.theta - ref.theta`` onto the arena's:
    ``x = at.x + R(phi) (odo.xy - ref.xy) / 1000``, ``theta = at.theta + (odo.theta -
    ref.theta)``; lengths in mm (odometry) and m (poses), angles in deg (poses).
    """
    phi = math.radians(at.theta_deg) - ref.theta_rad
    dx, dy = odo.x_mm - ref.x_mm, odo.y_mm - ref.y_mm
    c, s = math.cos(phi), math.sin(phi)
    return Pose(
        at.x + (c * dx - s * dy) / 1000.0,
        at.y + (s * dx + c * dy) / 1000.0,
        wrap_deg(at.theta_deg + math.degrees(odo.theta_rad - ref.theta_rad)),
    )


@dataclass(frozen=True, slots=True)
class PoseSample:
    """One entry of ``P3atRobot.pose_log``: wall time since reset [s], odometric pose, true pose
    (MobileSim's SIM_STAT, None when not available)."""

    time_s: float
    odometry: Pose
    truth: Pose | None


class P3atRobot(Robot):
    """A Pioneer P3-AT or MobileSim over an open :class:`P3atLink` (see the module docstring).

    Parameters: ``config`` (``robot.sonar``, ``robot.target``, ``link``), ``arena`` (target
    positions, start pose), ``link`` (open; this robot closes it), ``simulator`` (the other end
    is MobileSim: SIM_SET_POSE at reset and SIM_STAT true poses).
    """

    #: Ctrl-C stops the real robot at once (``act`` sends STOP), never after the action
    defer_interrupts = False

    def __init__(
        self, config: ExperimentConfig, arena: Arena, link: P3atLink, *, simulator: bool = False
    ):
        self.config = config
        self.arena = arena
        self.link = link
        self.simulator = simulator
        self.cfg = config.link
        self.pose_log: list[PoseSample] = []
        self._closed = False
        self._ref: tuple[codec.Odometry, Pose] | None = None
        self._targets: TargetQueue | None = None
        self._rng: np.random.Generator | None = None
        self._truth = False
        self._t0 = time.monotonic()
        self._last = ActionOutcome()
        self._static = None  # pymunk space of the arena, for occlusion and the moving target

    # ------------------------------------------------------------------ interface
    def reset(
        self,
        *,
        rng: np.random.Generator,
        pose: Pose | None = None,
        targets: Iterable[int] | None = None,
    ) -> Reading:
        self._require_link()
        pose = pose if pose is not None else self.arena.start_pose()
        link = self.link
        self._targets = self._ref = None
        link.send(codec.stop_cmd())
        self._wait_still(2.0)
        if self.simulator and self.cfg.set_pose:
            link.send(
                codec.sim_set_pose_cmd(
                    round(pose.x * 1000), round(pose.y * 1000), round(pose.theta_deg)
                )
            )
            after = link.latest().count
            for _ in range(2):  # let the teleport reach the SIPs
                after = max([s.count for s in link.wait_new(after, 1.0)] or [after])
        truth = self._check_truth(pose) if self.simulator and self.cfg.true_pose else None
        self._truth = truth is not None
        self._ref = (link.latest().odometry, truth or pose)  # odometry starts where it really is
        seq = self.arena.default_sequence() if targets is None else targets
        self._targets = TargetQueue(self.arena, seq)
        self._rng = rng
        self._t0 = time.monotonic()
        self._last = ActionOutcome()
        self.pose_log.clear()
        self._fresh_sonars(link.latest().count - 1)
        link.take_bumps()
        return self.sense()

    def sense(self) -> Reading:
        self._require_reset()
        cfg = self.config.robot
        st = self.link.latest()
        odo = self._odometry_pose(st)
        truth = self._true_pose() if self._truth else None
        pose = truth or odo
        self.pose_log.append(PoseSample(time.monotonic() - self._t0, odo, truth))
        ranges = self._ranges(st)
        return assemble_reading(
            ranges=ranges, robot=cfg, pose=pose, sensor_pose=odo, targets=self._targets,
            last=self._last, time_s=time.monotonic() - self._t0, line_clear=self._clear_line,
        )

    def act(self, action: Action) -> None:
        rotation_deg, forward_m = action.rotation_deg, action.forward_m
        self._require_reset()
        check_action(action)
        tq = self._targets
        n_found = len(tq.found)
        self.link.take_bumps()
        try:
            moved = self._drive(-action.reverse_m) if action.reverse_m > 0 else 0.0
            turned = self._rotate(rotation_deg, then_drive=forward_m > 0)
            moved += self._drive(forward_m)
            last = self._wait_still(2.0)
            self._fresh_sonars(last.count - 1)  # ranges measured at rest
        except BaseException:
            self.link.stop_motion()
            raise
        bits = self.link.take_bumps()
        collided = bool(bits & COLLISION_BITS)
        if self.arena.moving is not None:
            tq.move(self._rng, self._is_free)
        pose = self._true_pose() if self._truth else None
        if pose is not None:
            tq.check(pose.x, pose.y)
        # no contact state on the robot: a new contact is an action with bumps after one without
        new_contact = collided and not self._last.collided
        self._last = ActionOutcome(collided, new_contact, tuple(tq.found[n_found:]), turned,
                                   moved, bits & (FRONT_MASK | REAR_MASK))

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self.link.close()

    @property
    def closed(self) -> bool:
        return self._closed

    # ------------------------------------------------------------------ extras
    def odometry(self) -> Pose:
        """The odometric pose in the arena frame (after :meth:`reset`)."""
        self._require_reset()
        return self._odometry_pose(self.link.latest())

    def true_pose(self) -> Pose | None:
        """MobileSim's true pose (SIM_STAT), None if not available."""
        self._require_reset()
        return self._true_pose() if self._truth else None

    # ------------------------------------------------------------------ motion
    def _rotate(self, rotation_deg: float, then_drive: bool) -> float:
        """Turn by ``rotation_deg`` on the spot (RVEL, closed on the odometric heading, which
        is unwrapped: the robot turns the commanded way); returns the rotation done [deg]."""
        cfg = self.cfg
        start = self.link.latest()
        goal = start.odometry.theta_deg + rotation_deg
        if abs(rotation_deg) <= cfg.heading_tol_deg / 2:
            return 0.0
        end = self._servo(
            lambda s: goal - s.odometry.theta_deg,
            codec.rvel_cmd,
            top=cfg.turn_deg_s,
            decel=cfg.decel_deg_s2,
            floor=cfg.min_turn_deg_s,
            tol=cfg.heading_tol_deg,
            min_progress=1.0,
            rest=not then_drive,
            what=f"rotation by {rotation_deg:.1f} deg",
        )
        return end.odometry.theta_deg - start.odometry.theta_deg

    def _drive(self, forward_m: float) -> float:
        """Drive ``forward_m`` along the heading (negative: backwards; VEL, closed on the
        odometric displacement along the heading at the start); returns the odometric path
        length [m]."""
        cfg = self.cfg
        mm = forward_m * 1000.0
        if abs(mm) <= cfg.distance_tol_mm / 2:
            return 0.0
        start = self.link.latest()
        path = [0.0, start.odometry]

        def remaining(s: LinkState) -> float:
            o, p = s.odometry, path[1]
            if s.count > start.count and o is not p:
                path[0] += math.hypot(o.x_mm - p.x_mm, o.y_mm - p.y_mm)
                path[1] = o
            return mm - along_mm(start.odometry, o)

        self._servo(
            remaining,
            codec.vel_cmd,
            top=cfg.speed_mm_s,
            decel=cfg.decel_mm_s2,
            floor=cfg.min_speed_mm_s,
            tol=cfg.distance_tol_mm,
            min_progress=5.0,
            rest=True,
            what=f"move by {mm:.0f} mm",
        )
        return path[0] / 1000.0

    def _servo(
        self,
        remaining: Callable[[LinkState], float],
        command: Callable[[int], bytes],
        *,
        top: float,
        decel: float,
        floor: float,
        tol: float,
        min_progress: float,
        rest: bool,
        what: str,
    ) -> LinkState:
        """Drive ``remaining(state)`` (signed, in the command's unit) to zero: after every SIP
        send ``command(speed)`` with :func:`~cnnav.p3at.motion.approach_speed`; within half of
        ``tol`` send 0 and, with ``rest``, wait for the wheels to stop (a coast out of the band
        is driven back). Checks the active target after every SIP. STOP when ``remaining``
        shrinks by less than ``min_progress`` in ``stall_s`` (blocked) or after
        ``action_timeout_s`` plus twice the nominal duration. Returns the last state."""
        link, cfg = self.link, self.cfg
        st = link.latest()
        e = ahead = remaining(st)
        deadline = time.monotonic() + cfg.action_timeout_s + 2.0 * abs(e) / top
        mark_t, mark_e = time.monotonic(), abs(e)
        sent: int | None = None
        while True:
            arrived = abs(e) <= tol / 2 and abs(ahead) <= tol / 2
            if arrived and (not rest or st.still_mm_s <= cfg.still_mm_s):
                if sent != 0:
                    link.send(command(0))
                return st
            speed = 0 if arrived else round(
                approach_speed(ahead, top=top, decel=decel, floor=floor, cycle_s=cfg.cycle_s)
            )
            if speed != sent:
                link.send(command(speed))
                sent = speed
            prev, before = st, e
            for s in link.wait_new(st.count, 0.5):
                st = s
                e = remaining(s)
                pose = self._odometry_pose(s)
                self._targets.check(pose.x, pose.y)
            if st.count > prev.count:  # where the robot's momentum takes it in the next cycle
                ahead = predict_remaining(e, before, st.count - prev.count)
            now = time.monotonic()
            if mark_e - abs(e) >= min_progress or arrived:
                mark_t, mark_e = now, abs(e)
            elif now - mark_t > cfg.stall_s:
                log.info("%s: no progress for %.1f s: blocked, STOP", what, now - mark_t)
                link.send(codec.stop_cmd())
                return st
            if now > deadline:
                log.warning("%s: not done in time, STOP", what)
                link.send(codec.stop_cmd())
                return st

    def _wait_still(self, timeout: float) -> LinkState:
        """The first state with both wheels at rest (or the last one after ``timeout`` [s])."""
        link = self.link
        last = link.latest()
        if last.still_mm_s <= self.cfg.still_mm_s:
            return last
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for s in link.wait_new(last.count, 0.5):
                last = s
                if self._targets is not None:
                    pose = self._odometry_pose(s)
                    self._targets.check(pose.x, pose.y)
                if s.still_mm_s <= self.cfg.still_mm_s:
                    return s
        return last

    def _fresh_sonars(self, after: int) -> None:
        """Wait until every ring sonar has reported in a SIP later than ``after``."""
        link = self.link
        deadline = time.monotonic() + self.cfg.sonar_fresh_s
        last = link.latest()
        while min(last.sonar_seen) <= after:
            left = deadline - time.monotonic()
            if left <= 0:
                stale = [i for i, c in enumerate(last.sonar_seen) if c <= after]
                log.info("sonars %s did not report again in %.1f s", stale, self.cfg.sonar_fresh_s)
                return
            new = link.wait_new(last.count, left)
            if new:
                last = new[-1]

    # ------------------------------------------------------------------ poses and sensors
    def _odometry_pose(self, st: LinkState) -> Pose:
        ref, at = self._ref
        return odometry_pose(ref, at, st.odometry)

    def _true_pose(self) -> Pose | None:
        stat = self.link.sim_stat()
        if stat is None:
            log.warning("no SIM_STAT answer: Reading.pose falls back to odometry")
            self._truth = False
            return None
        return Pose(stat.x_mm / 1000.0, stat.y_mm / 1000.0, wrap_deg(stat.theta_deg))

    def _check_truth(self, pose: Pose) -> Pose | None:
        """The true pose if SIM_STAT answers and puts the robot where it was sent, else None."""
        stat = self.link.sim_stat()
        if stat is None:
            log.warning("the simulator does not answer SIM_STAT: Reading.pose is odometry")
            return None
        truth = Pose(stat.x_mm / 1000.0, stat.y_mm / 1000.0, wrap_deg(stat.theta_deg))
        if (
            truth.distance_to(pose.x, pose.y) > TRUTH_TOL_M
            or abs(wrap_deg(truth.theta_deg - pose.theta_deg)) > TRUTH_TOL_DEG
        ):
            log.warning(
                "SIM_STAT reports %s after reset to %s: the simulator's map frame differs "
                "from the arena's (or SIM_SET_POSE failed); Reading.pose is odometry",
                truth,
                pose,
            )
            return None
        return truth

    def _ranges(self, st: LinkState) -> tuple[float, ...]:
        sonar = self.config.robot.sonar
        out = []
        for mm in st.sonar_mm:
            r = sonar.max_m if mm is None else mm / 1000.0
            out.append(float(min(max(r, sonar.min_m), sonar.max_m)))
        return tuple(out)

    def _space(self):
        if self._static is None:
            from cnnav.robot import world

            self._static = world.static_space(self.arena)[0]
        return self._static

    def _clear_line(self, a: Point, b: Point) -> bool:
        from cnnav.robot import world

        return self._space().segment_query_first(a, b, 0.0, world.wall_filter()) is None

    def _is_free(self, a: Point, b: Point) -> bool:
        """Can the moving target step from a to b (as in the simulator)?"""
        from cnnav.robot import world

        m = self.arena.moving
        space = self._space()
        return (
            self.arena.bounds.contains(*b)
            and space.segment_query_first(a, b, 0.0, world.wall_filter()) is None
            and world.clearance(space, b, m.clearance_m) >= m.clearance_m
        )

    # ------------------------------------------------------------------ guards
    def _require_link(self) -> None:
        if self._closed:
            raise RobotClosedError("the robot is closed")
        self.link.check()

    def _require_reset(self) -> None:
        self._require_link()
        if self._ref is None:
            raise RobotClosedError("call reset() first")
