"""The P3-AT (or MobileSim) behind the :class:`~cnnav.robot.Robot` interface, over a
:class:`~cnnav.p3at.link.P3atLink`.

Action ``act(Action(rotation_deg, forward_m, reverse_m))``, driven with velocity commands
closed on odometry and planned for the robot's own limits (:mod:`cnnav.p3at.motion`: its
CONFIG packet's accelerations unless the config sets them, the command lag; MobileSim's MOVE
and HEAD are proportional controllers with tails of many seconds):
    0. back off: VEL backwards by ``reverse_m`` (the bumper reflex's; skipped when 0), as the
       drive below;
    1. rotate: RVEL toward the odometric heading + ``rotation_deg`` (unwrapped: the robot turns
       the commanded way) at up to ``link.turn_deg_s``, each command the fastest from which the
       robot still stops on the goal (it never reverses, unless it went past by more than the
       tolerance); done within ``link.heading_tol_deg`` past or half of it short;
    2. drive: VEL toward ``forward_m`` along the heading at up to ``link.speed_mm_s``, planned
       the same way; done within ``link.distance_tol_mm`` past or half of it short, with both
       wheels below ``link.still_mm_s``; ``_drive`` also drives backwards (a negative
       distance);
    either ends with a STOP when it makes no progress for ``link.stall_s`` -- blocked if the
    robot reported a stall (a real block: a contact), else oscillation or not moving -- or
    after ``link.action_timeout_s`` plus twice its nominal duration. An action that ends
    outside the tolerance without a real block logs one warning; :attr:`tally` counts them
    (``motion_summary()``: result.json's ``link``). ``turned_deg`` is the odometric rotation,
    ``moved_m`` the net displacement along the heading;
    3. wait for every sonar to report again (``link.sonar_fresh_s``); the moving target steps.
    Any STALL or BUMPER bit in a SIP during the action sets ``collided``, and the bumper
    bits of all its SIPs are the reading's ``bumpers``; ``new_contact`` is
    its rising edge (collided after an action, or a reset, without): the robot reports bumps,
    not contacts, so two touches within one action, or a contact that ends and begins again
    between two colliding actions, count as one. The active target is
    checked against the pose after every SIP, like the simulator's sub-steps. Any exception
    inside ``act`` sends STOP before it propagates; SIGINT and SIGTERM, while the robot is
    open, first send STOP, ENABLE 0 and CLOSE (:mod:`cnnav.p3at.exits`).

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
from cnnav.p3at.exits import HaltOnSignal
from cnnav.p3at.link import LinkState, P3atLink
from cnnav.p3at.motion import (
    Axis,
    MotionTally,
    PhaseEnd,
    ProgressWindow,
    along_mm,
    nominal_s,
    plan_speed,
    travel_after,
)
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
        self.phase_ends: list[PhaseEnd] = []  # how the current action's motions ended
        self.tally = MotionTally()
        # SIGINT / SIGTERM: STOP, ENABLE 0, CLOSE before anything else (cnnav.p3at.exits)
        self._signals = HaltOnSignal(link.halt).install()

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
        self.tally = MotionTally()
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
        self.phase_ends.clear()
        t0, start = time.monotonic(), self.link.latest()
        try:
            back = self._drive(-action.reverse_m) if action.reverse_m > 0 else 0.0
            turned = self._rotate(rotation_deg, then_drive=forward_m > 0)
            moved = self._drive(forward_m)
            last = self._wait_still(2.0)
            self._fresh_sonars(last.count - 1)  # ranges measured at rest
        except BaseException:
            self.link.stop_motion()
            raise
        self._judge(action, start.odometry, last.odometry, moved, time.monotonic() - t0)
        moved += back  # the net displacement: a back-off counts negative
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
        self._signals.uninstall()
        self.link.close()

    @property
    def closed(self) -> bool:
        return self._closed

    # ------------------------------------------------------------------ extras
    def motion_summary(self) -> dict:
        """How the actions since the reset were driven (:class:`MotionTally`), for
        result.json and the log."""
        return self.tally.to_json()

    def _judge(self, action: Action, start: codec.Odometry, end: codec.Odometry,
               moved_m: float, seconds: float) -> None:
        """Count the action in :attr:`tally`; one warning if it ended outside the tolerance
        without a real block (stall bits, no motion) to explain it."""
        cfg = self.cfg
        heading_err = wrap_deg(end.theta_deg - start.theta_deg - action.rotation_deg)
        distance_err = (moved_m - action.forward_m) * 1000.0 if action.forward_m > 0 else 0.0
        ends = tuple(self.phase_ends)
        blocked = any(p.reason == "blocked" for p in ends)
        outside = abs(heading_err) > cfg.heading_tol_deg or abs(distance_err) > cfg.distance_tol_mm
        self.tally.add(ends, heading_err, distance_err, seconds, blocked, outside)
        if outside and not blocked:
            why = "; ".join(f"{p.what}: {p.reason}" for p in ends if p.reason != "done")
            log.warning(
                "action %d (rotate %.1f deg, drive %.3f m) ended outside +-%g deg / +-%g mm: "
                "heading %+.1f deg, distance %+.0f mm off%s", self.tally.actions,
                action.rotation_deg, action.forward_m, cfg.heading_tol_deg, cfg.distance_tol_mm,
                heading_err, distance_err, f" ({why})" if why else "",
            )  # fmt: skip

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
            lambda s: s.omega_deg_s,
            codec.rvel_cmd,
            self.link.limits.rot,
            floor=cfg.min_turn_deg_s,
            tol=cfg.heading_tol_deg,
            grain=math.degrees(codec.ANGLE_CONV),
            min_progress=1.0,
            rest=not then_drive,
            what=f"rotation by {rotation_deg:.1f} deg",
        )
        return end.odometry.theta_deg - start.odometry.theta_deg

    def _drive(self, distance_m: float) -> float:
        """Drive ``distance_m`` along the heading (VEL, closed on the odometric displacement
        along the heading at the start; negative: backwards); returns the net displacement
        along that heading [m] (signed)."""
        cfg = self.cfg
        mm = distance_m * 1000.0
        if abs(mm) <= cfg.distance_tol_mm / 2:
            return 0.0
        start = self.link.latest()
        end = self._servo(
            lambda s: mm - along_mm(start.odometry, s.odometry),
            lambda s: s.v_mm_s,
            codec.vel_cmd,
            self.link.limits.trans,
            floor=cfg.min_speed_mm_s,
            tol=cfg.distance_tol_mm,
            grain=self.link.info.dist_conv,
            min_progress=5.0,
            rest=True,
            what=f"move by {mm:.0f} mm",
        )
        return along_mm(start.odometry, end.odometry) / 1000.0

    def _servo(
        self,
        remaining: Callable[[LinkState], float],
        speed: Callable[[LinkState], float],
        command: Callable[[int], bytes],
        axis: Axis,
        *,
        floor: float,
        tol: float,
        grain: float,
        min_progress: float,
        rest: bool,
        what: str,
    ) -> LinkState:
        """Drive ``remaining(state)`` (signed, in the command's unit) to zero; ``speed(state)``
        is the robot's measured speed. After every SIP send ``command(speed)`` planned by
        :func:`~cnnav.p3at.motion.plan_speed` for the robot's ``axis`` limits and the
        command lag, never away from the goal; creep at ``floor`` onto a goal the robot
        stopped short of; done within ``tol`` / 2 of it (half the tolerance: MobileSim's
        THPOS is in whole degrees) and ``grain`` (a count of the odometry), with ``rest``: at
        rest (else once where it will stop is
        within it). Past it by more, at rest, it is driven back (a reversal, counted). Checks the active target after every SIP. Without
        progress of ``min_progress`` in ``stall_s`` it ends with a STOP (:func:`no_progress`
        tells a block from oscillation), and after ``action_timeout_s`` plus twice the nominal
        duration. Appends its :class:`PhaseEnd` to ``phase_ends``; returns the last state."""
        link, cfg, lag = self.link, self.cfg, self.link.limits.lag_s
        st = link.latest()
        e = remaining(st)
        ahead = 1.0 if e >= 0 else -1.0  # the goal's side: a plan never commands away from it
        band = tol / 2 + grain  # half the tolerance, and one count of the odometry
        t0 = time.monotonic()
        deadline = t0 + cfg.action_timeout_s + 2.0 * nominal_s(abs(e), axis)
        window = ProgressWindow(t0, abs(e), stall_s=cfg.stall_s, blocked_s=cfg.blocked_s,
                                min_progress=min_progress, still_mm_s=cfg.still_mm_s)
        sent: int | None = None
        zero_at = st.count  # the SIP after which the last command was sent
        reversals = behind = 0
        v_before = speed(st)
        reason = "done"
        while True:
            # r > 0: short of the goal; v: the speed now, the SIP's (a mean over its cycle)
            # carried on by half a cycle of its change
            r, v = e * ahead, (1.5 * speed(st) - 0.5 * v_before) * ahead
            prev = (sent or 0) * ahead
            if rest:  # at rest with 0 acting (the lag passed since it was sent)
                settled = (st.still_mm_s <= cfg.still_mm_s and sent == 0
                           and (st.count - zero_at) * cfg.cycle_s >= lag)
            else:  # where it stops, once 0 acts, is within the tolerance
                r_end = r - travel_after(0.0, v, prev, axis, lag, cfg.cycle_s)
                settled = abs(r_end) <= band
            if abs(r) <= band and settled:
                if sent != 0:
                    link.send(command(0))
                break
            if r < -band and abs(v) < floor:  # past it, at rest: back onto it (a reversal)
                ahead, reversals, r, v, prev = -ahead, reversals + 1, -r, -v, -prev
            if r <= band:
                u = 0.0
            else:  # planned for the lag after now: the SIP it starts from is ``late`` old
                late = (time.monotonic() - st.time_s) / link.sip_period_s * cfg.cycle_s
                behind += late > cfg.cycle_s / 2
                u = plan_speed(r, v, prev, axis, lag_s=lag + min(late, cfg.cycle_s),
                               cycle_s=cfg.cycle_s)
                if u < floor and abs(v) < floor:  # stopped short of the goal: creep onto it
                    u = floor
            out = round(u * ahead)
            if out != sent:
                link.send(command(out))
                sent, zero_at = out, st.count
            prev_st = st
            new = link.wait_new(st.count, 0.5)
            behind += len(new) > 1  # a cycle went by unanswered (this side was late)
            for s in new:
                v_before, st = speed(st), s
                e = remaining(s)
                pose = self._odometry_pose(s)
                self._targets.check(pose.x, pose.y)
            now = time.monotonic()
            if st is prev_st:
                continue
            if (why := window.update(now, st.sip, abs(e), arrived=abs(e) <= band)) is not None:
                reason = why
                log.info("%s: no progress: %s, STOP", what, why)
                link.send(codec.stop_cmd())
                break
            if now > deadline:
                reason = "timeout"
                log.info("%s: not done in time, STOP", what)
                link.send(codec.stop_cmd())
                break
        self.phase_ends.append(PhaseEnd(what, reason, e, tol, reversals, behind))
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
