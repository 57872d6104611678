"""Arena files: walls, obstacles, numbered targets, start poses, an optional moving target.

An arena is a YAML file validated by frozen pydantic models (unknown keys rejected), then
checked geometrically without physics (degenerate shapes, unknown ids, points outside the
bounds). This module is plain data: it never imports pymunk. Whether targets, starts and
waypoints are clear of the walls is judged by the simulator's own shapes, so that what is
accepted is what the robot meets: :func:`cnnav.robot.placement.load_placed_arena` loads an
arena for a run with both checks. Every problem is reported as ``FILE: element: message``,
e.g. ``arena.yaml: targets[2] (id 3): outside the bounds``.

The shipped arenas are package data (``cnnav/arenas/*.yaml``) found by name: ``three_rooms``,
``second_arena``, ``third_arena``, ``moving_target`` (see :func:`arena_file`); anything with a path separator or
a ``.yaml`` / ``.yml`` suffix is a file.

Format (lengths in metres, angles in degrees CCW)::

    name: three rooms                 # optional; default: the file name
    bounds: {xmin: 0, ymin: 0, xmax: 7.5, ymax: 4.5}
    wall_thickness: 0.1               # default thickness of the walls
    walls:                            # thick polylines (capsule segments)
      - points: [[0, 0], [7.5, 0], [7.5, 4.5], [0, 4.5]]
        closed: true                  # also join the last point to the first
        thickness: 0.1                # optional, overrides wall_thickness
    obstacles:                        # solid shapes; polygons must be convex
      - {type: box, x: 1.5, y: 3.6, w: 0.8, h: 0.5, angle_deg: 0}
      - {type: circle, x: 5.0, y: 1.0, r: 0.2}
      - {type: polygon, points: [[4, 3], [4.6, 3], [4.3, 3.5]]}
    targets:                          # found when the robot's centre is within radius
      - {id: 1, x: 1.0, y: 3.8, radius: 0.3}
    starts: {H: {x: 1.0, y: 1.0, theta_deg: 0}}
    start: H                          # default start pose (default: the first one)
    sequence: [1, 2, 3]               # default target sequence (default: ids in order)
    moving:                           # optional: the active target moves after every action
      step_min_m: 0.18
      step_max_m: 0.40
      path: [[5, 1], [6, 3]]          # waypoints, visited in order; none: random heading
    labels: [{text: room 1, x: 1.5, y: 4.0}]   # texts for pictures only
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, model_validator

from cnnav.config import Frozen, _read_yaml, is_bundled_name
from cnnav.errors import ConfigError, Invalid, located, validate_model
from cnnav.robot.interface import Pose

#: the longest side of an arena's bounds [m] (the shipped ones are 8 m at most)
MAX_ARENA_M = 200.0
#: how far from the origin any point of an arena may be [m]: 1e308 bounds were an
#: OverflowError in the middle of a run
MAX_COORD_M = 10_000.0
#: a coordinate of an arena file [m]
Coord = Annotated[float, Field(ge=-MAX_COORD_M, le=MAX_COORD_M)]
Point = tuple[Coord, Coord]

BUNDLED_DIR = "arenas"  # the bundled arenas: cnnav/arenas/NAME.yaml, package data


# --------------------------------------------------------------------------- models
class Bounds(Frozen):
    """The rectangle every target, start and waypoint must lie in [m]."""

    xmin: Coord = Field(description="left edge [m]")
    ymin: Coord = Field(description="bottom edge [m]")
    xmax: Coord = Field(description="right edge [m]")
    ymax: Coord = Field(description="top edge [m]")

    @model_validator(mode="after")
    def _order(self) -> Bounds:
        if self.xmax <= self.xmin or self.ymax <= self.ymin:
            raise ValueError("xmax > xmin and ymax > ymin are required")
        if max(self.width, self.height) > MAX_ARENA_M:
            raise ValueError(f"the arena is {self.width:g} x {self.height:g} m; at most "
                             f"{MAX_ARENA_M:g} m a side")
        return self

    def contains(self, x: float, y: float) -> bool:
        return self.xmin <= x <= self.xmax and self.ymin <= y <= self.ymax

    @property
    def width(self) -> float:
        return self.xmax - self.xmin

    @property
    def height(self) -> float:
        return self.ymax - self.ymin


class Wall(Frozen):
    """A thick polyline: each segment a capsule of diameter ``thickness`` [m]."""

    points: tuple[Point, ...] = Field(min_length=2, description="vertices [m]")
    closed: bool = Field(False, description="also join the last vertex to the first")
    thickness: float | None = Field(
        None, gt=0, le=2, description="full thickness [m]; default: the arena's wall_thickness"
    )

    def segments(self) -> list[tuple[Point, Point]]:
        pts = list(self.points)
        if self.closed:
            pts.append(pts[0])
        return list(zip(pts[:-1], pts[1:], strict=True))


class Polygon(Frozen):
    """A solid convex polygon [m]."""

    type: Literal["polygon"]
    points: tuple[Point, ...] = Field(min_length=3, description="vertices, either winding [m]")


class Box(Frozen):
    """A solid rectangle of size ``w`` x ``h`` centred on (x, y), turned by ``angle_deg``."""

    type: Literal["box"]
    x: Coord = Field(description="centre [m]")
    y: Coord = Field(description="centre [m]")
    w: float = Field(gt=0, le=MAX_ARENA_M, description="size along its own x axis [m]")
    h: float = Field(gt=0, le=MAX_ARENA_M, description="size along its own y axis [m]")
    angle_deg: float = Field(0.0, description="rotation, CCW [deg]")

    def corners(self) -> list[Point]:
        c, s = math.cos(math.radians(self.angle_deg)), math.sin(math.radians(self.angle_deg))
        half = [
            (-self.w / 2, -self.h / 2),
            (self.w / 2, -self.h / 2),
            (self.w / 2, self.h / 2),
            (-self.w / 2, self.h / 2),
        ]
        return [(self.x + c * u - s * v, self.y + s * u + c * v) for u, v in half]


class Circle(Frozen):
    """A solid disc (a pillar)."""

    type: Literal["circle"]
    x: Coord = Field(description="centre [m]")
    y: Coord = Field(description="centre [m]")
    r: float = Field(gt=0, le=MAX_ARENA_M, description="radius [m]")


Obstacle = Annotated[Polygon | Box | Circle, Field(discriminator="type")]


class Target(Frozen):
    """A numbered target (a sound source); found when the robot's centre is within ``radius``."""

    id: int = Field(ge=0, description="target number")
    x: Coord = Field(description="position [m]")
    y: Coord = Field(description="position [m]")
    radius: float = Field(0.3, gt=0, le=5, description="found within this distance [m]")


class Start(Frozen):
    """A named start pose of the robot's rotation centre."""

    x: Coord = Field(description="position [m]")
    y: Coord = Field(description="position [m]")
    theta_deg: float = Field(0.0, description="heading, CCW from +x [deg]")

    def pose(self) -> Pose:
        return Pose(self.x, self.y, self.theta_deg)


class MovingTarget(Frozen):
    """The active target moves after every action by a distance ~ U(step_min_m, step_max_m).

    With a ``path`` it walks the waypoints in order (cycling if ``loop``, else stopping at the
    last one); without, it keeps a heading that turns by up to ``turn_deg`` per action and is
    redrawn whenever the step would leave the free space (``clearance_m`` from any wall).
    """

    step_min_m: float = Field(0.18, ge=0, description="shortest step per action [m] (Fig. 10)")
    step_max_m: float = Field(0.40, ge=0, description="longest step per action [m] (Fig. 10)")
    path: tuple[Point, ...] | None = Field(None, min_length=1, description="waypoints [m]")
    loop: bool = Field(True, description="after the last waypoint, head back to the first")
    turn_deg: float = Field(30.0, ge=0, le=180, description="random mode: heading change [deg]")
    clearance_m: float = Field(
        0.4, ge=0, description="random mode: keep this far from walls and obstacles [m]"
    )

    @model_validator(mode="after")
    def _steps(self) -> MovingTarget:
        if self.step_max_m < self.step_min_m:
            raise ValueError("step_max_m must be >= step_min_m")
        return self


class Label(Frozen):
    """A text shown in pictures of the arena (e.g. a room name); no effect on the simulation."""

    text: str = Field(min_length=1, description="the text")
    x: Coord = Field(description="centre of the text [m]")
    y: Coord = Field(description="centre of the text [m]")


class Arena(Frozen):
    """A validated arena: geometry, targets, start poses (see the module docstring)."""

    name: str = Field("", description="display name; default: the file name")
    bounds: Bounds
    wall_thickness: float = Field(0.1, gt=0, le=2, description="default wall thickness [m]")
    walls: tuple[Wall, ...] = Field((), description="thick polylines")
    obstacles: tuple[Obstacle, ...] = Field((), description="solid shapes")
    targets: tuple[Target, ...] = Field(min_length=1, description="numbered targets")
    starts: dict[str, Start] = Field(min_length=1, description="named start poses")
    start: str | None = Field(None, description="name of the default start pose")
    sequence: tuple[int, ...] | None = Field(
        None, min_length=1, description="default target sequence; default: the ids in order"
    )
    moving: MovingTarget | None = Field(None, description="moving-target mode")
    labels: tuple[Label, ...] = Field((), description="texts for pictures (room names...)")

    @model_validator(mode="after")
    def _references(self) -> Arena:
        if self.start is not None and self.start not in self.starts:
            raise ValueError(f"start: no start pose named {self.start!r}")
        return self

    def target(self, target_id: int) -> Target:
        """The target numbered ``target_id``; ConfigError if there is none."""
        for t in self.targets:
            if t.id == target_id:
                return t
        ids = ", ".join(str(t.id) for t in self.targets)
        raise ConfigError(f"arena {self.name!r}: no target {target_id} (it has {ids})")

    def start_pose(self, name: str | None = None) -> Pose:
        """The named start pose (default: ``start``, else the first one)."""
        name = name or self.start or next(iter(self.starts))
        if name not in self.starts:
            names = ", ".join(self.starts)
            raise ConfigError(f"arena {self.name!r}: no start pose {name!r} (it has {names})")
        return self.starts[name].pose()

    def default_sequence(self) -> tuple[int, ...]:
        """``sequence`` if given, else every target id in file order."""
        return self.sequence or tuple(t.id for t in self.targets)

    def wall_capsules(self) -> list[tuple[Point, Point, float]]:
        """Every wall segment as (a, b, radius) [m], in file order."""
        out = []
        for w in self.walls:
            r = (w.thickness or self.wall_thickness) / 2
            out.extend((a, b, r) for a, b in w.segments())
        return out


# --------------------------------------------------------------------------- geometry checks
def polygon_area(points) -> float:
    """Signed area of a polygon (shoelace), positive when counter-clockwise [m^2]."""
    n = len(points)
    return 0.5 * sum(
        points[i][0] * points[(i + 1) % n][1] - points[(i + 1) % n][0] * points[i][1]
        for i in range(n)
    )


def is_convex(points, tol: float = 1e-12) -> bool:
    """True for a simple convex polygon: it turns the same way at every vertex (collinear
    vertices allowed) and goes round once (a pentagram turns one way but twice)."""
    n = len(points)
    signs = set()
    turning = 0.0
    for i in range(n):
        (ax, ay), (bx, by), (cx, cy) = points[i], points[(i + 1) % n], points[(i + 2) % n]
        cross = (bx - ax) * (cy - by) - (by - ay) * (cx - bx)
        dot = (bx - ax) * (cx - bx) + (by - ay) * (cy - by)
        turning += math.atan2(cross, dot)
        if abs(cross) > tol:
            signs.add(cross > 0)
    return len(signs) <= 1 and abs(abs(turning) - 2 * math.pi) < 1e-6


def _shape_problems(arena: Arena) -> list[tuple[str, str]]:
    """Degenerate walls and obstacles, as (element, message)."""
    out = []
    for i, w in enumerate(arena.walls):
        for j, (a, b) in enumerate(w.segments()):
            if math.dist(a, b) < 1e-6:
                out.append((f"walls[{i}]", f"segment {j} has zero length"))
    for i, ob in enumerate(arena.obstacles):
        if isinstance(ob, Polygon):
            area = polygon_area(ob.points)
            if abs(area) < 1e-6:
                out.append((f"obstacles[{i}] (polygon)", "degenerate: zero area"))
            elif not is_convex(ob.points):
                out.append((f"obstacles[{i}] (polygon)", "not convex; split it into convex parts"))
    return out


def _reference_problems(arena: Arena) -> list[tuple[str, str]]:
    out = []
    seen: dict[int, int] = {}
    for i, t in enumerate(arena.targets):
        if t.id in seen:
            out.append((f"targets[{i}] (id {t.id})", f"duplicate id (also targets[{seen[t.id]}])"))
        seen.setdefault(t.id, i)
    for i, tid in enumerate(arena.sequence or ()):
        if tid not in seen:
            out.append((f"sequence[{i}]", f"no target {tid}"))
    return out


def _bounds_problems(arena: Arena) -> list[tuple[str, str]]:
    """Targets, starts and moving-target waypoints outside the bounds."""
    b = arena.bounds
    points = [(f"targets[{i}] (id {t.id})", (t.x, t.y)) for i, t in enumerate(arena.targets)]
    points += [(f"starts.{name}", (s.x, s.y)) for name, s in arena.starts.items()]
    if arena.moving is not None:
        points += [(f"moving.path[{i}]", p) for i, p in enumerate(arena.moving.path or ())]
    return [(where, "outside the bounds") for where, xy in points if not b.contains(*xy)]


def arena_problems(arena: Arena) -> list[tuple[str, str]]:
    """Every problem of ``arena`` that needs no physics, as (element, message) pairs: degenerate
    shapes, duplicate or unknown target ids, points outside the bounds. Whether targets, starts
    and waypoints are clear of the walls is judged by the simulator's shapes
    (:func:`cnnav.robot.placement.placement_problems`)."""
    return _shape_problems(arena) + _reference_problems(arena) + _bounds_problems(arena)


# --------------------------------------------------------------------------- loading
def parse_arena(data: dict, source: str | Path) -> Arena:
    """Validate a raw mapping as an arena; ConfigError lines name ``source`` and the element."""
    try:
        arena = validate_model(Arena, data)
    except Invalid as exc:
        raise ConfigError(*exc.located(source)) from None
    if not arena.name:
        arena = arena.model_copy(update={"name": Path(source).stem})
    problems = arena_problems(arena)
    if problems:
        raise ConfigError(*(located(source, where, msg) for where, msg in problems))
    return arena


def bundled_arenas() -> tuple[str, ...]:
    """Names of the arenas shipped in the package (``cnnav/arenas/NAME.yaml``)."""
    folder = resources.files("cnnav") / BUNDLED_DIR
    return tuple(sorted(f.name[: -len(".yaml")] for f in folder.iterdir()
                        if f.name.endswith(".yaml")))


@contextmanager
def arena_file(value: str | Path) -> Iterator[Path]:
    """The file of an arena, as a context manager: a bundled arena's name gives its packaged
    file (through :mod:`importlib.resources`), a path is used as given (relative to the working
    directory). An unknown name is a ConfigError listing the bundled ones."""
    if not is_bundled_name(value):
        yield Path(value)
        return
    ref = resources.files("cnnav") / BUNDLED_DIR / f"{value}.yaml"
    if not ref.is_file():
        raise ConfigError(located(
            value, None, f"no bundled arena of that name (bundled: "
            f"{', '.join(bundled_arenas())}); a file path needs a '/' or a .yaml suffix"))
    with resources.as_file(ref) as path:
        yield path


def load_arena(path: str | Path) -> Arena:
    """Read and validate an arena: a bundled one by name (``three_rooms``) or a file (see
    :func:`arena_file`); no physics (see the module docstring). Raises ConfigError naming the
    file and the element."""
    with arena_file(path) as p:
        return parse_arena(_read_yaml(p), p)
