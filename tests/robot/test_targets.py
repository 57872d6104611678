"""Target sensor maths, the moving target's steps, and moving targets in the simulator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cnnav.config import TargetSensorConfig
from cnnav.robot import world
from cnnav.robot.interface import Action, Pose
from cnnav.robot.targets import random_step, step_along_path, target_percept


def test_target_percept():
    sensor = TargetSensorConfig()
    assert target_percept(Pose(0, 0, 0), (1, 1), sensor) == pytest.approx(
        (45.0, math.sqrt(2), True)
    )
    bearing, dist, seen = target_percept(Pose(0, 0, 90), (0, -2), sensor)
    assert bearing == pytest.approx(180.0) and not seen
    assert not target_percept(Pose(0, 0, 0), (3.01, 0), sensor)[2]
    assert target_percept(Pose(0, 0, 0), (0, 2), sensor)[2]  # exactly +90: inside the cone


def test_step_along_path_walks_waypoints_in_order():
    path = ((1.0, 0.0), (1.0, 1.0), (0.0, 1.0))
    assert step_along_path((0.0, 0.0), path, 0, 0.4, True) == ((pytest.approx(0.4), 0.0), 0)
    xy, i = step_along_path((0.8, 0.0), path, 0, 0.5, True)  # turns the corner
    assert xy == pytest.approx((1.0, 0.3)) and i == 1
    xy, i = step_along_path((0.5, 1.0), path, 2, 0.7, True)  # loops back towards path[0]
    assert i == 0 and xy == pytest.approx((0.2 / math.sqrt(2), 1.0 - 0.2 / math.sqrt(2)))
    xy, i = step_along_path((0.5, 1.0), path, 2, 3.0, False)  # no loop: stops at the end
    assert xy == (0.0, 1.0) and i == 2
    assert step_along_path((1.0, 1.0), ((1.0, 1.0),), 0, 0.3, True) == ((1.0, 1.0), 0)


def test_random_step_stays_free_or_still():
    rng = np.random.default_rng(0)
    xy, h = random_step((0.0, 0.0), 0.0, 0.3, 0.5, rng, lambda a, b: True)
    assert math.dist(xy, (0, 0)) == pytest.approx(0.3) and abs(h) <= 0.5
    assert random_step((0.0, 0.0), 0.0, 0.3, 0.5, rng, lambda a, b: False)[0] == (0.0, 0.0)
    only_up = random_step((0.0, 0.0), 0.0, 0.3, 0.1, rng, lambda a, b: b[1] > 0.29, tries=200)
    assert only_up[0][1] > 0.29


def _on_polyline(p, pts) -> bool:
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        a, b, q = np.asarray(a), np.asarray(b), np.asarray(p)
        t = np.clip(np.dot(q - a, b - a) / np.dot(b - a, b - a), 0, 1)
        if np.linalg.norm(q - (a + t * (b - a))) < 1e-9:
            return True
    return False


def test_moving_target_follows_its_path(make_arena, make_sim):
    path = [[8, 5], [8, 9], [2, 9]]
    arena = make_arena(targets=[{"id": 1, "x": 8, "y": 2}], moving={"path": path, "loop": True})
    robot = make_sim(arena)
    loop = [(8, 2), *map(tuple, path), tuple(path[0])]
    xy = robot.sense().target_xy
    for _ in range(60):
        robot.act(Action(0.0, 0.0))
        new = robot.sense().target_xy
        assert 0 < math.dist(xy, new) <= 0.40 + 1e-9
        assert _on_polyline(new, loop)
        xy = new


def test_random_moving_target_keeps_to_the_free_space(make_arena, make_sim):
    arena = make_arena(
        bounds={"xmin": 0, "ymin": 0, "xmax": 4, "ymax": 3},
        walls=[{"points": [[0, 0], [4, 0], [4, 3], [0, 3]], "closed": True}],
        obstacles=[{"type": "circle", "x": 2, "y": 1.5, "r": 0.4}],
        targets=[{"id": 1, "x": 3.2, "y": 2.2, "radius": 0.01}],
        starts={"S": {"x": 0.8, "y": 0.8}},
        moving={"clearance_m": 0.4},
    )
    robot = make_sim(arena, seed=2)
    space, _ = world.static_space(arena)
    steps = []
    xy = robot.sense().target_xy
    for _ in range(300):
        robot.act(Action(0.0, 0.0))
        new = robot.sense().target_xy
        assert world.clearance(space, new, 1.0) >= 0.4 - 1e-9
        steps.append(math.dist(xy, new))
        xy = new
    moved = [s for s in steps if s > 0]
    assert len(moved) > 250 and 0.18 - 1e-9 <= min(moved) and max(moved) <= 0.40 + 1e-9


def test_an_endless_sequence_over_one_target_finds_it_once_per_check(make_arena):
    from cnnav.robot.targets import TargetQueue, random_target_order

    arena = make_arena(targets=[{"id": 1, "x": 5, "y": 5}])  # the robot's start, radius 0.3
    q = TargetQueue(arena, [1] * 50)  # finite, so a regression fails here instead of hanging
    q.check(5.0, 5.0)
    assert q.found == [1]
    q = TargetQueue(arena, random_target_order((1,), np.random.default_rng(0)))
    q.check(5.0, 5.0)  # used to loop forever: the same target came back inside its radius
    assert q.found == [1] and q.active == 1
    q.check(5.0, 5.0)
    assert q.found == [1, 1]
    # distinct targets that overlap are still found in one call, in order
    arena = make_arena(targets=[{"id": 1, "x": 5, "y": 5}, {"id": 2, "x": 5.1, "y": 5}])
    q = TargetQueue(arena, [1, 2])
    q.check(5.05, 5.0)
    assert q.found == [1, 2] and q.active is None


def test_random_learning_targets_are_free_lazy_and_resume_where_they_were(three_rooms):
    from cnnav.config import ExperimentConfig
    from cnnav.jobs.learn import LearnState, learning_targets
    from cnnav.robot import world
    from cnnav.robot.interface import Pose
    from cnnav.robot.targets import TargetQueue

    cfg = ExperimentConfig(learning={"targets": "random", "target_clearance_m": 0.4})
    rng = np.random.default_rng(3)
    it = learning_targets(cfg, three_rooms, rng)
    before = rng.bit_generator.state
    first = next(it)
    assert rng.bit_generator.state != before  # drawn when asked for, from the run's generator
    targets = [first] + [next(it) for _ in range(199)]
    assert [t.id for t in targets] == list(range(1, 201))
    space, _ = world.static_space(three_rooms)
    b = three_rooms.bounds
    for t in targets:
        assert b.xmin < t.x < b.xmax and b.ymin < t.y < b.ymax
        assert world.clearance(space, (t.x, t.y), 1.0) >= 0.4
        assert t.radius == three_rooms.targets[0].radius
    # spread over the whole arena, not the six places: every room gets some
    assert {t.x < 3.0 for t in targets} == {True, False}
    assert {t.y < 2.3 for t in targets if t.x > 3.0} == {True, False}
    # the queue takes them as targets of their own; a found one makes way for the next
    q = TargetQueue(three_rooms, iter(targets[:2]))
    assert q.active == 1 and q.xy == (targets[0].x, targets[0].y)
    q.check(targets[0].x, targets[0].y)
    assert q.found == [1] and q.active == 2
    # a resumed run heads first for the target it was heading for, then goes on counting
    state = LearnState(step=10, targets_found=4, collisions=0, pose=Pose(0, 0, 0),
                       active_target=5, rng={}, active_target_xy=(1.5, 1.0))
    it = learning_targets(cfg, three_rooms, np.random.default_rng(0), state)
    t5, t6 = next(it), next(it)
    assert (t5.id, t5.x, t5.y) == (5, 1.5, 1.0) and t6.id == 6
    assert LearnState.from_json(state.to_json()) == state
