"""Sonar ring: pure beam geometry and ranges, and ranges against walls at hand-computed distances."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cnnav.config import ExperimentConfig, SonarConfig
from cnnav.robot import sonar
from cnnav.robot.interface import Pose

COS = lambda deg: math.cos(math.radians(deg))  # noqa: E731


def test_beam_layout_spreads_rays_across_each_beam():
    cfg = SonarConfig()
    origins, angles = sonar.beam_layout(cfg)
    assert origins.shape == (8 * 5, 2) and angles.shape == (40,)
    # sonar 3: (245, 27) mm, axis 10 deg, 30 deg beam sampled by 5 rays
    np.testing.assert_allclose(origins[15:20], [[0.245, 0.027]] * 5)
    np.testing.assert_allclose(np.degrees(angles[15:20]), [-5, 2.5, 10, 17.5, 25])
    one = SonarConfig(rays=1)
    o1, a1 = sonar.beam_layout(one)
    np.testing.assert_allclose(np.degrees(a1), [s.heading_deg for s in one.ring])


def test_ray_segments_rotate_and_translate_the_body_frame():
    origins = np.array([[0.245, 0.027]])
    starts, ends = sonar.ray_segments(1.0, 2.0, math.pi / 2, origins, np.array([0.0]), 5.0)
    np.testing.assert_allclose(starts, [[1.0 - 0.027, 2.0 + 0.245]])
    np.testing.assert_allclose(ends, [[1.0 - 0.027, 2.0 + 0.245 + 5.0]], atol=1e-12)


def test_sonar_ranges_take_the_nearest_ray_and_clip():
    fractions = np.array([0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 0.01, 0.2, 1.0])
    ranges, echo = sonar.sonar_ranges(fractions, rays=3, min_m=0.15, max_m=5.0)
    np.testing.assert_allclose(ranges, [2.5, 5.0, 0.15])
    assert echo.tolist() == [True, False, True]


def test_pairs_are_minima_of_the_configured_sonars():
    ranges = (9.0, 1.0, 2.0, 3.0, 0.5, 4.0, 0.7, 9.0)
    assert sonar.pair_ranges(ranges, SonarConfig()) == (1.0, 0.5, 0.7)
    swapped = SonarConfig(left=(0, 7), front=(1, 2), right=(5, 6))
    assert sonar.pair_ranges(ranges, swapped) == (9.0, 1.0, 0.7)


def test_noise_touches_echoes_only_and_draws_nothing_when_off():
    ranges = np.array([1.0, 5.0, 2.0])
    echo = np.array([True, False, True])
    rng = np.random.default_rng(1)
    state = rng.bit_generator.state
    assert sonar.add_noise(ranges, echo, SonarConfig(noise_m=0.0), rng) is ranges
    assert rng.bit_generator.state == state
    noisy = sonar.add_noise(ranges, echo, SonarConfig(noise_m=0.05), rng)
    assert noisy[1] == 5.0 and noisy[0] != 1.0 and noisy[2] != 2.0


def _wall_x2(make_arena):
    """A wall along x = 2 (0.1 m thick: its face at x = 1.95), robot at (0.5, 1.0)."""
    return make_arena(
        walls=[{"points": [[2, -4], [2, 14]]}], starts={"S": {"x": 0.5, "y": 1.0, "theta_deg": 0}}
    )


def test_ranges_to_a_wall_ahead(make_arena, make_sim):
    reading = make_sim(_wall_x2(make_arena)).sense()
    s = reading.sonar
    front = (1.95 - 0.745) / COS(2.5)  # sonars 3, 4: nearest ray 2.5 deg off the wall normal
    side = (1.95 - 0.727) / COS(15)  # sonars 2, 5: (227, +-79) mm, nearest ray 15 deg off
    outer = (1.95 - 0.693) / COS(35)  # sonars 1, 6: (193, +-119) mm, nearest ray 35 deg off
    assert s[3] == pytest.approx(front, abs=1e-9) and s[4] == pytest.approx(front, abs=1e-9)
    assert s[2] == pytest.approx(side, abs=1e-9) and s[5] == pytest.approx(side, abs=1e-9)
    assert s[1] == pytest.approx(outer, abs=1e-9) and s[6] == pytest.approx(outer, abs=1e-9)
    # sonars 0, 7 look sideways: the nearest ray (75 deg) would need 1.303 / cos 75 = 5.03 m
    assert s[0] == 5.0 and s[7] == 5.0
    assert (reading.d_left, reading.d_front, reading.d_right) == (s[2], s[3], s[5])


def test_ranges_when_turned_towards_a_wall_above(make_arena, make_sim):
    arena = make_arena(
        walls=[{"points": [[-4, 3], [14, 3]], "thickness": 0.2}],
        starts={"S": {"x": 0.5, "y": 1.0, "theta_deg": 90}},
    )
    reading = make_sim(arena).sense()
    # facing +y, sonar 3 sits at y = 1.0 + 0.245; the wall's face at y = 2.9
    assert reading.d_front == pytest.approx((2.9 - 1.245) / COS(2.5), abs=1e-9)
    assert reading.pose == Pose(0.5, 1.0, 90.0)


def test_ranges_clip_to_min_and_max(make_arena, make_sim):
    near = make_arena(
        walls=[{"points": [[2, -4], [2, 14]]}], starts={"S": {"x": 1.6, "y": 1.0, "theta_deg": 0}}
    )
    reading = make_sim(near).sense()
    assert reading.sonar[3] == 0.15 and reading.d_front == 0.15  # 0.105 m: below the minimum
    empty = make_sim(make_arena()).sense()
    assert empty.sonar == (5.0,) * 8


def test_noise_is_seeded(make_arena, make_sim):
    cfg = ExperimentConfig(robot={"sonar": {"noise_m": 0.03}})
    arena = _wall_x2(make_arena)
    a = make_sim(arena, seed=4, cfg=cfg).sense()
    b = make_sim(arena, seed=4, cfg=cfg).sense()
    c = make_sim(arena, seed=5, cfg=cfg).sense()
    clean = make_sim(arena).sense()
    assert a.sonar == b.sonar and a.sonar != c.sonar and a.sonar != clean.sonar
    assert a.sonar[0] == 5.0  # no echo: saturated, no noise
    assert max(abs(x - y) for x, y in zip(a.sonar, clean.sonar, strict=True)) < 0.2
