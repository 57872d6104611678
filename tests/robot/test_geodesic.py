"""The geodesic distance field of the task reward: exact in the open, the detour round a wall
as geometry gives it, once per target, and the progress of an action."""

from __future__ import annotations

import math

import pytest

from cnnav.arena import parse_arena
from cnnav.robot.geodesic import GeodesicField, arena_clearance
from cnnav.robot.interface import Pose, Reading

#: a 6 x 4 m hall cut by a wall at x = 3 from the floor to y = 3 (a 1 m gap above it)
HALL = {
    "bounds": {"xmin": 0, "ymin": 0, "xmax": 6, "ymax": 4},
    "walls": [{"points": [[0, 0], [6, 0], [6, 4], [0, 4]], "closed": True},
              {"points": [[3, 0], [3, 3]]}],
    "obstacles": [{"type": "circle", "x": 1.0, "y": 3.0, "r": 0.2}],
    "targets": [{"id": 1, "x": 4.5, "y": 1.0, "radius": 0.4},
                {"id": 2, "x": 1.5, "y": 1.0, "radius": 0.4}],
    "starts": {"H": {"x": 1.5, "y": 1.0, "theta_deg": 0}},
}


@pytest.fixture(scope="module")
def hall():
    arena = parse_arena(HALL, "hall.yaml")
    return arena, GeodesicField(arena)


def reading(x: float, y: float, target=None) -> Reading:
    return Reading(d_front=5.0, d_left=5.0, d_right=5.0, sonar=(5.0,) * 8,
                   target_detected=False, target_phase_deg=None, target_distance_m=None,
                   pose=Pose(x, y, 0.0), target_bearing_deg=None, target_xy=target,
                   active_target=None if target is None else 1, collided=False,
                   new_contact=False, targets_found=(), done=False)


def test_in_the_open_it_is_the_straight_distance(hall):
    """Within the grid metric's 2.7 % (16 neighbours), 0.2 % along an axis."""
    _, g = hall
    t = (1.5, 1.0)
    assert g.distance(2.5, 1.0, t) == pytest.approx(1.0, rel=0.002)
    for x, y in ((2.4, 1.7), (0.6, 0.5), (2.0, 2.2), (1.5, 2.5)):
        assert g.distance(x, y, t) == pytest.approx(math.hypot(x - 1.5, y - 1.0), rel=0.027)
    # at the target itself, to the grid's half cell diagonal (the field is bilinear there)
    assert g.distance(1.52, 1.01, t) == pytest.approx(math.hypot(0.02, 0.01), abs=0.036)


def test_round_a_wall_it_is_the_shortest_way_past_its_end(hall):
    """From (1.5, 1) to (4.5, 1) the robot's centre passes the wall's end (3, 3) at the
    passage clearance (0.3 m) beyond the wall's 0.05 m half thickness: two tangents to that
    circle and the arc between them."""
    _, g = hall
    r, d = 0.35, math.hypot(1.5, 2.0)
    tangents = 2 * math.sqrt(d * d - r * r)
    arc = r * (2 * math.pi - 2 * math.atan2(1.5, 2.0) - 2 * math.acos(r / d))
    assert g.distance(1.5, 1.0, (4.5, 1.0)) == pytest.approx(tangents + arc, rel=0.03)
    assert g.distance(1.5, 1.0, (4.5, 1.0)) > 1.8 * 3.0  # the straight way is 3 m


def test_the_free_space_keeps_the_passage_clearance(hall):
    arena, g = hall
    ny, nx = g.shape
    for i, j in ((0, 0), (ny // 2, nx // 2), (ny - 5, 20), (60, 20)):
        x, y = g._centre(i, j)
        c = float(arena_clearance(arena, x, y))
        assert bool(g.free[i, j]) == (c >= 0.3), (x, y, c)
    assert not g.free[g._cell(1.0, 3.0)]  # inside the pillar


def test_a_point_off_the_free_space_takes_its_nearest_free_cell(hall):
    """A robot pressed against the wall (its centre 0.26 m from it): finite, and no shorter
    than from the free point next to it."""
    _, g = hall
    t = (1.5, 1.0)
    near = g.distance(2.74, 1.0, t)
    assert math.isfinite(near) and near >= g.distance(2.69, 1.0, t)
    assert near == pytest.approx(1.24, abs=0.03)


def test_each_target_field_is_computed_once(hall, monkeypatch):
    import scipy.sparse.csgraph as csgraph

    arena = parse_arena(HALL, "hall.yaml")
    g = GeodesicField(arena)
    calls = []
    real = csgraph.dijkstra
    monkeypatch.setattr(csgraph, "dijkstra", lambda *a, **k: calls.append(1) or real(*a, **k))
    for _ in range(3):
        g.distance(2.0, 2.0, (4.5, 1.0))
        g.distance(2.0, 2.0, (1.5, 1.0))
    assert len(calls) == 2


def test_progress_is_the_decrease_to_the_target_active_before(hall):
    _, g = hall
    before = reading(2.5, 1.0, (1.5, 1.0))
    assert g.progress_m(before, reading(2.0, 1.0)) == pytest.approx(0.5, abs=0.005)
    # the target found on the way does not matter: the one active before does
    assert g.progress_m(before, reading(2.7, 1.0, (4.5, 1.0))) == pytest.approx(-0.2, abs=0.01)
    assert g.progress_m(reading(2.0, 1.0), reading(2.5, 1.0)) == 0.0  # no target was active
