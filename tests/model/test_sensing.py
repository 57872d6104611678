import numpy as np

from cnnav.config import SensingConfig
from cnnav.model.sensing import afferent_update, initial_theta, sn_bin, sn_output, sn_outputs


def test_bins_cover_the_range():
    assert sn_bin(-1.0) == 0
    assert sn_bin(1.0) == 9
    assert sn_bin(0.0) == 5
    assert sn_bin(-0.95) == 0 and sn_bin(0.95) == 9
    assert sn_bin(0.35) == 6
    # out-of-range inputs are clipped
    assert sn_bin(-7.0) == 0 and sn_bin(7.0) == 9
    np.testing.assert_array_equal(
        sn_bin(np.linspace(-1, 1, 11), 10), [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9]
    )


def test_untrained_sn_is_identity():
    u = np.linspace(-1, 1, 23)
    np.testing.assert_array_equal(sn_output(u, np.zeros(10)), u)


def test_sn_output_adds_the_step_of_the_bin():
    theta = np.arange(10) * 0.1
    assert np.isclose(sn_output(0.35, theta), 0.35 + 0.6)
    th6 = np.zeros((6, 10))
    th6[2, 9] = -2.5
    out = sn_outputs([0.0, 0.0, 0.99, 0.0, 0.0, 0.0], th6)
    np.testing.assert_allclose(out, [0, 0, 0.99 - 2.5, 0, 0, 0])


def test_afferent_update_touches_only_one_step_and_stays_in_range():
    cfg = SensingConfig()
    rng = np.random.default_rng(0)
    theta = initial_theta(cfg)
    for _ in range(2000):
        new = afferent_update(theta, 3, 0.45, 0.5, cfg, rng)
        changed = np.argwhere(new != theta)
        assert len(changed) <= 1
        if len(changed):
            assert tuple(changed[0]) == (3, 7)
        theta = new
    assert theta.min() >= -3 and theta.max() <= 3
    assert theta[3, 7] != 0
    # at the edge: a step that would leave [-3, 3] is not kept
    edge = initial_theta(cfg)
    edge[0, 0] = 2.99
    for _ in range(200):
        edge = afferent_update(edge, 0, -1.0, 0.5, cfg, rng)
        assert -3 <= edge[0, 0] <= 3


def test_a_monotone_sn_keeps_increasing():
    import numpy as np

    from cnnav.config import SensingConfig
    from cnnav.model.sensing import afferent_update, sn_output

    cfg = SensingConfig(monotone=True)
    rng = np.random.default_rng(1)
    theta = np.zeros((6, 10))
    free = SensingConfig()
    theta_free = theta.copy()
    for _ in range(3000):
        u = float(rng.uniform(-1, 1))
        theta = afferent_update(theta, 1, u, 0.5, cfg, rng)
        theta_free = afferent_update(theta_free, 1, u, 0.5, free, np.random.default_rng(rng.integers(1 << 30)))
    assert np.all(np.diff(theta[1]) >= 0) and np.abs(theta[1]).max() > 0.1
    assert not np.all(np.diff(theta_free[1]) >= 0)  # the free steps do not stay ordered
    u = np.linspace(-1, 1, 2001)
    assert np.all(np.diff(sn_output(u, theta[1])) >= 0)
    # the other SNs are untouched
    assert not theta[[0, 2, 3, 4, 5]].any()
