"""The pymunk world: static walls and obstacles from an arena, the robot body and its drive.

Everything is built by functions (never at module level). Units are SI: metres, kilograms,
seconds, radians inside pymunk.

Shapes are tagged with a :class:`pymunk.ShapeFilter` category (``WALLS`` or ``ROBOT``) so the
range sensors query the walls only, and with a collision type so ``Space.on_collision`` reports
robot-wall contacts.

The drive follows pymunk's ``examples/tank.py``: a kinematic *control body* carries the
commanded velocities (:meth:`World.drive`, one physics step at a time), coupled to the dynamic robot body by a PivotJoint (linear) and a GearJoint
(angular), both with ``max_bias = 0`` (no position correction: velocity coupling only) and a
bounded ``max_force``, so a wall, whose contact force is unbounded, always wins.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from operator import attrgetter
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pymunk

try:  # pymunk's own cffi binding of Chipmunk: the fast path of the per-step calls
    from pymunk._chipmunk import lib as _cp
except ImportError:  # pragma: no cover - another pymunk layout: the public API only
    _cp = None

from cnnav.config import BumperGeometry, SimConfig
from cnnav.robot import drive_loops
from cnnav.robot.bumpers import bumper_bits
from cnnav.robot.interface import Pose, wrap_deg

if TYPE_CHECKING:
    from cnnav.arena import Arena

WALLS = 0b01  # ShapeFilter category of walls and obstacles
ROBOT = 0b10  # ShapeFilter category of the robot body
WALL_TYPE = 1  # collision type of walls and obstacles
ROBOT_TYPE = 2  # collision type of the robot body


def wall_filter() -> pymunk.ShapeFilter:
    """Filter of queries that see walls and obstacles only."""
    return pymunk.ShapeFilter(mask=WALLS)


def add_static(space: pymunk.Space, arena: Arena, friction: float = 0.5) -> dict[int, str]:
    """Add the arena's walls and obstacles as static shapes; returns ``id(shape) -> element``
    (e.g. ``walls[0]``, ``obstacles[2] (box)``), to name what a query hit."""
    body = space.static_body
    shapes: list[tuple[pymunk.Shape, str]] = []
    for i, w in enumerate(arena.walls):
        r = (w.thickness or arena.wall_thickness) / 2
        shapes.extend((pymunk.Segment(body, a, b, r), f"walls[{i}]") for a, b in w.segments())
    for i, ob in enumerate(arena.obstacles):
        label = f"obstacles[{i}] ({ob.type})"
        if ob.type == "circle":
            shape = pymunk.Circle(body, ob.r, (ob.x, ob.y))
        elif ob.type == "box":
            shape = pymunk.Poly(body, ob.corners())
        else:
            shape = pymunk.Poly(body, list(ob.points))
        shapes.append((shape, label))
    flt = pymunk.ShapeFilter(categories=WALLS)
    for shape, _ in shapes:
        shape.filter = flt
        shape.collision_type = WALL_TYPE
        shape.friction = friction
        shape.elasticity = 0.0
    space.add(*(s for s, _ in shapes))
    return {id(s): label for s, label in shapes}


def static_space(arena: Arena) -> tuple[pymunk.Space, dict[int, str]]:
    """A space holding only the arena's static shapes (for geometric queries)."""
    space = pymunk.Space()
    return space, add_static(space, arena)


def inside(space: pymunk.Space, labels: dict[int, str], xy: Sequence[float]) -> str | None:
    """Name of the wall or obstacle that contains the point ``xy`` [m], None if it is free."""
    for info in space.point_query(tuple(xy), 0.0, wall_filter()):
        if info.distance < 0:
            return labels.get(id(info.shape), "a wall")
    return None


def clearance(space: pymunk.Space, xy: Sequence[float], max_m: float) -> float:
    """Distance [m] from ``xy`` to the nearest wall or obstacle, capped at ``max_m``
    (negative inside one)."""
    info = space.point_query_nearest(tuple(xy), max_m, wall_filter())
    return max_m if info is None else info.distance


def body_overlaps(
    space: pymunk.Space,
    labels: dict[int, str],
    body: Sequence[Sequence[float]],
    pose: Pose,
    tolerance_m: float = 0.0,
) -> list[str]:
    """Names of the walls and obstacles that the body polygon ``body`` [m] at ``pose`` touches
    (``tolerance_m`` 0) or overlaps by at least ``tolerance_m`` [m]."""
    holder = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    holder.position = (pose.x, pose.y)
    holder.angle = math.radians(pose.theta_deg)
    probe = pymunk.Poly(holder, [tuple(p) for p in body])
    probe.filter = pymunk.ShapeFilter(categories=ROBOT, mask=WALLS)
    probe.cache_bb()  # a shape outside any space must place itself before a query
    names = []
    for info in space.shape_query(probe):
        depth = max((abs(p.distance) for p in info.contact_point_set.points), default=0.0)
        name = labels.get(id(info.shape), "a wall")
        if depth >= tolerance_m and name not in names:
            names.append(name)
    return names


def penetration(space: pymunk.Space, shape: pymunk.Shape) -> float:
    """Deepest overlap [m] between ``shape`` and any wall or obstacle (0 if none touches)."""
    deepest = 0.0
    for info in space.shape_query(shape):
        for p in info.contact_point_set.points:
            deepest = max(deepest, abs(p.distance))
    return deepest


# --------------------------------------------------------------------------- the robot
class BodyReaders(NamedTuple):
    """Fast reads of the robot body's state in the simulator's inner loops: ``position(handle)``
    and ``velocity(handle)`` give an object with ``.x, .y`` [m, m/s], ``angle(handle)`` [rad],
    ``angular_velocity(handle)`` [rad/s]; the values of the pymunk properties of those names."""

    handle: object
    position: Callable
    velocity: Callable
    angle: Callable
    angular_velocity: Callable


class LoopHandles(NamedTuple):
    """What the compiled motion loops need (:mod:`cnnav.robot.drive_loops`): the C functions'
    addresses, the space's, the body's and the control body's, the body's struct as float64s
    and the indices in it, and the contact flags [in_contact, touched, began]."""

    fn: np.ndarray
    space: int
    body: int
    control: int
    mem: np.ndarray
    lay: np.ndarray
    flags: np.ndarray


#: the Space attributes that pymunk 7's Space.step reads around Chipmunk's step
_SPACE_STEP_STATE = ("_bodies_to_check", "_add_later", "_remove_later", "_post_step_callbacks",
                     "_removed_shapes", "_locked", "_remove")


@dataclass(eq=False)
class World:
    """A pymunk space with the arena, the robot body and its control body.

    ``touched`` is set by the collision handler whenever the robot's body is in contact with
    a wall or an obstacle during a step; the simulator clears it at the start of each action.
    ``in_contact``: the body was in contact in the last step; ``began`` is set by a step in
    contact after one out of contact (a rising edge, a *contact event*: a robot pressed
    against a wall over many steps gives one; separating and touching again, another); the
    simulator clears it at the start of each action too. Both only observe: the physics is
    the same with or without them. ``bumps``: the bumper bits (:mod:`cnnav.robot.bumpers`)
    of the contacts that began since the simulator last set it (it sets it, at the start of
    each action, to :meth:`contact_bumpers`, the bits of the contacts in progress).
    """

    space: pymunk.Space
    body: pymunk.Body
    shape: pymunk.Poly
    control: pymunk.Body
    labels: dict[int, str]
    touched: bool = False
    in_contact: bool = False
    began: bool = False
    #: use the Chipmunk fast path of drive() and readers (False: pymunk's public API only;
    #: the same numbers, for the tests that check so)
    fast: bool = True
    #: robot-wall pairs in contact after the last step (fast path: counted by the begin and
    #: separate callbacks, called only when a contact starts or ends, instead of a pre_solve
    #: call at every step in contact)
    contacts: int = 0
    #: (front_x_m, rear_x_m, half_width_m, segments, press_cos) of the bumpers
    #: (:class:`~cnnav.config.BumperGeometry`)
    bumper_zone: tuple[float, float, float, int, float] = (0.18, -0.18, 0.2525, 5, 0.5)
    bumps: int = 0

    def __post_init__(self) -> None:
        #: ``contacts`` for the compiled loops (kept equal to it by the contact callbacks)
        self.contact_count = np.zeros(1, dtype=np.int64)
        #: the compiled motion loops' handles (:mod:`cnnav.robot.drive_loops`), or None
        # Chipmunk handles behind the pymunk objects, for the per-step fast path: the same C
        # calls pymunk's properties and Space.step make, without building a Vec2d or going
        # through Space.step's Python bookkeeping each time (see _step)
        self.loops: LoopHandles | None = None
        self._cp_ok = self.fast and _cp is not None and all(
            hasattr(o, a) for o, a in (
                (self.space, "_space"), (self.body, "_body"), (self.control, "_body"),
                *((self.space, a) for a in _SPACE_STEP_STATE)))
        if self._cp_ok:
            self.cp_space = self.space._space
            self.cp_body = self.body._body
            self.cp_control = self.control._body
            self.drive = self._drive_cp
            self.readers = BodyReaders(self.cp_body, _cp.cpBodyGetPosition,
                                       _cp.cpBodyGetVelocity, _cp.cpBodyGetAngle,
                                       _cp.cpBodyGetAngularVelocity)
            lay = drive_loops.body_layout()
            if lay is not None:
                self.loops = LoopHandles(
                    drive_loops.addresses(), drive_loops.address(self.cp_space),
                    drive_loops.address(self.cp_body), drive_loops.address(self.cp_control),
                    drive_loops.body_memory(self.cp_body), lay, np.zeros(3, dtype=np.int64))
        else:
            self.readers = BodyReaders(self.body, attrgetter("position"),
                                       attrgetter("velocity"), attrgetter("angle"),
                                       attrgetter("angular_velocity"))

    def place(self, pose: Pose) -> None:
        """Put the robot at rest at ``pose``."""
        for b in (self.body, self.control):
            b.position = (pose.x, pose.y)
            b.angle = math.radians(pose.theta_deg)
            b.velocity = (0.0, 0.0)
            b.angular_velocity = 0.0
        self.space.reindex_shapes_for_body(self.body)

    def sync_control(self) -> None:
        """Put the control body on the robot body (position and angle), as an action starts."""
        if self._cp_ok:  # the calls of pymunk's position and angle properties
            _cp.cpBodySetPosition(self.cp_control, _cp.cpBodyGetPosition(self.cp_body))
            _cp.cpBodySetAngle(self.cp_control, _cp.cpBodyGetAngle(self.cp_body))
        else:
            self.control.position = self.body.position
            self.control.angle = self.body.angle

    def contact_bumpers(self) -> int:
        """The bumper bits pressed by the robot's contacts in progress (0 if none)."""
        bits = [0]

        def each(arbiter: pymunk.Arbiter) -> None:
            bits[0] |= _arbiter_bumpers(arbiter, self)

        self.body.each_arbiter(each)
        return bits[0]

    def pose(self) -> Pose:
        """The robot's true pose."""
        x, y = self.body.position
        return Pose(x, y, wrap_deg(math.degrees(self.body.angle)))

    def drive(self, v_m_s: float, omega_rad_s: float, dt_s: float) -> bool:
        """One physics step of ``dt_s`` [s] with the control body commanded to ``v_m_s`` [m/s]
        along the body's current heading and ``omega_rad_s`` [rad/s] (CCW); the one drive of
        the simulator and the emulator. Returns True if the body touched a wall or an obstacle
        during the step; ``touched`` collects that too (until the caller clears it), and
        ``began`` a contact after a step without (see the class docstring).

        With ``fast`` this method is replaced, on the instance, by :meth:`_drive_cp`."""
        hx, hy = self.body.rotation_vector
        self.control.velocity = (hx * v_m_s, hy * v_m_s) if v_m_s else (0.0, 0.0)
        self.control.angular_velocity = omega_rad_s
        before, self.touched = self.touched, False
        self.space.step(dt_s)
        contact = self.touched
        self.touched = before or contact
        if contact and not self.in_contact:
            self.began = True
        self.in_contact = contact
        return contact

    def _drive_cp(self, v_m_s: float, omega_rad_s: float, dt_s: float) -> bool:
        """:meth:`drive` straight to Chipmunk: the same calls pymunk's properties make, and
        Chipmunk's step under pymunk's lock as Space.step does when nothing waits for its
        bookkeeping (bodies to check, additions or removals deferred by a callback, post-step
        callbacks; else Space.step itself). The contact of the step is ``contacts > 0``."""
        control = self.cp_control
        if v_m_s:
            h = _cp.cpBodyGetRotation(self.cp_body)
            _cp.cpBodySetVelocity(control, (h.x * v_m_s, h.y * v_m_s))
        else:
            _cp.cpBodySetVelocity(control, (0.0, 0.0))
        _cp.cpBodySetAngularVelocity(control, omega_rad_s)
        space = self.space
        if _space_waits(space):
            space.step(dt_s)
        else:
            space._locked = True
            try:
                _cp.cpSpaceStep(self.cp_space, dt_s)
            finally:
                space._locked = False
            self._after_steps()
        if self.contacts > 0:  # pre_solve would have run in this step iff a pair touches
            if not self.in_contact:
                self.began = self.in_contact = True
            self.touched = True
            return True
        self.in_contact = False
        return False

    def loops_ready(self) -> bool:
        """Whether :meth:`run_loop` may run now: compiled loops, and nothing waiting for
        Space.step's bookkeeping (as :meth:`_drive_cp` asks before each step)."""
        return self.loops is not None and not _space_waits(self.space)

    def run_loop(self, loop: Callable, state: np.ndarray, *args) -> int:
        """Run a compiled motion loop (:func:`cnnav.robot.drive_loops.turn_loop` or
        ``move_loop``) from ``state`` with ``args``, its steps as :meth:`_drive_cp` takes
        them (the contact flags in and out, Chipmunk's steps under pymunk's lock; Space.step's
        tail after them if a callback deferred work); returns its status bits. The contact
        callbacks of this world defer none."""
        lp, space = self.loops, self.space
        f = lp.flags
        f[0], f[1], f[2] = self.in_contact, self.touched, self.began
        space._locked = True
        try:
            status = loop(lp.fn, lp.space, lp.body, lp.control, lp.mem, lp.lay,
                          self.contact_count, f, state, *args)
        finally:
            space._locked = False
        self.in_contact, self.touched, self.began = bool(f[0]), bool(f[1]), bool(f[2])
        self._after_steps()
        return status

    def _after_steps(self) -> None:
        """What Space.step does after Chipmunk's step: forget the removed shapes, and do the
        work a callback deferred during it (additions, removals, post-step callbacks)."""
        space = self.space
        if space._removed_shapes:
            space._removed_shapes.clear()
        if not (space._add_later or space._remove_later or space._post_step_callbacks):
            return
        space.add(*space._add_later)
        space._add_later.clear()
        removed = set()
        while space._remove_later:
            to_remove, _ = space._remove_later.popitem()
            if to_remove not in removed:
                removed.add(to_remove)
                space._remove(to_remove)
        for key in space._post_step_callbacks:
            space._post_step_callbacks[key](space)
        space._post_step_callbacks.clear()


def _space_waits(space: pymunk.Space) -> bool:
    """Whether pymunk's Space.step has bookkeeping before Chipmunk's step: bodies to check,
    additions or removals a callback deferred, post-step callbacks."""
    return bool(space._bodies_to_check or space._add_later or space._remove_later
                or space._post_step_callbacks)


def _arbiter_bumpers(arbiter: pymunk.Arbiter, world: World) -> int:
    """The bumper bits that the contact points of ``arbiter`` press (each point taken midway
    between the two surfaces, in the robot's body frame)."""
    body = world.body
    to_local = body.world_to_local
    cps = arbiter.contact_point_set
    pts = []
    for p in cps.points:
        a, b = p.point_a, p.point_b
        q = to_local(((a.x + b.x) * 0.5, (a.y + b.y) * 0.5))
        pts.append((q.x, q.y))
    front_x, rear_x, half_width, segments, press_cos = world.bumper_zone
    n, (hx, hy) = cps.normal, body.rotation_vector
    return bumper_bits(pts, n.x * hx + n.y * hy, front_x, rear_x, half_width, press_cos,
                       segments)


def _on_touch(arbiter: pymunk.Arbiter, space: pymunk.Space, world: World) -> None:
    world.touched = True


def _on_begin_bumpers(arbiter: pymunk.Arbiter, space: pymunk.Space, world: World) -> None:
    world.bumps |= _arbiter_bumpers(arbiter, world)


def _on_begin(arbiter: pymunk.Arbiter, space: pymunk.Space, world: World) -> None:
    world.contacts += 1
    world.contact_count[0] = world.contacts
    world.touched = True
    world.bumps |= _arbiter_bumpers(arbiter, world)


def _on_separate(arbiter: pymunk.Arbiter, space: pymunk.Space, world: World) -> None:
    world.contacts -= 1
    world.contact_count[0] = world.contacts


def build_world(arena: Arena, body_polygon: Sequence[Sequence[float]], sim: SimConfig,
                fast: bool = True, bumpers: BumperGeometry | None = None) -> World:
    """A fresh space with the arena's static shapes and the robot at the origin, at rest.

    The robot is a dynamic body of mass ``sim.mass_kg`` with the polygon ``body_polygon``
    [m, about the rotation centre]; the control body drives it through a PivotJoint and a
    GearJoint limited to ``sim.drive_force_n`` [N] and ``sim.drive_torque_nm`` [N m].
    ``fast``: see :attr:`World.fast`; ``bumpers``: where the bumpers are (default: the
    P3-AT's).
    """
    bumpers = bumpers or BumperGeometry()
    space = pymunk.Space()
    space.iterations = sim.iterations
    space.collision_slop = sim.collision_slop_m
    space.collision_bias = sim.collision_bias
    labels = add_static(space, arena, sim.friction)

    body = pymunk.Body()
    shape = pymunk.Poly(body, [tuple(p) for p in body_polygon])
    shape.mass = sim.mass_kg
    shape.friction = sim.friction
    shape.elasticity = 0.0
    shape.filter = pymunk.ShapeFilter(categories=ROBOT, mask=WALLS)
    shape.collision_type = ROBOT_TYPE
    control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    pivot = pymunk.PivotJoint(control, body, (0.0, 0.0), (0.0, 0.0))
    pivot.max_bias = 0.0
    pivot.max_force = sim.drive_force_n
    gear = pymunk.GearJoint(control, body, 0.0, 1.0)
    gear.max_bias = 0.0
    gear.max_force = sim.drive_torque_nm
    space.add(body, shape, control, pivot, gear)

    world = World(space=space, body=body, shape=shape, control=control, labels=labels,
                  fast=fast, bumper_zone=(bumpers.front_x_m, bumpers.rear_x_m,
                                          bumpers.half_width_m, bumpers.segments,
                                          bumpers.press_cos))
    if world._cp_ok:  # a pair touches from its begin to its separate: pre_solve not needed
        space.on_collision(ROBOT_TYPE, WALL_TYPE, begin=_on_begin, separate=_on_separate,
                           data=world)
    else:
        space.on_collision(ROBOT_TYPE, WALL_TYPE, begin=_on_begin_bumpers,
                           pre_solve=_on_touch, data=world)
    return world
