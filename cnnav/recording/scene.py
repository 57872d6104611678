"""The 3D scene of the MCAP log as ``foxglove.SceneUpdate`` / ``FrameTransform`` messages (dicts).

Pure functions of the arena, the robot config and the readings. Frames: ``world`` is the arena
frame (x right, y up, metres); ``base_link`` is the robot's rotation centre, x forward, y left,
published on ``/tf`` every action. Heights (z) are only for the picture: the model is planar.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from cnnav.arena import Arena, Box, Circle, Polygon
from cnnav.config import RobotConfig
from cnnav.recording.schemas import PRIMITIVE_KINDS
from cnnav.robot.interface import Pose

WORLD = "world"
BASE = "base_link"

WALL_HEIGHT_M = 0.4
OBSTACLE_HEIGHT_M = 0.3
ROBOT_HEIGHT_M = 0.25
SONAR_Z_M = 0.2

# colours (r, g, b, a)
FLOOR = (0.93, 0.93, 0.9, 1.0)
WALL = (0.45, 0.45, 0.5, 1.0)
OBSTACLE = (0.6, 0.4, 0.25, 1.0)
TARGET_AREA = (0.2, 0.5, 0.9, 0.35)
START = (0.1, 0.6, 0.2, 1.0)
ROBOT = (0.85, 0.2, 0.15, 0.8)
LABEL = (0.1, 0.1, 0.1, 1.0)
PENDING = (0.2, 0.5, 0.9, 1.0)
ACTIVE = (1.0, 0.55, 0.0, 1.0)
FOUND = (0.6, 0.6, 0.6, 0.7)
SONAR_USED = {"left": (0.1, 0.7, 0.2, 1.0), "front": (0.9, 0.2, 0.6, 1.0),
              "right": (0.1, 0.5, 0.9, 1.0)}  # fmt: skip
SONAR_UNUSED = (0.6, 0.6, 0.6, 1.0)

IDENTITY = {"position": {"x": 0.0, "y": 0.0, "z": 0.0},
            "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}  # fmt: skip


# --------------------------------------------------------------------------- primitives
def stamp(t_ns: int) -> dict:
    """A Foxglove time from nanoseconds."""
    sec, nsec = divmod(t_ns, 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def yaw_quaternion(theta_deg: float) -> dict:
    """Rotation by ``theta_deg`` about +z (CCW seen from above) as a quaternion."""
    h = math.radians(theta_deg) / 2.0
    return {"x": 0.0, "y": 0.0, "z": math.sin(h), "w": math.cos(h)}


def color(c: Sequence[float]) -> dict:
    return {"r": c[0], "g": c[1], "b": c[2], "a": c[3]}


def pose(x: float, y: float, z: float = 0.0, yaw_deg: float = 0.0) -> dict:
    return {"position": {"x": x, "y": y, "z": z}, "orientation": yaw_quaternion(yaw_deg)}


def point(x: float, y: float, z: float = 0.0) -> dict:
    return {"x": x, "y": y, "z": z}


def cube(x, y, z, sx, sy, sz, c, yaw_deg=0.0) -> dict:
    return {"pose": pose(x, y, z, yaw_deg), "size": point(sx, sy, sz), "color": color(c)}


def cylinder(x, y, z, diameter, height, c) -> dict:
    return {"pose": pose(x, y, z), "size": point(diameter, diameter, height),
            "bottom_scale": 1.0, "top_scale": 1.0, "color": color(c)}  # fmt: skip


def sphere(x, y, z, diameter, c) -> dict:
    return {"pose": pose(x, y, z), "size": point(diameter, diameter, diameter), "color": color(c)}


def line(kind: int, points: list[dict], c, thickness: float, colors=()) -> dict:
    """``kind``: 0 strip, 1 loop, 2 list (pairs)."""
    return {"type": kind, "pose": IDENTITY, "thickness": thickness, "scale_invariant": False,
            "points": points, "color": color(c), "colors": list(colors), "indices": []}  # fmt: skip


def triangles(points: list[dict], c) -> dict:
    return {"pose": IDENTITY, "points": points, "color": color(c), "colors": [], "indices": []}


def text(x, y, z, s: str, c=LABEL, px: float = 16.0) -> dict:
    return {"pose": pose(x, y, z), "billboard": True, "font_size": px, "scale_invariant": True,
            "color": color(c), "text": s}  # fmt: skip


def arrow(x, y, z, yaw_deg, length, c) -> dict:
    return {"pose": pose(x, y, z, yaw_deg), "shaft_length": 0.7 * length,
            "shaft_diameter": 0.05 * length + 0.01, "head_length": 0.3 * length,
            "head_diameter": 0.12 * length + 0.03, "color": color(c)}  # fmt: skip


def entity(eid: str, frame: str, t_ns: int, frame_locked: bool = False, **prims) -> dict:
    """A ``foxglove.SceneEntity`` with every primitive array present (empty unless given)."""
    unknown = set(prims) - set(PRIMITIVE_KINDS)
    if unknown:
        raise ValueError(f"unknown primitive kinds {sorted(unknown)}")
    out = {"timestamp": stamp(t_ns), "frame_id": frame, "id": eid,
           "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": frame_locked, "metadata": []}  # fmt: skip
    for kind in PRIMITIVE_KINDS:
        out[kind] = list(prims.get(kind, ()))
    return out


def scene_update(entities: Iterable[dict], deletions: Iterable[dict] = ()) -> dict:
    return {"deletions": list(deletions), "entities": list(entities)}


def _fan(poly: Sequence[Sequence[float]], z: float) -> list[dict]:
    """Triangles of a convex polygon (fan from its first vertex) at height ``z``."""
    pts = []
    for i in range(1, len(poly) - 1):
        for p in (poly[0], poly[i], poly[i + 1]):
            pts.append(point(p[0], p[1], z))
    return pts


def _prism(poly: Sequence[Sequence[float]], height: float) -> list[dict]:
    """Triangles of the top and the side faces of a convex polygon extruded to ``height``."""
    pts = _fan(poly, height)
    n = len(poly)
    for i in range(n):
        (ax, ay), (bx, by) = poly[i], poly[(i + 1) % n]
        a0, b0 = point(ax, ay, 0), point(bx, by, 0)
        a1, b1 = point(ax, ay, height), point(bx, by, height)
        pts += [a0, b0, b1, a0, b1, a1]
    return pts


def _circle(x: float, y: float, r: float, z: float, n: int = 32) -> list[dict]:
    return [point(x + r * math.cos(2 * math.pi * i / n), y + r * math.sin(2 * math.pi * i / n), z)
            for i in range(n)]  # fmt: skip


# --------------------------------------------------------------------------- the static scene
def arena_scene(arena: Arena) -> dict:
    """``/arena``: floor, walls (capsules: boxes with round caps), obstacles, target areas with
    their numbers, start poses, the arena's labels; all in ``world``, at t = 0."""
    b = arena.bounds
    floor = entity("floor", WORLD, 0, cubes=[
        cube((b.xmin + b.xmax) / 2, (b.ymin + b.ymax) / 2, -0.005, b.width, b.height, 0.01, FLOOR)
    ])  # fmt: skip
    wall_cubes, wall_caps = [], []
    h = WALL_HEIGHT_M
    for (ax, ay), (bx, by), r in arena.wall_capsules():
        length = math.hypot(bx - ax, by - ay)
        yaw = math.degrees(math.atan2(by - ay, bx - ax))
        wall_cubes.append(cube((ax + bx) / 2, (ay + by) / 2, h / 2, length, 2 * r, h, WALL, yaw))
        wall_caps += [cylinder(x, y, h / 2, 2 * r, h, WALL) for x, y in ((ax, ay), (bx, by))]
    walls = entity("walls", WORLD, 0, cubes=wall_cubes, cylinders=wall_caps)
    ob_cubes, ob_cyl, ob_tri = [], [], []
    h = OBSTACLE_HEIGHT_M
    for ob in arena.obstacles:
        if isinstance(ob, Box):
            ob_cubes.append(cube(ob.x, ob.y, h / 2, ob.w, ob.h, h, OBSTACLE, ob.angle_deg))
        elif isinstance(ob, Circle):
            ob_cyl.append(cylinder(ob.x, ob.y, h / 2, 2 * ob.r, h, OBSTACLE))
        elif isinstance(ob, Polygon):
            ob_tri.append(triangles(_prism(ob.points, h), OBSTACLE))
    obstacles = entity("obstacles", WORLD, 0, cubes=ob_cubes, cylinders=ob_cyl, triangles=ob_tri)
    areas = entity(
        "target_areas", WORLD, 0,
        cylinders=[cylinder(t.x, t.y, 0.005, 2 * t.radius, 0.01, TARGET_AREA) for t in arena.targets],
        texts=[text(t.x, t.y, 0.05, str(t.id)) for t in arena.targets],
    )  # fmt: skip
    starts = entity(
        "starts", WORLD, 0,
        arrows=[arrow(s.x, s.y, 0.02, s.theta_deg, 0.4, START) for s in arena.starts.values()],
        texts=[text(s.x, s.y, 0.3, name, START) for name, s in arena.starts.items()],
    )  # fmt: skip
    ents = [floor, walls, obstacles, areas, starts]
    labels = getattr(arena, "labels", ())  # room names etc., for pictures only
    if labels:
        ents.append(entity("labels", WORLD, 0, texts=[text(lb.x, lb.y, 0.02, lb.text, WALL)
                                                       for lb in labels]))  # fmt: skip
    return scene_update(ents)


def robot_scene(robot: RobotConfig) -> dict:
    """``/robot``: the body polygon, its heading and the sonar transducers, in ``base_link``
    (frame-locked: it follows ``/tf``); published once, at t = 0."""
    body = [tuple(p) for p in robot.body]
    h = ROBOT_HEIGHT_M
    outline = line(1, [point(x, y, h + 0.002) for x, y in body], LABEL, 0.01)
    nose = max(x for x, _ in body)
    transducers = [
        sphere(s.x_mm / 1000, s.y_mm / 1000, SONAR_Z_M, 0.04, LABEL) for s in robot.sonar.ring
    ]
    return scene_update([
        entity("robot", BASE, 0, frame_locked=True,
               triangles=[triangles(_prism(body, h), ROBOT)], lines=[outline],
               arrows=[arrow(0, 0, h + 0.01, 0.0, max(nose, 0.2), LABEL)], spheres=transducers)
    ])  # fmt: skip


# --------------------------------------------------------------------------- per action
def frame_transform(t_ns: int, p: Pose) -> dict:
    """``/tf``: the pose of ``base_link`` in ``world``."""
    return {"timestamp": stamp(t_ns), "parent_frame_id": WORLD, "child_frame_id": BASE,
            "translation": {"x": p.x, "y": p.y, "z": 0.0},
            "rotation": yaw_quaternion(p.theta_deg)}  # fmt: skip


class SonarBeams:
    """``/sonar``: one line segment per sonar, from the transducer along its axis to its range,
    in ``base_link``; the L / F / R pairs coloured, the other sonars grey."""

    def __init__(self, robot: RobotConfig):
        ring = robot.sonar.ring
        self._geom = [
            (s.x_mm / 1000, s.y_mm / 1000, math.cos(math.radians(s.heading_deg)),
             math.sin(math.radians(s.heading_deg))) for s in ring
        ]  # fmt: skip
        cols = [SONAR_UNUSED] * len(ring)
        for name in ("left", "front", "right"):
            for i in getattr(robot.sonar, name):
                cols[i] = SONAR_USED[name]
        self._colors = [color(c) for c in cols for _ in (0, 1)]
        self._starts = [point(x, y, SONAR_Z_M) for x, y, _, _ in self._geom]

    def values(self, t_ns: int, ranges: Sequence[float]) -> list:
        """The numbers of the message, in :meth:`message_from`'s order: sec, nsec, then x, y
        of each beam's end."""
        if len(ranges) != len(self._geom):
            raise ValueError(f"{len(ranges)} sonar ranges for a ring of {len(self._geom)}")
        out = list(divmod(t_ns, 1_000_000_000))
        for (x, y, c, s), r in zip(self._geom, ranges, strict=True):
            out.append(x + c * r)
            out.append(y + s * r)
        return out

    def message_from(self, sec, nsec, *ends) -> dict:
        """The message from :meth:`values`."""
        pts = []
        z = SONAR_Z_M
        for i, start in enumerate(self._starts):
            pts.append(start)
            pts.append({"x": ends[2 * i], "y": ends[2 * i + 1], "z": z})
        beams = {"type": 2, "pose": IDENTITY, "thickness": 0.015, "scale_invariant": False,
                 "points": pts, "color": color(SONAR_UNUSED), "colors": self._colors,
                 "indices": []}  # fmt: skip
        ent = entity("sonar", BASE, 0, frame_locked=True, lines=[beams])
        ent["timestamp"] = {"sec": sec, "nsec": nsec}
        return scene_update([ent])

    @property
    def n_values(self) -> int:
        return 2 + 2 * len(self._geom)

    def update(self, t_ns: int, ranges: Sequence[float]) -> dict:
        return self.message_from(*self.values(t_ns, ranges))


def targets_scene(
    t_ns: int,
    positions: dict[int, tuple[float, float]],
    active: int | None,
    found: dict[int, int],
) -> dict:
    """``/targets``: every target at its current position, the active one orange and raised,
    those found at least once grey, the others blue; labels ``id`` and ``found N``."""
    ents = []
    for tid, (x, y) in positions.items():
        n = found.get(tid, 0)
        c = ACTIVE if tid == active else (FOUND if n else PENDING)
        size = 0.3 if tid == active else 0.18
        label = f"{tid}" + (" (active)" if tid == active else "") + (f" found {n}" if n else "")
        ents.append(entity(
            f"target/{tid}", WORLD, t_ns,
            spheres=[sphere(x, y, size / 2 + 0.02, size, c)],
            texts=[text(x, y, size + 0.2, label, c if tid == active else LABEL)],
        ))  # fmt: skip
    return scene_update(ents)
