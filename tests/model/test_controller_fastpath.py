"""The controller's plain-float paths (once per action) give the numbers of the array
functions, bit for bit, with the same random draws."""

from __future__ import annotations

import numpy as np

from cnnav.model.rdcnn import initial_conditions
from cnnav.model.sensing import _bin, sn_bin, sn_output, sn_outputs


def test_sn_outputs_equal_each_sn_output():
    rng = np.random.default_rng(5)
    theta = rng.uniform(-3, 3, (6, 10))
    edges = np.linspace(-1, 1, 11)  # bin edges, and just off them, and outside [-1, 1]
    cases = [rng.uniform(-1.2, 1.2, 6) for _ in range(2000)]
    cases += [
        rng.choice(np.concatenate([edges, edges + 1e-12, edges - 1e-12]), 6) for _ in range(500)
    ]
    for st in cases:
        got = sn_outputs(st.tolist(), theta)
        assert got == [float(sn_output(u, theta[k])) for k, u in enumerate(st)]
        assert all(type(v) is float for v in got)


def test_one_lattice_from_floats_equals_the_array_path():
    for seed in range(20):
        sn = np.random.default_rng(seed).uniform(-4, 4, 6)
        a, b = np.random.default_rng(seed), np.random.default_rng(seed)
        x1, x2 = initial_conditions(sn.tolist(), a, 0.005)  # the list fast path
        y1, y2 = initial_conditions(sn, b, 0.005)  # the array path
        assert np.array_equal(x1, y1) and np.array_equal(x2, y2)
        assert x1.shape == y1.shape == x2.shape == (4, 4)
        assert a.bit_generator.state == b.bit_generator.state


def test_scalar_bin_equals_sn_bin():
    rng = np.random.default_rng(9)
    edges = np.linspace(-1, 1, 11)
    us = np.concatenate(
        [
            rng.uniform(-1.5, 1.5, 5000),
            edges,
            edges + 1e-12,
            edges - 1e-12,
            edges + 1e-10,
            edges - 1e-10,
        ]
    )
    for bins in (10, 7):
        assert [_bin(u, bins) for u in us.tolist()] == sn_bin(us, bins).tolist()
