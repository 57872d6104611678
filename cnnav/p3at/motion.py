"""How the link drives an action: velocity commands closed on odometry, planned for the robot's
own limits, as pure functions.

MobileSim's MOVE and HEAD are proportional controllers (a 250 mm MOVE takes ~14 s, most of it
in its tail), so an action is driven with VEL / RVEL instead. The robot follows a velocity
command at its own accelerations, a lag after it was sent (AMRISim: 0.1-0.2 s, and it turns at
most 43 deg/s whatever is asked), so every SIP the link plans the next command for where the
robot's momentum takes it (:func:`plan_speed`): the fastest command from which the robot, once
the command acts and the next one (0) follows, still stops on the goal. The limits come from
the robot's CONFIG packet where it reports them, as ARIA's ArRobot reads them, or from the
config (:func:`resolve_limits`). The loop around it is :meth:`cnnav.p3at.robot.P3atRobot._servo`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cnnav.config import LinkConfig
from cnnav.p3at import codec

#: a P3-AT firmware's default accelerations, when the robot reports none [mm/s^2], [deg/s^2]
FALLBACK_ACCEL_MM_S2 = 300.0
FALLBACK_ACCEL_DEG_S2 = 100.0


@dataclass(frozen=True, slots=True)
class Axis:
    """The limits of one motion (translation or rotation): ``top`` [unit/s], ``accel`` and
    ``decel`` [unit/s^2] (unit: mm or deg)."""

    top: float
    accel: float
    decel: float


@dataclass(frozen=True, slots=True)
class MotionLimits:
    """What the link plans with: ``trans`` [mm] and ``rot`` [deg] :class:`Axis`, the command
    lag ``lag_s`` [s], and where the accelerations came from (``source``: "CONFIG" or
    "defaults"; the config's values win over either)."""

    trans: Axis
    rot: Axis
    lag_s: float
    source: str

    def describe(self) -> str:
        t, r = self.trans, self.rot
        return (f"{t.top:.0f} mm/s, {t.accel:.0f} / {t.decel:.0f} mm/s^2; {r.top:.0f} deg/s, "
                f"{r.accel:.0f} / {r.decel:.0f} deg/s^2 ({self.source}); lag {self.lag_s} s")


def _capped(value: float, top: int | None) -> float:
    return min(value, top) if top else value


LAG_TCP_S = 0.2  # the command lag when the config gives none: MobileSim over TCP [s] ...
LAG_SERIAL_S = 0.05  # ... a P3-AT's firmware on its serial port (it acts at once) [s]


def resolve_limits(cfg: LinkConfig, reported: codec.RobotMotion | None,
                   serial: bool = False) -> MotionLimits:
    """The limits of an action: the top speeds are the config's (``speed_mm_s``,
    ``turn_deg_s``, at most the robot's tops); the accelerations the config's where it sets
    them, else the robot's current ones from its CONFIG packet (``reported``), else a
    P3-AT firmware's defaults; each at most the robot's top acceleration. The lag: the
    config's, else by transport (``serial``: a P3-AT; else MobileSim over TCP)."""
    r = reported

    def pick(own: float | None, current: int, fallback: float, top: int) -> float:
        value = own if own is not None else (current or fallback)
        return _capped(float(value), top)

    if r is None:
        r = codec.RobotMotion(0, 0, 0, 0, 0, 0, 0, 0, 0, 0)
    trans = Axis(
        top=_capped(float(cfg.speed_mm_s), r.trans_vel_top),
        accel=pick(cfg.accel_mm_s2, r.trans_acc, FALLBACK_ACCEL_MM_S2, r.trans_acc_top),
        decel=pick(cfg.decel_mm_s2, r.trans_decel, FALLBACK_ACCEL_MM_S2, r.trans_acc_top),
    )
    rot = Axis(
        top=_capped(float(cfg.turn_deg_s), r.rot_vel_top),
        accel=pick(cfg.accel_deg_s2, r.rot_acc, FALLBACK_ACCEL_DEG_S2, r.rot_acc_top),
        decel=pick(cfg.decel_deg_s2, r.rot_decel, FALLBACK_ACCEL_DEG_S2, r.rot_acc_top),
    )
    lag = cfg.lag_s if cfg.lag_s is not None else (LAG_SERIAL_S if serial else LAG_TCP_S)
    return MotionLimits(trans, rot, lag, "CONFIG" if reported is not None else "defaults")


def setting_commands(cfg: LinkConfig, limits: MotionLimits) -> list[bytes]:
    """What the link sends at open: SETV and SETRV (the tops of an action), and SETA / SETRA
    for each acceleration the config sets (the robot then has it)."""
    out = [codec.setv_cmd(round(limits.trans.top)), codec.setrv_cmd(round(limits.rot.top))]
    for value, cmd, decel in (
        (cfg.accel_mm_s2, codec.seta_cmd, False), (cfg.decel_mm_s2, codec.seta_cmd, True),
        (cfg.accel_deg_s2, codec.setra_cmd, False), (cfg.decel_deg_s2, codec.setra_cmd, True),
    ):  # fmt: skip
        if value is not None:
            out.append(cmd(round(value), decel))
    return out


def ramp_travel(v: float, target: float, accel: float, decel: float, t: float
                ) -> tuple[float, float]:
    """(distance, end speed) after ``t`` [s] of a speed going from ``v`` toward ``target``
    at ``accel`` (speeding up) or ``decel`` (slowing down): the robot's response to a
    velocity command. Units [unit], [unit/s], [unit/s^2]."""
    if t <= 0:
        return 0.0, v
    rate = accel if (v * target >= 0 and abs(target) > abs(v)) else decel
    t_reach = abs(target - v) / rate if rate > 0 else math.inf
    if t_reach >= t:
        end = v + math.copysign(rate * t, target - v)
        return (v + end) / 2.0 * t, end
    return (v + target) / 2.0 * t_reach + target * (t - t_reach), target


def stop_distance(v: float, decel: float) -> float:
    """Distance [unit] to stop from ``v`` [unit/s] >= 0 at ``decel`` [unit/s^2]."""
    return v * v / (2.0 * decel) if v > 0 else 0.0


def travel_after(u: float, v: float, prev: float, axis: Axis, lag_s: float,
                 cycle_s: float) -> float:
    """How far the robot goes, from now, if ``u`` is commanded now and 0 after one cycle:
    the previous command ``prev`` acts for ``lag_s`` more, ``u`` for ``cycle_s``, then it
    stops at ``axis.decel``. ``v``: its speed now. All toward the goal (>= 0 forward)."""
    d0, v1 = ramp_travel(v, prev, axis.accel, axis.decel, lag_s)
    d1, v2 = ramp_travel(v1, u, axis.accel, axis.decel, cycle_s)
    return d0 + d1 + stop_distance(v2, axis.decel)


def plan_speed(remaining: float, v: float, prev: float, axis: Axis, *, lag_s: float,
               cycle_s: float) -> float:
    """The speed to command toward a goal ``remaining`` ahead (> 0) [unit]: the braking curve
    at ``axis.decel`` where the command will act. The robot, at speed ``v`` now, follows the
    previous command ``prev`` for ``lag_s`` more (:func:`ramp_travel`), which leaves ``x``;
    the command ``u`` then holds for a cycle, so it is the speed from which a cycle at ``u``
    and braking still stop on the goal: ``u cycle_s + u^2 / (2 decel) = x`` (with an
    unbounded deceleration: ``x / cycle_s``, the goal at the next SIP). At most ``axis.top``;
    never negative (a plan does not reverse); 0 when the lag alone reaches the goal.
    Following it, the commands slow down at ``decel``, which the robot can follow (it brakes
    at least that hard), so it neither overshoots nor stops to start again."""
    d0, _ = ramp_travel(v, prev, axis.accel, axis.decel, lag_s)
    x = remaining - d0
    if x <= 0:
        return 0.0
    a, t = axis.decel, cycle_s
    return min(axis.top, a * (math.sqrt(t * t + 2.0 * x / a) - t))


def along_mm(start: codec.Odometry, odo: codec.Odometry) -> float:
    """Signed displacement [mm] from ``start`` to ``odo`` along ``start``'s heading."""
    c, s = math.cos(start.theta_rad), math.sin(start.theta_rad)
    return (odo.x_mm - start.x_mm) * c + (odo.y_mm - start.y_mm) * s


def nominal_s(distance: float, axis: Axis) -> float:
    """The time [s] of the fastest stop-to-stop motion over ``distance`` [unit] within
    ``axis``: a trapezoid of speed (or a triangle, too short to reach the top)."""
    a, d, top = axis.accel, axis.decel, axis.top
    if distance >= top * top / 2.0 * (1.0 / a + 1.0 / d):
        return distance / top + top / (2.0 * a) + top / (2.0 * d)
    peak = math.sqrt(2.0 * distance * a * d / (a + d))
    return peak / a + peak / d


STALL_BITS = codec.LEFT_STALL | codec.RIGHT_STALL


class ProgressWindow:
    """The blocked rule: progress toward the goal (the remaining distance shrinking by
    ``min_progress`` [unit]). :meth:`update` with every SIP returns why a motion without
    progress ends: "blocked" (the robot reported a stall and made none for ``blocked_s``
    [s]: a real block), "oscillation" (it moved, without a stall, and got no nearer for
    ``stall_s`` [s]), "not moving" (neither, for ``stall_s``: it does not follow its
    commands); None while it progresses, or has arrived."""

    def __init__(self, now: float, distance: float, *, stall_s: float, blocked_s: float,
                 min_progress: float, still_mm_s: float):
        self.stall_s, self.blocked_s = stall_s, blocked_s
        self.min_progress, self.still_mm_s = min_progress, still_mm_s
        self._restart(now, distance)

    def _restart(self, now: float, distance: float) -> None:
        self.t, self.best, self.stalled, self.moving = now, distance, False, False

    def update(self, now: float, sip: codec.Sip, distance: float, arrived: bool) -> str | None:
        if arrived or self.best - distance >= self.min_progress:
            self._restart(now, distance)
            return None
        self.stalled |= bool(sip.stall_bumpers & STALL_BITS)
        self.moving |= max(abs(sip.l_vel), abs(sip.r_vel)) > self.still_mm_s
        if self.stalled and now - self.t > self.blocked_s:
            return "blocked"
        if now - self.t <= self.stall_s:
            return None
        return "oscillation" if self.moving else "not moving"


@dataclass(frozen=True, slots=True)
class PhaseEnd:
    """How a rotation or a move ended: ``reason`` ("done", or what :class:`ProgressWindow`
    said, or "timeout"), the signed ``error`` left (> 0: short of the goal) and the
    tolerance ``tol`` [unit], the ``reversals`` (driven back after going past), and the
    cycles this side fell behind the robot (``late``: a command planned from a SIP more than
    half a cycle old, or a SIP that came with the next one unanswered; a loaded machine)."""

    what: str
    reason: str
    error: float
    tol: float
    reversals: int = 0
    late: int = 0


@dataclass(slots=True)
class MotionTally:
    """How a run's actions were driven (since the reset): ``actions``; ``outside``: those that
    ended outside the tolerance without a real block (each warned about), ``blocked``: those
    a real block ended (stall bits, no motion); the ``oscillations``, ``not_moving`` and
    ``timeouts`` among the motions; ``reversals`` (driven back after going past); ``late``
    cycles (this side behind the robot, :class:`PhaseEnd`); the largest heading [deg] and
    distance [mm] errors of the actions not blocked; the wall time [s]."""

    actions: int = 0
    outside: int = 0
    blocked: int = 0
    oscillations: int = 0
    not_moving: int = 0
    timeouts: int = 0
    reversals: int = 0
    late: int = 0
    max_heading_err_deg: float = 0.0
    max_distance_err_mm: float = 0.0
    seconds: float = 0.0

    def add(self, ends: tuple[PhaseEnd, ...], heading_err: float, distance_err: float,
            seconds: float, blocked: bool, outside: bool) -> None:
        self.actions += 1
        self.seconds += seconds
        self.blocked += blocked
        self.outside += outside and not blocked
        reasons = [p.reason for p in ends]
        self.oscillations += reasons.count("oscillation")
        self.not_moving += reasons.count("not moving")
        self.timeouts += reasons.count("timeout")
        self.reversals += sum(p.reversals for p in ends)
        self.late += sum(p.late for p in ends)
        if not blocked:
            self.max_heading_err_deg = max(self.max_heading_err_deg, abs(heading_err))
            self.max_distance_err_mm = max(self.max_distance_err_mm, abs(distance_err))

    def to_json(self) -> dict:
        n = max(self.actions, 1)
        return {
            "actions": self.actions, "outside_tolerance": self.outside, "blocked": self.blocked,
            "oscillations": self.oscillations, "not_moving": self.not_moving,
            "timeouts": self.timeouts, "reversals": self.reversals, "late_commands": self.late,
            "largest_heading_error_deg": round(self.max_heading_err_deg, 2),
            "largest_distance_error_mm": round(self.max_distance_err_mm, 1),
            "s_per_action": round(self.seconds / n, 3),
        }  # fmt: skip
