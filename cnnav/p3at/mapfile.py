"""An arena as a MobileSim / ARIA ``.map`` file, so MobileSim simulates the same arena.

``cnnav arena export-map ARENA --out arena.map``, then ``MobileSim -m arena.map -R p3at`` and
``cnnav test --robot mobilesim``: the map's frame is the arena's (mm), so SIM_SET_POSE and
SIM_STAT need no transform. The map is text: a ``2D-Map`` header (bounds, point and line
counts), the start pose as a ``Cairn: RobotHome`` (MobileSim puts the robot there), then
``LINES``, one ``x1 y1 x2 y2`` [mm] per line, and ``DATA`` with one point ``x y`` [mm]: the
start of the first line, on a wall. AMRISim refuses a map with ``NumPoints: 0`` ("ArMapScan:
'NumPoints:' bad argument", "Could not load map", issue 25); one point on a wall adds nothing
the lines do not have.

Walls are thick (capsules of the arena's thickness): each segment becomes the outline of its
rectangle, lengthened by the half-thickness at both ends, so the faces the sonars and the
body meet are where cnnav's simulator has them; obstacles are their outlines (a circle as a
polygon of ``CIRCLE_SIDES`` sides around it).
"""

from __future__ import annotations

import math

from cnnav.arena import Arena, Box, Circle, Point
from cnnav.robot.interface import Pose

CIRCLE_SIDES = 24

Segment = tuple[Point, Point]


def _outline(points: list[Point]) -> list[Segment]:
    return [(points[i], points[(i + 1) % len(points)]) for i in range(len(points))]


def capsule_outline(a: Point, b: Point, r: float) -> list[Segment]:
    """The four sides of the rectangle around segment ``a``-``b`` [m], ``r`` [m] on every
    side (the segment lengthened by ``r`` at both ends)."""
    length = math.dist(a, b)
    ux, uy = ((b[0] - a[0]) / length, (b[1] - a[1]) / length) if length else (1.0, 0.0)
    nx, ny = -uy * r, ux * r
    a0, b0 = (a[0] - ux * r, a[1] - uy * r), (b[0] + ux * r, b[1] + uy * r)
    return _outline([(a0[0] + nx, a0[1] + ny), (b0[0] + nx, b0[1] + ny),
                     (b0[0] - nx, b0[1] - ny), (a0[0] - nx, a0[1] - ny)])  # fmt: skip


def obstacle_outline(ob) -> list[Segment]:
    """The edges of an obstacle [m]; a circle as a circumscribed polygon."""
    if isinstance(ob, Circle):
        r = ob.r / math.cos(math.pi / CIRCLE_SIDES)
        step = 2 * math.pi / CIRCLE_SIDES
        return _outline([(ob.x + r * math.cos(k * step), ob.y + r * math.sin(k * step))
                         for k in range(CIRCLE_SIDES)])  # fmt: skip
    if isinstance(ob, Box):
        return _outline(ob.corners())
    return _outline(list(ob.points))


def map_lines(arena: Arena) -> list[Segment]:
    """Every line of the map [m]: wall outlines, then obstacle outlines."""
    lines = [s for a, b, r in arena.wall_capsules() for s in capsule_outline(a, b, r)]
    return lines + [s for ob in arena.obstacles for s in obstacle_outline(ob)]


def map_text(arena: Arena, home: Pose) -> str:
    """The ``.map`` file of ``arena`` with the robot's home at ``home``."""
    mm = [tuple(round(v * 1000) for v in (a[0], a[1], b[0], b[1])) for a, b in map_lines(arena)]
    xs = [v for x1, _, x2, _ in mm for v in (x1, x2)] or [0]
    ys = [v for _, y1, _, y2 in mm for v in (y1, y2)] or [0]
    hx, hy = round(home.x * 1000), round(home.y * 1000)
    px, py = (mm[0][0], mm[0][1]) if mm else (hx, hy)  # the one data point: on a wall
    head = [
        "2D-Map",
        f"MinPos: {min(xs + [hx])} {min(ys + [hy])}",
        f"MaxPos: {max(xs + [hx])} {max(ys + [hy])}",
        "NumPoints: 1",
        "PointsAreSorted: false",
        f"LineMinPos: {min(xs)} {min(ys)}",
        f"LineMaxPos: {max(xs)} {max(ys)}",
        f"NumLines: {len(mm)}",
        "LinesAreSorted: false",
        f'Cairn: RobotHome {hx} {hy} {home.theta_deg:.1f} "" ICON "start"',
        "LINES",
    ]
    body = [f"{x1} {y1} {x2} {y2}" for x1, y1, x2, y2 in mm]
    return "\n".join([*head, *body, "DATA", f"{px} {py}", ""])
