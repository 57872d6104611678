"""The P3-AT's bumpers (paper §3: "five bumpers for collision detection"; "for the obstacle
avoidance behavior both contact sensors (i.e. front and rear bumpers) and distance sensors
were considered"): which segments a contact presses, as pure functions.

A P3-AT has a front and a rear bumper of five segments each. cnnav lays them out as the SIP's
stall/bumper word does (SPEC §9: bit 0 left stall, bits 1-7 rear bumpers, bit 8 right stall,
bits 9-15 front bumpers): front segment i is bit ``9 + i``, rear segment i bit ``1 + i``, with
i = 0..4 from the robot's left to its right **[choice: SPEC gives the bit ranges, not the
order of the segments]**.

Geometry **[choice]** (config ``robot.bumpers``): the front bumper is the body's outline ahead
of ``front_x_m`` (the front face and both front diagonals of the octagon, as the P3-AT's
bumper wraps round its front corners), the rear bumper the outline behind ``rear_x_m``; the
sides have none. Each bumper is cut across the robot's width (``2 half_width_m``) into
``segments`` equal parts, segment 0 on the robot's left. A contact presses a bumper only when
it pushes along the robot's axis: the contact normal's component along the body's x axis is
at least ``press_cos`` (a switch closes when pushed in; a corner sliding along a wall at a
shallow angle does not press it).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

#: bit of front segment 0 and of rear segment 0 in the stall/bumper word
FRONT_SHIFT = 9
REAR_SHIFT = 1
#: segments of each bumper (a P3-AT's)
SEGMENTS = 5
#: every bumper bit of the word (seven a bumper: what the SIP has room for)
FRONT_MASK = 0x7F << FRONT_SHIFT
REAR_MASK = 0x7F << REAR_SHIFT


def segment(y_m: float, half_width_m: float, segments: int = SEGMENTS) -> int:
    """The segment (0 = leftmost) of a bumper ``2 half_width_m`` [m] wide, cut in
    ``segments`` equal parts across the robot, that a contact at lateral position ``y_m``
    [m, + left] presses (clipped to the bumper's ends)."""
    i = int(math.floor((half_width_m - y_m) / (2.0 * half_width_m / segments)))
    return min(max(i, 0), segments - 1)


def bumper_bits(points: Iterable[tuple[float, float]], normal_x: float, front_x_m: float,
                rear_x_m: float, half_width_m: float, press_cos: float = 0.0,
                segments: int = SEGMENTS) -> int:
    """The stall/bumper word's bumper bits pressed by the contact ``points`` of one contact
    [m, body frame: x forward, y left, about the rotation centre] whose normal has the
    body-frame x component ``normal_x`` (of a unit vector; its sign does not matter).

    A bumper is pressed only when the contact pushes along the robot's axis,
    ``|normal_x| >= press_cos`` (a bumper switch closes when it is pushed in, not when the
    robot's corner slides along a wall). The points ahead of ``front_x_m`` press the front
    bumper, those behind ``rear_x_m`` the rear one, every segment from the leftmost to the
    rightmost of them (a wall flat against the front face touches it at its two ends and
    presses it all); points beside the body press none."""
    if abs(normal_x) < press_cos:
        return 0
    bits = 0
    for shift, ys in ((FRONT_SHIFT, [y for x, y in points if x >= front_x_m]),
                      (REAR_SHIFT, [y for x, y in points if x <= rear_x_m])):
        if ys:
            left = segment(max(ys), half_width_m, segments)
            right = segment(min(ys), half_width_m, segments)
            for i in range(left, right + 1):
                bits |= 1 << (shift + i)
    return bits


def front_segments(bits: int, segments: int = SEGMENTS) -> tuple[int, ...]:
    """The front segments (0 = leftmost) pressed in a stall/bumper word."""
    return tuple(i for i in range(segments) if bits >> (FRONT_SHIFT + i) & 1)


def rear_segments(bits: int, segments: int = SEGMENTS) -> tuple[int, ...]:
    """The rear segments (0 = leftmost) pressed in a stall/bumper word."""
    return tuple(i for i in range(segments) if bits >> (REAR_SHIFT + i) & 1)
