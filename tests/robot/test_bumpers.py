"""The P3-AT's bumpers: which segment a contact presses (pure functions), and what the
simulator reports when its body hits, slides along or backs into a wall."""

from __future__ import annotations

import math

import pytest

from cnnav.config import ExperimentConfig
from cnnav.robot.bumpers import (
    FRONT_MASK,
    REAR_MASK,
    bumper_bits,
    front_segments,
    rear_segments,
    segment,
)
from cnnav.robot.interface import Action, Pose


def test_segments_run_across_the_width_from_the_left():
    w = 0.2525
    assert [segment(y, w) for y in (0.25, 0.12, 0.0, -0.12, -0.25)] == [0, 1, 2, 3, 4]
    assert segment(0.1515 + 1e-9, w) == 0 and segment(0.1515 - 1e-9, w) == 1  # 0.101 m each
    assert segment(0.4, w) == 0 and segment(-0.4, w) == 4  # clipped


def test_bits_are_the_sips_layout_and_need_a_push_along_the_axis():
    z = (0.18, -0.18, 0.2525)
    # a point straight ahead pushing head-on: front segment 2 = bit 11 (the sign is free)
    assert bumper_bits([(0.313, 0.0)], 1.0, *z) == bumper_bits([(0.313, 0.0)], -1.0, *z) == 1 << 11
    # the front face's two corners: every segment between them; a rear-right corner
    assert bumper_bits([(0.313, 0.18), (0.313, -0.18)], 1.0, *z) == FRONT_MASK & (0x1F << 9)
    assert bumper_bits([(0.3, 0.2)], 0.9, *z) == 1 << 9
    assert bumper_bits([(-0.3, -0.2)], 0.9, *z) == 1 << 5
    assert bumper_bits([(0.0, 0.2525)], 1.0, *z) == 0  # the side has no bumper
    # sliding: the contact normal across the robot's axis presses nothing
    assert bumper_bits([(0.313, 0.1)], 0.3, *z, press_cos=0.5) == 0
    assert bumper_bits([(0.313, 0.1)], 0.6, *z, press_cos=0.5) == 1 << 10
    bits = (1 << 9) | (1 << 13) | (1 << 1)
    assert front_segments(bits) == (0, 4) and rear_segments(bits) == (0,)
    assert bits & FRONT_MASK == (1 << 9) | (1 << 13) and bits & REAR_MASK == 1 << 1


def test_a_head_on_wall_presses_the_front_bumper_in_the_middle(make_arena, make_sim):
    robot = make_sim(make_arena(walls=[{"points": [[7, -4], [7, 14]]}]))
    bumps = []
    for _ in range(9):
        robot.act(Action(0.0, 0.25))
        bumps.append(robot.sense().bumpers)
    assert bumps[:6] == [0] * 6  # free run
    assert all(b & FRONT_MASK for b in bumps[6:]) and not any(b & REAR_MASK for b in bumps)
    assert front_segments(bumps[-1]) == (0, 1, 2, 3, 4)  # flat against the face: all of it


def test_an_oblique_wall_presses_the_side_it_touches_and_a_glancing_one_none(make_arena,
                                                                              make_sim):
    wall = {"walls": [{"points": [[7, -4], [7, 14]]}]}
    # heading 30 deg to the left of the wall's normal: the front-right corner hits it
    robot = make_sim(make_arena(**wall), pose=Pose(6.0, 5.0, 30.0))
    robot.act(Action(0.0, 1.0))
    r = robot.sense()
    assert r.collided and front_segments(r.bumpers) == (4,)
    robot = make_sim(make_arena(**wall), pose=Pose(6.0, 5.0, -30.0))  # and the left one
    robot.act(Action(0.0, 1.0))
    assert front_segments(robot.sense().bumpers) == (0,)
    # nearly parallel (80 deg off the normal): the corner slides along, no bumper closes
    robot = make_sim(make_arena(**wall), pose=Pose(6.55, 5.0, 80.0))
    robot.act(Action(0.0, 1.0))
    r = robot.sense()
    assert r.collided and r.bumpers == 0


def test_reverse_backs_off_first_and_a_wall_behind_presses_the_rear_bumper(make_arena,
                                                                            make_sim):
    robot = make_sim(make_arena(walls=[{"points": [[4, -4], [4, 14]]}]))  # behind at x = 4
    robot.act(Action(0.0, 0.0, reverse_m=0.3))
    r = robot.sense()
    assert r.pose.x == pytest.approx(4.7, abs=2e-3)
    assert r.moved_m == pytest.approx(-0.3, abs=2e-3)  # a back-off counts negative
    assert r.bumpers == 0
    robot.act(Action(0.0, 0.0, reverse_m=1.0))  # into the wall: stopped by it
    r = robot.sense()
    assert r.collided and rear_segments(r.bumpers) == (0, 1, 2, 3, 4)
    assert not front_segments(r.bumpers)
    assert r.pose.x == pytest.approx(4.05 + 0.313, abs=0.01)
    robot.act(Action(90.0, 0.1, reverse_m=0.05))  # back off, turn, then on along the wall
    r = robot.sense()
    assert r.pose.theta_deg == pytest.approx(90.0, abs=0.1)
    assert r.pose.y == pytest.approx(5.1, abs=0.03)  # the turn at the wall shoves it a little
    with pytest.raises(ValueError, match="reverse"):
        robot.act(Action(0.0, 0.1, reverse_m=-0.1))
    with pytest.raises(ValueError, match="reverse"):
        robot.act(Action(0.0, 0.1, reverse_m=math.nan))


def test_the_bumper_zone_comes_from_the_config(make_arena, make_sim):
    # no bumper anywhere but far behind the body: the head-on hit presses nothing
    cfg = ExperimentConfig.model_validate({"robot": {"bumpers": {"front_x_m": 0.5}}})
    robot = make_sim(make_arena(walls=[{"points": [[7, -4], [7, 14]]}]), cfg=cfg)
    for _ in range(9):
        robot.act(Action(0.0, 0.25))
    r = robot.sense()
    assert r.collided and r.bumpers == 0
