"""The compiled segment queries give Chipmunk's hit fractions bit for bit: random segments
(starts inside shapes, on their outlines' bounding boxes, misses) against every kind of
static shape, with and without radii."""

from __future__ import annotations

import numpy as np
import pymunk
import pytest

from cnnav.robot import raycast, world
from cnnav.robot.placement import load_placed_arena


def _space_of_every_kind() -> pymunk.Space:
    space = pymunk.Space()
    body = space.static_body
    shapes = [
        pymunk.Segment(body, (0.0, 0.0), (4.0, 0.0), 0.05),
        pymunk.Segment(body, (4.0, 0.0), (4.0, 3.0), 0.05),  # joined at a corner
        pymunk.Segment(body, (0.5, 2.5), (1.5, 2.9), 0.0),  # thin and slanted
        pymunk.Circle(body, 0.3, (2.0, 1.5)),
        pymunk.Circle(body, 0.1, (3.2, 2.4)),
        pymunk.Poly(body, [(1.0, 0.6), (1.8, 0.7), (1.6, 1.2), (0.9, 1.1)]),
        pymunk.Poly(body, [(2.8, 0.4), (3.4, 0.5), (3.1, 1.0)], radius=0.04),  # bevelled
        pymunk.Poly.create_box(body, (0.4, 0.4)),  # about the origin: on the first wall
        pymunk.Segment(body, (2.5, 2.5), (2.5, 2.5), 0.05),  # degenerate: a point
        pymunk.Segment(body, (0.3, 3.2), (0.3, 3.2), 0.0),
    ]
    flt = pymunk.ShapeFilter(categories=world.WALLS)
    for s in shapes:
        s.filter = flt
    space.add(*shapes)
    return space


def _cp_alpha(space, a, b, flt):
    hit = space.segment_query_first(a, b, 0.0, flt)
    return 1.0 if hit is None else hit.alpha


def _compare(space, n, rng, lo, hi, max_len):
    flt = world.wall_filter()
    g = raycast.static_geometry(space, flt)
    assert g is not None
    kinds = {"hit": 0, "miss": 0, "inside": 0}
    for _ in range(n):
        a = rng.uniform(lo, hi)
        ang = rng.uniform(-np.pi, np.pi)
        b = a + rng.uniform(0.05, max_len) * np.array([np.cos(ang), np.sin(ang)])
        want = _cp_alpha(space, tuple(a), tuple(b), flt)
        got = raycast.first_hit(a[0], a[1], b[0], b[1], *g)
        assert got == want, (a.tolist(), b.tolist())  # exact equality
        kinds["inside" if want == 0.0 else "miss" if want == 1.0 else "hit"] += 1
    return kinds


def test_every_kind_of_shape_bit_for_bit():
    kinds = _compare(_space_of_every_kind(), 20_000, np.random.default_rng(3),
                     np.array([-0.5, -0.5]), np.array([4.5, 3.5]), 3.0)
    assert min(kinds.values()) > 200, kinds  # each outcome was compared many times


@pytest.mark.parametrize("name", ["three_rooms", "third_arena"])
def test_bundled_arenas_bit_for_bit(name, config):
    arena = load_placed_arena(name, config.robot.body)
    space, _ = world.static_space(arena)
    b = arena.bounds
    kinds = _compare(space, 5_000, np.random.default_rng(5), np.array([b.xmin, b.ymin]),
                     np.array([b.xmax, b.ymax]), 5.0)
    assert kinds["hit"] > 1000 and kinds["inside"] > 10


def test_a_dynamic_shape_in_view_falls_back_to_pymunk():
    space = _space_of_every_kind()
    body = pymunk.Body(1.0, 1.0)
    space.add(body, pymunk.Circle(body, 0.2))  # default filter: seen by the wall filter
    assert raycast.static_geometry(space, world.wall_filter()) is None
