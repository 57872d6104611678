"""Targets: the sensor model (pure functions) and the active target of a sequence.

The target sensor (SPEC §2) models a sound source: it detects the active target within
``range_m`` and ``±cone_deg`` of the heading, through walls unless ``occluded``. Only one target
is active at a time; it is found when the robot's centre comes within its radius, is then
switched off, and the next target of the sequence appears (SPEC §8). In the moving-target mode
(arena ``moving``) the active target takes one step after every action (paper Fig. 10).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator

import numpy as np

from cnnav.arena import Arena, MovingTarget, Target
from cnnav.config import TargetSensorConfig
from cnnav.robot.interface import Pose

Point = tuple[float, float]


def target_percept(
    pose: Pose, target_xy: Point, sensor: TargetSensorConfig
) -> tuple[float, float, bool]:
    """(bearing [deg, CCW positive, in (-180, 180]], distance [m], in range and cone)."""
    bearing = pose.bearing_to(*target_xy)
    distance = pose.distance_to(*target_xy)
    return bearing, distance, distance <= sensor.range_m and abs(bearing) <= sensor.cone_deg


def step_along_path(
    xy: Point, path: tuple[Point, ...], index: int, step_m: float, loop: bool
) -> tuple[Point, int]:
    """Walk ``step_m`` [m] from ``xy`` towards ``path[index]``, then on to the next waypoints.

    Returns the new position and the index of the waypoint now headed for (after the last
    waypoint: back to 0 if ``loop``, else it stays at the last one).
    """
    x, y = xy
    left = step_m
    idle = 0  # consecutive zero-length hops (coincident waypoints)
    while idle <= len(path):
        wx, wy = path[index]
        d = math.hypot(wx - x, wy - y)
        if d >= left:
            f = left / d if d > 0 else 0.0
            return (x + (wx - x) * f, y + (wy - y) * f), index
        idle = idle + 1 if d == 0 else 0
        x, y, left = wx, wy, left - d
        if index + 1 < len(path):
            index += 1
        elif loop:
            index = 0
        else:
            break
    return (x, y), index


def random_step(
    xy: Point,
    heading_rad: float,
    step_m: float,
    turn_rad: float,
    rng: np.random.Generator,
    is_free: Callable[[Point, Point], bool],
    tries: int = 16,
) -> tuple[Point, float]:
    """One random-heading step of ``step_m`` [m]: turn by U(-turn, turn) [rad]; if the step
    would leave the free space (``is_free(from, to)`` false), redraw the heading uniformly, up to
    ``tries`` times, else stay. Returns the new position and heading [rad]."""
    h = heading_rad + rng.uniform(-turn_rad, turn_rad)
    for _ in range(tries):
        to = (xy[0] + step_m * math.cos(h), xy[1] + step_m * math.sin(h))
        if is_free(xy, to):
            return to, h
        h = rng.uniform(-math.pi, math.pi)
    return xy, h


class TargetQueue:
    """The active target of a lazily consumed sequence of target numbers (of the arena's
    targets) or :class:`~cnnav.arena.Target` objects (targets of their own, e.g. placed at
    random for learning: :func:`cnnav.robot.placement.random_free_targets`).

    ``check(x, y)`` is called at every physics sub-step with the robot's centre [m]; a found
    target is recorded in ``found`` and the next one of the sequence becomes active (it may be
    found in the same call). ``move(rng, is_free)`` takes the moving-target step of one action.
    """

    def __init__(self, arena: Arena, sequence: Iterable[int | Target]):
        self._arena = arena
        self._moving: MovingTarget | None = arena.moving
        self._it: Iterator[int] = iter(sequence)
        self.found: list[int] = []
        self.active: int | None = None
        self.xy: Point | None = None
        self.radius2 = 0.0
        self._waypoint = 0
        self._heading: float | None = None
        self._next()

    def _next(self) -> None:
        item = next(self._it, None)
        if item is None:
            self.active, self.xy = None, None
            return
        t = item if isinstance(item, Target) else self._arena.target(item)
        self.active = t.id
        self.xy = (t.x, t.y)
        self.radius2 = t.radius * t.radius
        self._waypoint = 0
        self._heading = None

    @property
    def done(self) -> bool:
        return self.active is None

    def check(self, x: float, y: float) -> None:
        """Record the active target as found if (x, y) [m] is within its radius, and the next
        ones too while (x, y) is within theirs; a target just found and shown again at once (a
        sequence over one target) waits for the next call, so an endless sequence cannot loop
        here forever."""
        while self.xy is not None:
            dx, dy = x - self.xy[0], y - self.xy[1]
            if dx * dx + dy * dy > self.radius2:
                return
            found = self.active
            self.found.append(found)
            self._next()
            if self.active == found:
                return

    def move(self, rng: np.random.Generator, is_free: Callable[[Point, Point], bool]) -> None:
        """Moving-target mode: the active target takes one step of U(step_min_m, step_max_m)."""
        m = self._moving
        if m is None or self.xy is None:
            return
        step = rng.uniform(m.step_min_m, m.step_max_m)
        if m.path:
            self.xy, self._waypoint = step_along_path(self.xy, m.path, self._waypoint, step, m.loop)
        else:
            if self._heading is None:  # a fresh target sets off in a random direction
                self._heading = rng.uniform(-math.pi, math.pi)
            self.xy, self._heading = random_step(
                self.xy, self._heading, step, math.radians(m.turn_deg), rng, is_free
            )


def random_target_order(ids: tuple[int, ...], rng: np.random.Generator,
                        prev: int | None = None) -> Iterator[int]:
    """Endless target sequence in a seeded random order, never the same target twice in a row
    (nor ``prev`` first: the target before, for a run that goes on)."""
    while True:
        choices = [i for i in ids if i != prev] or list(ids)
        prev = choices[int(rng.integers(len(choices)))]
        yield prev
