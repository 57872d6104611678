"""How the link drives an action: velocity commands closed on odometry, as pure functions.

MobileSim's MOVE and HEAD are proportional controllers (a 250 mm MOVE takes ~14 s, most of it
in its tail), so an action is driven with VEL / RVEL instead: every SIP the remaining distance
(or angle) is measured from odometry and the speed for the next cycle chosen by
:func:`approach_speed` -- full speed, then the braking curve, then one cycle that lands on the
goal. The loop around it is :meth:`cnnav.p3at.robot.P3atRobot._servo`.
"""

from __future__ import annotations

import math

from cnnav.p3at.codec import Odometry


def approach_speed(
    remaining: float, *, top: float, decel: float, floor: float, cycle_s: float
) -> float:
    """The signed speed to command for the next cycle toward a goal ``remaining`` away.

    ``min(top, sqrt(2 decel |remaining|), |remaining| / cycle_s)``: the top speed, the speed
    from which braking at ``decel`` stops on the goal, and the speed that reaches it at the
    next SIP (a command holds for one cycle ``cycle_s`` [s]); at least ``floor``, with the sign
    of ``remaining``. Units: [unit] for ``remaining`` (mm or deg), [unit/s] for ``top`` and
    ``floor``, [unit/s^2] for ``decel``.
    """
    r = abs(remaining)
    speed = min(top, math.sqrt(2.0 * decel * r), r / cycle_s)
    return math.copysign(max(speed, floor), remaining)


def predict_remaining(now: float, before: float, cycles: int) -> float:
    """What will remain after one more cycle if the robot keeps the speed it had over the last
    ``cycles`` cycles (``before`` remained at their start, ``now`` remains): the robot does not
    change speed at once (inertia, its own acceleration limits), so the next command is chosen
    for where its momentum takes it."""
    return now - 0.5 * (before - now) / max(cycles, 1)


def along_mm(start: Odometry, odo: Odometry) -> float:
    """Signed displacement [mm] from ``start`` to ``odo`` along ``start``'s heading."""
    c, s = math.cos(start.theta_rad), math.sin(start.theta_rad)
    return (odo.x_mm - start.x_mm) * c + (odo.y_mm - start.y_mm) * s
