import numpy as np
import pytest

from cnnav.config import LearningConfig
from cnnav.model.selection import (
    PatternVector,
    decay_sigma,
    efferent_update,
    simplex_weights,
    update_baseline,
)

CFG = LearningConfig()


def test_motor_map_update_hand_worked():
    k = np.array([0.2, 0.3, 0.5])
    g = np.array([1.0, -2.0, 0.5])
    new, moved = efferent_update(k, g, drf=0.3, b=0.1, cfg=CFG)
    assert moved
    np.testing.assert_allclose(new, [0.3, 0.1, 0.55])
    # clipped to [0, 1], not renormalised
    new, _ = efferent_update(np.array([0.95, 0.05, 0.5]), np.array([1.0, -1.0, 0.0]), 1.0, 0.0, CFG)
    np.testing.assert_allclose(new, [1.0, 0.0, 0.5])
    # DRF not above the baseline: no change
    same, moved = efferent_update(k, g, drf=0.1, b=0.1, cfg=CFG)
    assert not moved and same is k


def test_sigma_decay_and_baseline():
    s = 1.0
    for _ in range(100):
        s = decay_sigma(s, CFG)
    assert np.isclose(s, 0.99**100)
    b = update_baseline(0.0, 1.0, CFG)
    assert np.isclose(b, 0.1)
    assert np.isclose(update_baseline(b, 0.0, CFG), 0.09)


def test_simplex_weights():
    rng = np.random.default_rng(0)
    w = np.array([simplex_weights(rng) for _ in range(3000)])
    assert (w >= 0).all()
    np.testing.assert_allclose(w.sum(axis=1), 1.0)
    np.testing.assert_allclose(w.mean(axis=0), 1 / 3, atol=0.02)


def test_pattern_vector_creates_once():
    pv = PatternVector()
    rng = np.random.default_rng(1)
    e, new = pv.get_or_create(52274, 7, 1.0, rng)
    assert new and e.first_step == 7 and e.sigma == 1.0 and e.b == 0.0
    e2, new2 = pv.get_or_create(52274, 9, 1.0, rng)
    assert not new2 and e2 is e and len(pv) == 1
    back = PatternVector.from_entries(pv.entries())
    np.testing.assert_array_equal(back.get(52274).k, e.k)


def test_simplex_projection_is_the_nearest_point_of_the_simplex():
    from cnnav.model.selection import project_simplex

    rng = np.random.default_rng(5)
    for total in (1.0, 0.6):
        for v in rng.normal(0.4, 0.8, size=(200, 3)):
            p = project_simplex(v, total)
            assert p.min() >= 0 and p.sum() == pytest.approx(total)
            # no point of the simplex is nearer (checked against a grid of the simplex)
            a, b = np.meshgrid(np.linspace(0, total, 41), np.linspace(0, total, 41))
            grid = np.stack([a.ravel(), b.ravel(), total - a.ravel() - b.ravel()], axis=1)
            grid = grid[grid[:, 2] >= -1e-12]
            assert np.linalg.norm(v - p) <= np.linalg.norm(grid - v, axis=1).min() + 1e-9
    # a point of the simplex stays where it is
    np.testing.assert_allclose(project_simplex(np.array([0.2, 0.3, 0.5])), [0.2, 0.3, 0.5])


def test_efferent_update_on_the_simplex():
    cfg = LearningConfig(weights="simplex", weight_sum=0.6)
    k = np.array([0.2, 0.2, 0.2])
    new, moved = efferent_update(k, np.array([3.0, 0.0, 0.0]), drf=1.0, b=0.0, cfg=cfg)
    # k + 0.1 g = (0.5, 0.2, 0.2), projected onto sum 0.6: (0.4, 0.1, 0.1)
    assert moved
    np.testing.assert_allclose(new, [0.4, 0.1, 0.1])
    same, moved = efferent_update(k, np.array([3.0, 0.0, 0.0]), drf=-1.0, b=0.0, cfg=cfg)
    assert not moved and same is k
