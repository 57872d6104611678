"""The simulated Pioneer P3-AT: a pymunk world behind the :class:`~cnnav.robot.Robot` interface."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from cnnav.arena import Arena
from cnnav.config import ExperimentConfig
from cnnav.robot import drive_loops, sonar, world
from cnnav.robot.interface import (
    Action,
    Pose,
    Reading,
    Robot,
    RobotClosedError,
    check_action,
    wrap_deg,
)
from cnnav.robot.placement import load_placed_arena
from cnnav.robot.reading import ActionOutcome, assemble_reading
from cnnav.robot.targets import Point, TargetQueue


def rate_command(remaining: float, rate: float, max_rate: float, dt: float) -> float:
    """Rate to command now so that the motion ends on its goal [unit/s].

    pymunk integrates positions at the start of a step with the velocity the previous step
    solved, so a command takes effect one step late: after the coming step ``remaining -
    rate*dt`` is left, and covering it in one step needs ``(remaining - rate*dt)/dt``, clipped
    to ``±max_rate``. ``remaining`` [unit], ``rate`` [unit/s], ``dt`` [s].
    """
    return min(max((remaining - rate * dt) / dt, -max_rate), max_rate)


class SimRobot(Robot):
    """A Pioneer P3-AT in a pymunk arena, driven one action at a time.

    Description:
        The body is the P3-AT octagon (config ``robot.body``), a dynamic pymunk body of mass
        ``sim.mass_kg`` driven through a kinematic control body and joints
        (:mod:`cnnav.robot.world`), stepped with a fixed ``sim.substep_s``. Walls and obstacles
        are static shapes from the arena file; a wall stops the robot, which never passes
        through or ends inside one.

    Action ``act(rotation_deg, forward_m)``:
        1. rotate on the spot at up to ``sim.turn_deg_s`` until the heading is within
           ``sim.heading_tol_deg`` of the goal, the rotation stalls (a wall), or
           ``sim.max_substeps``;
        2. drive along the heading at up to ``sim.speed_m_s`` until the path length reaches
           ``forward_m`` (within ``sim.distance_tol_m``), progress stalls (less than
           ``sim.stall_m`` per step for ``sim.stall_substeps`` steps: blocked), or
           ``sim.max_substeps``;
        3. the moving target (if the arena has one) takes its step.
        The robot's centre is checked against the active target after every physics step;
        contacts with walls during the action set ``collided`` (``Space.on_collision``); a
        physics step in contact after one out of contact (the previous action's last step
        counts) sets ``new_contact`` (:attr:`~cnnav.robot.world.World.began`).

    Observation ``sense() -> Reading``:
        ``sonar``: the ring's ranges (:mod:`cnnav.robot.sonar`), [min_m, max_m] m, noise from
        the generator passed to :meth:`reset`; ``d_left, d_front, d_right``: pair minima;
        target phase [deg, + = left] and distance [m] within ``robot.target.range_m`` and
        ``±cone_deg``; the true pose, target bearing and position; the last action's outcome.

    Episode:
        ``reset`` builds a fresh space (so equal seeds and actions give bitwise-equal
        readings), places the robot at rest and activates the first target of the sequence;
        ``done`` once the sequence is exhausted. A finite sequence ends; an infinite generator
        never does.

    Parameters:
        config: the experiment config (``robot``, ``sim``); arena: the validated arena;
        fast: the fast path of the physics steps (Chipmunk called directly,
        :meth:`~cnnav.robot.world.World.drive`, and the motion loops compiled where the
        platform allows, :mod:`cnnav.robot.drive_loops`); False runs the plain pymunk version,
        which gives the same readings bit for bit (the tests compare all three). The sonar ring is
        always :class:`~cnnav.robot.sonar.RingCaster` (compiled ray casts against the arena's
        shapes, or pymunk's public API by itself; tests/robot/test_sim_fastpath.py checks it
        against the plain functions, bit for bit).
    """

    reset_tolerance_m = 0.02
    """reset() refuses a pose where the body overlaps a wall by this much [m]; less is allowed,
    so that a run can resume from a pose it reached touching a wall."""

    def __init__(self, config: ExperimentConfig, arena: Arena, fast: bool = True):
        self.config = config
        self.arena = arena
        self.fast = fast
        self._origins, self._angles = sonar.beam_layout(config.robot.sonar)
        self._filter = world.wall_filter()
        s = config.robot.sonar
        self._ring = sonar.RingCaster(self._origins, self._angles, s.rays, s.min_m, s.max_m,
                                      self._filter)
        self._world: world.World | None = None
        self._targets: TargetQueue | None = None
        self._rng: np.random.Generator | None = None
        self._closed = False
        self._time = 0.0
        self._last = ActionOutcome()

    @classmethod
    def from_config(cls, config: ExperimentConfig) -> SimRobot:
        """A simulator in the config's arena (``config.arena``: a bundled name or a file)."""
        return cls(config, load_placed_arena(config.arena, config.robot.body))

    # ------------------------------------------------------------------ interface
    def reset(
        self,
        *,
        rng: np.random.Generator,
        pose: Pose | None = None,
        targets: Iterable[int] | None = None,
    ) -> Reading:
        if self._closed:
            raise RobotClosedError("the robot is closed")
        pose = pose if pose is not None else self.arena.start_pose()
        w = world.build_world(self.arena, self.config.robot.body, self.config.sim, self.fast,
                              self.config.robot.bumpers)
        body = self.config.robot.body
        if hits := world.body_overlaps(w.space, w.labels, body, pose, self.reset_tolerance_m):
            raise ValueError(f"reset(pose={pose}): the robot's body overlaps {', '.join(hits)}")
        w.place(pose)
        self._world = w
        self._rng = rng
        seq = self.arena.default_sequence() if targets is None else targets
        self._targets = TargetQueue(self.arena, seq)
        self._time = 0.0
        self._last = ActionOutcome()
        return self.sense()

    def sense(self) -> Reading:
        w = self._require_world()
        cfg = self.config.robot
        rd = w.readers
        p = rd.position(rd.handle)
        x, y = p.x, p.y
        angle = rd.angle(rd.handle)
        pose = Pose(x, y, wrap_deg(math.degrees(angle)))
        ranges = self._ring.read(w.space, x, y, angle, cfg.sonar, self._rng)  # falls back by itself
        return assemble_reading(
            ranges=ranges, robot=cfg, pose=pose, sensor_pose=pose,
            targets=self._targets, last=self._last, time_s=self._time,
            line_clear=lambda a, b: w.space.segment_query_first(a, b, 0.0, self._filter) is None,
        )

    def act(self, action: Action) -> None:
        rotation_deg, forward_m, reverse_m = action.rotation_deg, action.forward_m, action.reverse_m
        w = self._require_world()
        check_action(action)
        tq = self._targets
        n_found = len(tq.found)
        w.touched = w.began = False
        w.bumps = w.contact_bumpers() if w.in_contact else 0
        w.sync_control()
        rd = w.readers
        back = self._drive(reverse_m, -1.0) if reverse_m > 0 else 0.0
        a0 = rd.angle(rd.handle)
        self._rotate(a0 + math.radians(rotation_deg))
        turned = math.degrees(rd.angle(rd.handle) - a0)
        moved = self._drive(forward_m) - back  # a back-off counts negative
        self._settle()
        tq.move(self._rng, self._is_free)
        p = rd.position(rd.handle)
        tq.check(p.x, p.y)
        self._last = ActionOutcome(w.touched, w.began, tuple(tq.found[n_found:]), turned, moved,
                                   w.bumps)

    def close(self) -> None:
        self._world = None
        self._closed = True

    @property
    def closed(self) -> bool:
        return self._closed

    # ------------------------------------------------------------------ extras
    @property
    def world(self) -> world.World:
        """The pymunk world (for tests and pictures)."""
        return self._require_world()

    def sonar_rays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every sonar ray at the current pose: starts (M, 2) [m], ends at the first hit or at
        max range (M, 2) [m], and hit fractions (M,) (1 = no hit); ``rays`` rays per sonar."""
        w = self._require_world()
        x, y = w.body.position
        starts, ends, fractions = self._cast(x, y, w.body.angle)
        hits = starts + (ends - starts) * fractions[:, None]
        return starts, hits, fractions

    # ------------------------------------------------------------------ internals
    def _require_world(self) -> world.World:
        if self._closed:
            raise RobotClosedError("the robot is closed")
        if self._world is None:
            raise RobotClosedError("call reset() first")
        return self._world

    def _cast(self, x: float, y: float, theta: float):
        max_m = self.config.robot.sonar.max_m
        starts, ends = sonar.ray_segments(x, y, theta, self._origins, self._angles, max_m)
        return starts, ends, sonar.cast_rays(self._world.space, starts, ends, self._filter)

    def _is_free(self, a: Point, b: Point) -> bool:
        """Can the moving target step from a to b (inside the bounds, no wall crossed, clear)?"""
        space = self._world.space
        m = self.arena.moving
        return (
            self.arena.bounds.contains(*b)
            and space.segment_query_first(a, b, 0.0, self._filter) is None
            and world.clearance(space, b, m.clearance_m) >= m.clearance_m
        )

    # The loops below run at every physics step (~25 per action): they read the body through
    # ``world.readers`` (Chipmunk's getters, no Vec2d), keep the clock in a local, inline
    # rate_command and test the target's radius before calling TargetQueue.check; the same
    # arithmetic in the same order as the plain version, so the same trajectories bit for bit.
    def _rotate(self, goal: float) -> None:
        """Turn on the spot until the body angle is ``goal`` [rad] (see the class docstring)."""
        w, sim = self._world, self.config.sim
        if w.loops_ready():
            return self._rotate_compiled(goal)
        rd = w.readers
        h, get_angle, get_rate, get_pos = rd.handle, rd.angle, rd.angular_velocity, rd.position
        drive = w.drive
        dt, max_rate = sim.substep_s, math.radians(sim.turn_deg_s)
        tol, stall = math.radians(sim.heading_tol_deg), math.radians(sim.stall_deg)
        stall_substeps = sim.stall_substeps
        tq = self._targets
        txy, r2 = tq.xy, tq.radius2
        t = self._time
        stalled = 0
        angle = get_angle(h)
        for _ in range(sim.max_substeps):
            rate = get_rate(h)
            remaining = goal - angle
            if abs(remaining) <= tol and abs(rate) * dt <= tol:
                break
            # rate_command(remaining, rate, max_rate, dt), the clip written out (min(max())
            # returns the same float)
            cmd = (remaining - rate * dt) / dt
            drive(0.0, -max_rate if cmd < -max_rate else max_rate if cmd > max_rate else cmd, dt)
            t += dt
            previous, angle = angle, get_angle(h)
            if txy is not None:
                p = get_pos(h)
                dx, dy = p.x - txy[0], p.y - txy[1]
                if dx * dx + dy * dy <= r2:
                    tq.check(p.x, p.y)
                    txy, r2 = tq.xy, tq.radius2
            if abs(angle - previous) < stall and abs(remaining) > tol:
                stalled += 1
                if stalled >= stall_substeps:
                    break
            else:
                stalled = 0
        self._time = t

    def _rotate_compiled(self, goal: float) -> None:
        """:meth:`_rotate` by :func:`~cnnav.robot.drive_loops.turn_loop` (the same steps)."""
        sim, rd = self.config.sim, self._world.readers
        state = np.array([rd.angle(rd.handle), self._time, 0.0, sim.max_substeps, 0.0, 0.0])
        args = (goal, sim.substep_s, math.radians(sim.turn_deg_s),
                math.radians(sim.heading_tol_deg), math.radians(sim.stall_deg),
                sim.stall_substeps)
        self._run_compiled(drive_loops.turn_loop, state, args)
        self._time = float(state[1])

    def _run_compiled(self, loop, state: np.ndarray, args: tuple) -> None:
        """Run a compiled motion loop from ``state`` to its end, checking the target each
        time the loop stops at it (:data:`~cnnav.robot.drive_loops.AT_TARGET`)."""
        w, tq = self._world, self._targets
        while True:
            status = w.run_loop(loop, state, *args, *_target_args(tq))
            if status & drive_loops.AT_TARGET:
                tq.check(float(state[4]), float(state[5]))
            if status & drive_loops.ENDED:
                return

    def _settle(self) -> None:
        """Step at rest until the body overlaps walls by less than ``sim.settle_m``: the last step
        of a motion may have pushed it into a wall, which the contact solver undoes only over
        the following steps."""
        w, sim = self._world, self.config.sim
        for _ in range(sim.settle_substeps):
            if not w.touched or world.penetration(w.space, w.shape) < sim.settle_m:
                return
            w.drive(0.0, 0.0, sim.substep_s)
            self._time += sim.substep_s
            self._targets.check(*w.body.position)

    def _drive(self, distance: float, direction: float = 1.0) -> float:
        """Drive along the heading (``direction`` 1.0) or straight back (-1.0) for ``distance``
        [m] of path; returns the path length [m]. Backwards only in the Python loop (the
        bumper reflex's rare back-offs)."""
        w, sim = self._world, self.config.sim
        rd = w.readers
        h, get_pos, get_vel = rd.handle, rd.position, rd.velocity
        drive = w.drive
        dt, tol = sim.substep_s, sim.distance_tol_m
        hypot = math.hypot
        tq = self._targets
        p = get_pos(h)
        if direction > 0 and w.loops_ready():
            travelled, px, py, t = self._drive_compiled(distance, p.x, p.y)
        else:
            travelled, px, py, t = self._drive_steps(distance, p.x, p.y, direction)
        v = get_vel(h)
        if math.sqrt(v.x**2 + v.y**2) * dt > tol:  # stopped early: brake so the next action starts at rest
            drive(0.0, 0.0, dt)
            t += dt
            p = get_pos(h)
            x, y = p.x, p.y
            travelled += hypot(x - px, y - py)
            tq.check(x, y)
        self._time = t
        return travelled

    def _drive_compiled(self, distance: float, px: float, py: float
                        ) -> tuple[float, float, float, float]:
        """:meth:`_drive_steps` by :func:`~cnnav.robot.drive_loops.move_loop` (the same
        steps)."""
        sim = self.config.sim
        state = np.array([0.0, self._time, 0.0, sim.max_substeps, 0.0, 0.0, px, py])
        args = (distance, sim.substep_s, sim.distance_tol_m, sim.speed_m_s, sim.stall_m,
                sim.stall_substeps)
        self._run_compiled(drive_loops.move_loop, state, args)
        return float(state[0]), float(state[6]), float(state[7]), float(state[1])

    def _drive_steps(self, distance: float, px: float, py: float, direction: float = 1.0
                     ) -> tuple[float, float, float, float]:
        """The steps of :meth:`_drive` from the centre (px, py) [m] (``direction`` 1.0:
        forward, -1.0: backwards): (path length [m], the last centre, the clock [s])."""
        w, sim = self._world, self.config.sim
        rd = w.readers
        h, get_pos, get_vel = rd.handle, rd.position, rd.velocity
        drive = w.drive
        dt, tol, speed_max = sim.substep_s, sim.distance_tol_m, sim.speed_m_s
        stall_m, stall_substeps = sim.stall_m, sim.stall_substeps
        hypot = math.hypot
        tq = self._targets
        txy, r2 = tq.xy, tq.radius2
        t = self._time
        travelled = 0.0
        stalled = 0
        for _ in range(sim.max_substeps):
            v = get_vel(h)
            speed = hypot(v.x, v.y)
            remaining = distance - travelled
            if remaining <= tol and speed * dt <= tol:
                break
            cmd = (remaining - speed * dt) / dt  # rate_command, clipped below
            cmd = -speed_max if cmd < -speed_max else speed_max if cmd > speed_max else cmd
            # one way only: max(cmd, 0.0) (times 1.0 forward: the same float)
            drive(direction * (0.0 if 0.0 > cmd else cmd), 0.0, dt)
            t += dt
            p = get_pos(h)
            x, y = p.x, p.y
            moved = hypot(x - px, y - py)
            travelled += moved
            px, py = x, y
            if txy is not None:
                dx, dy = x - txy[0], y - txy[1]
                if dx * dx + dy * dy <= r2:
                    tq.check(x, y)
                    txy, r2 = tq.xy, tq.radius2
            if moved < stall_m and remaining > tol:
                stalled += 1
                if stalled >= stall_substeps:
                    break
            else:
                stalled = 0
        return travelled, px, py, t


def _target_args(tq: TargetQueue) -> tuple[bool, float, float, float]:
    """The compiled loops' view of the active target: (is there one, x, y, radius²)."""
    xy = tq.xy
    if xy is None:
        return False, 0.0, 0.0, 0.0
    return True, float(xy[0]), float(xy[1]), float(tq.radius2)
