"""The simulator's fast path (Chipmunk's step called directly) gives the same numbers, bit for
bit, as the plain pymunk version (``SimRobot(fast=False)``); the sonar ring's own fast path is
checked against the plain functions in tests/robot/test_sonar.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cnnav.config import ExperimentConfig
from cnnav.robot import sonar, world
from cnnav.robot.interface import Action, Pose
from cnnav.robot.placement import load_placed_arena
from cnnav.robot.sim import SimRobot, rate_command
from cnnav.robot.targets import random_target_order

ARENAS = ("three_rooms", "second_arena", "moving_target")


def _free_poses(arena, body, rng, n):
    space, labels = world.static_space(arena)
    b = arena.bounds
    poses = []
    while len(poses) < n:
        pose = Pose(
            float(rng.uniform(b.xmin, b.xmax)),
            float(rng.uniform(b.ymin, b.ymax)),
            float(rng.uniform(-180, 180)),
        )
        if not world.body_overlaps(space, labels, body, pose):
            poses.append(pose)
    return space, poses


@pytest.mark.parametrize("name", ARENAS)
@pytest.mark.parametrize("max_m", [5.0, 1.0])  # 1 m: some sonars without an echo
def test_ring_caster_equals_the_straightforward_casts(name, max_m):
    cfg = ExperimentConfig()
    s = cfg.robot.sonar.model_copy(update={"max_m": max_m})
    arena = load_placed_arena(name, cfg.robot.body)
    rng = np.random.default_rng(7)
    space, poses = _free_poses(arena, cfg.robot.body, rng, 300)
    origins, angles = sonar.beam_layout(s)
    flt = world.wall_filter()
    ring = sonar.RingCaster(origins, angles, s.rays, s.min_m, s.max_m, flt)
    echoes = 0
    for p in poses:
        th = math.radians(p.theta_deg)
        starts, ends = sonar.ray_segments(p.x, p.y, th, origins, angles, s.max_m)
        fractions = sonar.cast_rays(space, starts, ends, flt)
        want_r, want_e = sonar.sonar_ranges(fractions, s.rays, s.min_m, s.max_m)
        got_r, got_e = ring.ranges(space, p.x, p.y, th)
        assert got_r == want_r.tolist() and got_e == want_e.tolist(), p  # exact equality
        echoes += sum(got_e)
        a, b = np.random.default_rng(1), np.random.default_rng(1)
        assert ring.add_noise(got_r, got_e, s, a) == sonar.add_noise(want_r, want_e, s, b).tolist()
        assert a.bit_generator.state == b.bit_generator.state
        noisy = s.model_copy(update={"noise_m": 0.05})
        a, b = np.random.default_rng(2), np.random.default_rng(2)
        want_noisy = sonar.add_noise(want_r, want_e, noisy, b).tolist()
        assert ring.read(space, p.x, p.y, th, noisy, a) == want_noisy  # the compiled chain
        assert a.bit_generator.state == b.bit_generator.state
        quiet = s.model_copy(update={"noise_m": 0.0})
        assert ring.read(space, p.x, p.y, th, quiet, None) == want_r.tolist()
    if max_m < 2:
        assert 0 < echoes < len(poses) * len(s.ring)  # both hits and misses were compared
    else:
        assert echoes > 0


class StraightSim(SimRobot):
    """The simulator's motion loops as they were written before the fast path (pymunk
    properties, rate_command, a target check at every step), on the plain pymunk world."""

    def __init__(self, config, arena):
        super().__init__(config, arena, fast=False)

    def _rotate(self, goal: float) -> None:
        """Turn on the spot until the body angle is ``goal`` [rad] (see the class docstring)."""
        w, sim = self._world, self.config.sim
        body = w.body
        dt, max_rate = sim.substep_s, math.radians(sim.turn_deg_s)
        tol, stall = math.radians(sim.heading_tol_deg), math.radians(sim.stall_deg)
        check = self._targets.check
        stalled = 0
        angle = body.angle
        for _ in range(sim.max_substeps):
            rate = body.angular_velocity
            remaining = goal - angle
            if abs(remaining) <= tol and abs(rate) * dt <= tol:
                break
            w.drive(0.0, rate_command(remaining, rate, max_rate, dt), dt)
            self._time += dt
            previous, angle = angle, body.angle
            check(*body.position)
            if abs(angle - previous) < stall and abs(remaining) > tol:
                stalled += 1
                if stalled >= sim.stall_substeps:
                    break
            else:
                stalled = 0

    def _drive(self, distance: float) -> float:
        """Drive along the heading for ``distance`` [m] of path; returns the path length [m]."""
        w, sim = self._world, self.config.sim
        body = w.body
        dt, tol = sim.substep_s, sim.distance_tol_m
        check = self._targets.check
        travelled = 0.0
        stalled = 0
        px, py = body.position
        for _ in range(sim.max_substeps):
            vx, vy = body.velocity
            speed = math.hypot(vx, vy)
            remaining = distance - travelled
            if remaining <= tol and speed * dt <= tol:
                break
            cmd = rate_command(remaining, speed, sim.speed_m_s, dt)
            w.drive(max(cmd, 0.0), 0.0, dt)  # forward only
            self._time += dt
            x, y = body.position
            moved = math.hypot(x - px, y - py)
            travelled += moved
            px, py = x, y
            check(x, y)
            if moved < sim.stall_m and remaining > tol:
                stalled += 1
                if stalled >= sim.stall_substeps:
                    break
            else:
                stalled = 0
        if (
            body.velocity.length * dt > tol
        ):  # stopped early: brake so the next action starts at rest
            w.drive(0.0, 0.0, dt)
            self._time += dt
            x, y = body.position
            travelled += math.hypot(x - px, y - py)
            check(x, y)
        return travelled


def _readings(name, fast, n, seed=3, cls=SimRobot):
    cfg = ExperimentConfig().model_copy(update={"arena": name})
    rng = np.random.default_rng(seed)
    arena = load_placed_arena(name, cfg.robot.body)
    robot = SimRobot(cfg, arena, fast=fast) if cls is SimRobot else cls(cfg, arena)
    assert robot.fast is fast
    ids = tuple(t.id for t in robot.arena.targets)
    seq = None if robot.arena.moving else random_target_order(ids, rng)
    out = [robot.reset(rng=rng, targets=seq)]
    for turn in rng.uniform(-90, 90, n).tolist():
        robot.act(Action(turn, 0.25))
        out.append(robot.sense())
        if out[-1].done:
            break
    out.append(rng.bit_generator.state)
    return robot, out


@pytest.mark.parametrize("name", ARENAS)
def test_fast_simulator_equals_the_plain_pymunk_one(name):
    fast, got = _readings(name, True, 400)
    plain, want = _readings(name, False, 400)
    assert fast.world._cp_ok and not plain.world._cp_ok
    assert got == want  # every reading (pose, sonar, collisions, targets, time) and the rng
    assert any(r.collided for r in got[1:-1])  # contacts were part of it


@pytest.mark.parametrize("name", ARENAS)
def test_fast_simulator_equals_the_straightforward_loops(name):
    _, got = _readings(name, True, 400, seed=11)
    _, want = _readings(name, False, 400, seed=11, cls=StraightSim)
    assert got == want
    assert any(r.collided for r in got[1:-1])
    if name != "second_arena":  # targets found along the way (none in 400 there)
        assert any(r.targets_found for r in got[1:-1])


def test_fast_step_runs_work_a_callback_defers():
    """A callback that adds a body during the step: the fast step hands over to Space.step's
    bookkeeping, as pymunk does."""
    cfg = ExperimentConfig()
    w = world.build_world(load_placed_arena("three_rooms", cfg.robot.body), cfg.robot.body, cfg.sim)
    import pymunk

    extra = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    w.space.add_post_step_callback(lambda space, key: space.add(extra), "add")
    w.drive(0.0, 0.0, cfg.sim.substep_s)
    assert extra in w.space.bodies
