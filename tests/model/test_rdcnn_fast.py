"""The fast paths of the RD-CNN settle: Settler.code, the SIMD lanes of a batch, the parallel
chunks. Each must give exactly (bitwise) what one lattice settled alone gives."""

import hashlib

import numpy as np
import pytest

from cnnav.config import RDCNNConfig
from cnnav.model import rdcnn
from cnnav.model.rdcnn import (
    SettleCode,
    Settler,
    etd_coefficients,
    etd_matrices,
    initial_conditions,
    settle,
)


def _starts(seed, n, spread=1.0):
    rng = np.random.default_rng(seed)
    return initial_conditions(rng.uniform(-spread, spread, (n, 6)), rng)


def test_pinned_fingerprint_of_the_patterns():
    # recorded with the kernels before the SIMD-lane / Settler.code rewrite (commit 5276df6):
    # any change of the arithmetic that moves a code, a settle time or a settled flag breaks it
    x1, x2 = _starts(77, 500, spread=1.5)
    r = settle(x1, x2)
    digest = hashlib.sha256(
        r.codes.astype("<u2").tobytes() + r.time.astype("<f8").tobytes() + r.settled.tobytes()
    ).hexdigest()
    assert int(r.codes.astype(np.int64).sum()) == 16019124
    assert int(r.settled.sum()) == 500
    assert digest == "85f75858e935f068b4c2f1d7033c5e9e5b131198be566bdcd56aa69b31dbd017"


@pytest.mark.parametrize(
    "params", [RDCNNConfig(), RDCNNConfig(t_max=20.0), RDCNNConfig(dt=0.1, check_every=1)]
)
def test_code_agrees_with_the_full_settle(params):
    s = Settler(params)
    x1, x2 = _starts(11, 300, spread=2.0)
    full = s(x1, x2)
    got = [s.code(x1[k], x2[k]) for k in range(len(x1))]
    assert all(isinstance(g, SettleCode) for g in got)
    assert [g.codes for g in got] == [int(c) for c in full.codes]
    assert [g.settled for g in got] == [bool(v) for v in full.settled]
    assert [g.time for g in got] == [float(t) for t in full.time]
    assert all(
        type(g.codes) is int and type(g.settled) is bool and type(g.time) is float for g in got
    )
    if params.t_max == 20.0:  # the unsettled branch is exercised too
        assert not full.settled.all()


def test_code_leaves_inputs_alone_and_rejects_non_finite():
    s = Settler()
    x1, x2 = _starts(12, 1)
    c1, c2 = x1[0].copy(), x2[0].copy()
    s.code(x1[0], x2[0])
    np.testing.assert_array_equal(x1[0], c1)
    np.testing.assert_array_equal(x2[0], c2)
    bad = c1.copy()
    bad[2, 1] = np.inf
    with pytest.raises(ValueError):
        s.code(bad, c2)


def test_code_falls_back_for_euler_and_other_inputs():
    x1, x2 = _starts(13, 5)
    e = Settler(RDCNNConfig(integrator="euler", dt=0.01))
    full = e(x1, x2)
    for k in range(5):
        assert e.code(x1[k], x2[k]) == (
            int(full.codes[k]),
            bool(full.settled[k]),
            float(full.time[k]),
        )
    s = Settler()
    assert s.code(x1[0].tolist(), x2[0].tolist()) == s.code(x1[0], x2[0])


@pytest.mark.parametrize(
    "n", [1, rdcnn.LANES - 1, rdcnn.LANES, 3 * rdcnn.LANES + 5, 2 * rdcnn.CHUNK + 37]
)
def test_batch_lanes_and_chunks_equal_one_lattice_at_a_time(n):
    # lanes refill at different steps (mixed settle times, some cut by t_max), a partial last
    # lane group and a partial last chunk: every lattice must come out as if settled alone
    s = Settler(RDCNNConfig(t_max=30.0))
    x1, x2 = _starts(100 + n, n, spread=2.0)
    alone = [s(x1[k], x2[k]) for k in range(n)]  # one lattice: the scalar path
    for parallel in (False, True):
        r = s(x1, x2, parallel=parallel)
        np.testing.assert_array_equal(r.codes, [a.codes for a in alone])
        np.testing.assert_array_equal(r.time, [a.time for a in alone])
        np.testing.assert_array_equal(r.settled, [a.settled for a in alone])
        np.testing.assert_array_equal(r.y1, np.stack([a.y1 for a in alone]))
    if n > 100:
        assert len(np.unique(r.time)) > 10 and not r.settled.all() and r.settled.any()


def test_batch_final_states_equal_the_scalar_kernel():
    # bitwise, not only the signs: the lanes perform the scalar kernel's operations
    s = Settler()
    x1, x2 = _starts(21, 2 * rdcnn.LANES + 3)
    p = s.params
    args = (0, s._a, p.s, s._c, p.d1, p.d2, p.dt, s._nmax, p.check_every, p.deriv_tol, s._ct)
    a1, a2 = x1.copy(), x2.copy()
    st_a, ok_a = np.zeros(len(x1), np.int64), np.zeros(len(x1), np.bool_)
    rdcnn._settle_serial(a1, a2, *args, st_a, ok_a)  # lanes
    for k in range(len(x1)):
        b1, b2 = x1[k : k + 1].copy(), x2[k : k + 1].copy()
        st_b, ok_b = np.zeros(1, np.int64), np.zeros(1, np.bool_)
        rdcnn._settle_serial(b1, b2, *args, st_b, ok_b)  # one lattice: scalar
        assert st_a[k] == st_b[0] and ok_a[k] == ok_b[0]
        np.testing.assert_array_equal(a1[k], b1[0])
        np.testing.assert_array_equal(a2[k], b2[0])


def test_etd_coefficients_layout():
    mats = etd_matrices(RDCNNConfig())
    cf = etd_coefficients(mats)
    assert cf.shape == (16, 12) and cf.flags.c_contiguous
    k, l = 2, 3
    np.testing.assert_array_equal(cf[4 * k + l, 0:4], mats[0, k, l].ravel())  # E
    np.testing.assert_array_equal(cf[4 * k + l, 4:8], mats[1, k, l].ravel())  # Q
    np.testing.assert_array_equal(cf[4 * k + l, 8:12], mats[3, k, l].ravel())  # P
    bad = mats.copy()
    bad[2, 0, 0, 0, 1] = 0.5
    with pytest.raises(ValueError):
        etd_coefficients(bad)


def _reference(s, x1, x2):
    """Every lattice settled alone by :func:`rdcnn._etd2_one`, the straightforward scalar
    kernel (the one before the SIMD rewrites, kept as the reference): codes, steps, settled
    flags and the final states, as arrays."""
    p = s.params
    n = len(x1)
    codes, steps = np.zeros(n, np.int64), np.zeros(n, np.int64)
    ok = np.zeros(n, np.bool_)
    f1, f2 = np.zeros((n, 16)), np.zeros((n, 16))
    w = np.empty((12, 16))
    for k in range(n):
        y1, y2 = x1[k].ravel().copy(), x2[k].ravel().copy()
        steps[k], ok[k] = rdcnn._etd2_one(y1, y2, s._a, p.s, s._c, p.d1, p.d2, s._cf, s._nmax,
                                          p.check_every, p.deriv_tol, w)
        codes[k] = int("".join("1" if v > 0 else "0" for v in y1), 2)
        f1[k], f2[k] = y1, y2
    return codes, steps, ok, f1, f2


def _two_corner_starts(seed, n):
    # the basins map's starts: C(1,4) and C(4,1) set, every other x1 = 0
    rng = np.random.default_rng(seed)
    x1 = np.zeros((n, 4, 4))
    x1[:, 0, 3] = rng.uniform(-1.0, 1.0, n)
    x1[:, 3, 0] = rng.uniform(-1.0, 1.0, n)
    return x1, rng.uniform(-0.005, 0.005, (n, 4, 4))


@pytest.mark.parametrize(
    "params", [RDCNNConfig(), RDCNNConfig(t_max=20.0), RDCNNConfig(dt=0.1, check_every=3)]
)
def test_fast_kernels_bitwise_equal_the_reference_kernel(params):
    # thousands of random starts, six-input and two-corner (t_max = 20 leaves most unsettled):
    # Settler.code, the scalar fast kernel, the SIMD lanes (serial and parallel) must give
    # exactly the reference kernel's codes, settle steps, flags and final states (bit patterns,
    # signed zeros included)
    s = Settler(params)
    a1, a2 = _starts(31, 1500, spread=1.5)
    b1, b2 = _two_corner_starts(32, 1500)
    x1, x2 = np.concatenate([a1, b1]), np.concatenate([a2, b2])
    codes, steps, ok, f1, f2 = _reference(s, x1, x2)
    if params.t_max == 20.0:
        assert 0 < ok.sum() < len(ok) / 2
    else:
        assert ok.all()
    got = [s.code(x1[k], x2[k]) for k in range(len(x1))]
    assert [g.codes for g in got] == codes.tolist()
    assert [g.settled for g in got] == ok.tolist()
    assert [g.time for g in got] == (steps * params.dt).tolist()
    for parallel in (False, True):
        r = s(x1, x2, parallel=parallel)
        np.testing.assert_array_equal(r.codes, codes)
        np.testing.assert_array_equal(r.settled, ok)
        np.testing.assert_array_equal(r.time, steps * params.dt)
    p = s.params
    args = (0, s._a, p.s, s._c, p.d1, p.d2, p.dt, s._nmax, p.check_every, p.deriv_tol, s._ct)
    for kernel, lo, hi in ((rdcnn._settle_serial, 0, len(x1)), (rdcnn._settle_batch, 0, len(x1)),
                           (rdcnn._settle_serial, 7, 7 + rdcnn.LANES - 1)):  # lanes; scalar
        c1, c2 = x1[lo:hi].copy(), x2[lo:hi].copy()
        st, fl = np.zeros(hi - lo, np.int64), np.zeros(hi - lo, np.bool_)
        kernel(c1, c2, *args, st, fl)
        np.testing.assert_array_equal(st, steps[lo:hi])
        np.testing.assert_array_equal(fl, ok[lo:hi])
        assert c1.reshape(-1, 16).view(np.int64).tolist() == f1[lo:hi].view(np.int64).tolist()
        assert c2.reshape(-1, 16).view(np.int64).tolist() == f2[lo:hi].view(np.int64).tolist()
