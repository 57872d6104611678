import numpy as np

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
