"""Static-world queries used by the arena checks and the tests."""

from __future__ import annotations

import pytest

from cnnav.config import P3AT_BODY
from cnnav.robot import world
from cnnav.robot.interface import Pose


def test_inside_clearance_and_overlaps(make_arena):
    arena = make_arena(
        walls=[{"points": [[0, 0], [4, 0]], "thickness": 0.2}],
        obstacles=[{"type": "box", "x": 2, "y": 2, "w": 1, "h": 1}],
    )
    space, labels = world.static_space(arena)
    assert world.inside(space, labels, (1.0, 0.05)) == "walls[0]"
    assert world.inside(space, labels, (2.2, 1.8)) == "obstacles[0] (box)"
    assert world.inside(space, labels, (1.0, 0.5)) is None
    assert world.clearance(space, (1.0, 0.6), 2.0) == pytest.approx(0.5)
    assert world.clearance(space, (10.0, 10.0), 2.0) == 2.0
    # the P3-AT is 0.505 m wide: centred 0.35 m above the wall's face it clears it
    assert world.body_overlaps(space, labels, P3AT_BODY, Pose(1.0, 0.1 + 0.26, 0)) == []
    assert world.body_overlaps(space, labels, P3AT_BODY, Pose(1.0, 0.1 + 0.24, 0)) == ["walls[0]"]
    # turned by 90 deg it is 0.626 m long in y
    assert world.body_overlaps(space, labels, P3AT_BODY, Pose(1.0, 0.1 + 0.30, 90)) == ["walls[0]"]
    both = world.body_overlaps(space, labels, P3AT_BODY, Pose(1.6, 1.2, 90))
    assert both == ["obstacles[0] (box)"]


def test_drive_moves_along_the_heading_and_reports_contacts(make_arena, config):
    arena = make_arena(walls=[{"points": [[6, 0], [6, 10]], "thickness": 0.1}])
    w = world.build_world(arena, config.robot.body, config.sim)
    w.place(Pose(5.0, 5.0, 90.0))  # facing +y, the wall 0.95 m to the right
    dt = config.sim.substep_s
    assert not any(w.drive(0.5, 0.0, dt) for _ in range(50))
    x, y = w.body.position
    assert x == pytest.approx(5.0, abs=1e-6) and 5.8 < y < 6.1  # ~0.5 m/s, one step late
    a0 = w.body.angle
    for _ in range(20):
        w.drive(0.0, 0.5, dt)
    assert w.body.angle - a0 == pytest.approx(0.5 * 20 * dt, abs=0.5 * dt)  # CCW, one step late
    assert not w.touched
    w.place(Pose(5.0, 5.0, 0.0))  # facing the wall
    contacts = [w.drive(0.5, 0.0, dt) for _ in range(100)]
    assert any(contacts) and w.touched
    assert w.body.position.x < 6.0 - 0.05 - 0.3  # the wall stops the body (half-length 0.313)
