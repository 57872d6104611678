import numpy as np
import pytest

from cnnav.config import RDCNNConfig
from cnnav.model import rdcnn
from cnnav.model.basins import basins_map
from cnnav.model.rdcnn import (
    Settler,
    _from_modes16,
    _to_modes16,
    code_to_pattern,
    dct_basis,
    etd_matrices,
    initial_conditions,
    modal_operators,
    neumann_laplacian_1d,
    pattern_code,
    settle,
)

SPEC_PATTERN = np.array(
    [[1, 1, -1, -1], [1, 1, -1, -1], [-1, -1, 1, 1], [-1, -1, 1, -1]], dtype=np.int8
)  # rows ##.. / ##.. / ..## / ..#.


def test_spec_worked_code():
    assert int(pattern_code(SPEC_PATTERN)) == 52274
    assert int(pattern_code(SPEC_PATTERN)) == 0b1100110000110010
    np.testing.assert_array_equal(code_to_pattern(52274), SPEC_PATTERN)


def test_code_roundtrip_all_bits():
    for code in (0, 1, 0x8000, 0xFFFF, 12345):
        assert int(pattern_code(code_to_pattern(code))) == code
    # C(1,1) is the most significant bit, C(4,4) the least
    p = -np.ones((4, 4))
    p[0, 0] = 1
    assert int(pattern_code(p)) == 0x8000
    p = -np.ones((4, 4))
    p[3, 3] = 1
    assert int(pattern_code(p)) == 1


def test_dct_butterflies_match_the_eigenbasis():
    v, eig = dct_basis()
    lap = neumann_laplacian_1d()
    np.testing.assert_allclose(lap @ v, v * eig, atol=1e-12)
    x = np.random.default_rng(0).normal(size=(4, 4))
    out = np.empty(16)
    _to_modes16(x.ravel(), out)
    np.testing.assert_allclose(out.reshape(4, 4), v.T @ x @ v, atol=1e-12)
    back = np.empty(16)
    _from_modes16(out, back)
    np.testing.assert_allclose(back.reshape(4, 4), x, atol=1e-12)


def test_known_stable_pattern_stays_put():
    x1 = 1.5 * SPEC_PATTERN.astype(float)
    x2 = np.zeros((4, 4))
    for params in (RDCNNConfig(), RDCNNConfig(integrator="euler", dt=0.01)):
        res = settle(x1, x2, params)
        assert bool(res.settled)
        assert int(res.codes) == 52274
        np.testing.assert_array_equal(res.y1, SPEC_PATTERN)


def test_settle_computes_the_etd_factors_once_per_parameter_set(monkeypatch):
    calls = []

    def counting(params):
        calls.append(params)
        return etd_matrices(params)

    monkeypatch.setattr(rdcnn, "etd_matrices", counting)
    rdcnn.settler_for.cache_clear()
    x1, x2 = 1.5 * SPEC_PATTERN.astype(float), np.zeros((4, 4))
    results = [settle(x1, x2, RDCNNConfig(dt=0.15)) for _ in range(3)]  # equal, not identical
    settle(x1, x2, RDCNNConfig(dt=0.1))
    assert calls == [RDCNNConfig(dt=0.15), RDCNNConfig(dt=0.1)]
    assert all(int(r.codes) == 52274 for r in results)
    rdcnn.settler_for.cache_clear()


def test_euler_computes_no_etd_factors(monkeypatch):
    def fail(params):
        raise AssertionError("euler never uses the ETD factors")

    monkeypatch.setattr(rdcnn, "etd_matrices", fail)
    res = Settler(RDCNNConfig(integrator="euler", dt=0.01))(
        1.5 * SPEC_PATTERN.astype(float), np.zeros((4, 4))
    )
    assert bool(res.settled) and int(res.codes) == 52274


def test_stiffest_eigenvalue_is_the_documented_one():
    eig = np.linalg.eigvals(modal_operators(RDCNNConfig()).reshape(-1, 2, 2)).real
    assert eig.min() == pytest.approx(-104.2, abs=0.05)
    assert "-104.2" in rdcnn.__doc__


def test_unstable_start_leaves_its_pattern():
    # a single +1 cell in a sea of -1 is not an equilibrium of Eq. 1: it must change
    p = -np.ones((4, 4))
    p[1, 1] = 1
    res = settle(1.2 * p, np.zeros((4, 4)))
    assert int(res.codes) != int(pattern_code(p))


def test_agrees_with_fine_euler_reference():
    rng = np.random.default_rng(2024)
    x1, x2 = initial_conditions(rng.uniform(-1, 1, (300, 6)), rng)
    ref = settle(x1, x2, RDCNNConfig(integrator="euler", dt=0.001, check_every=10))
    fast = settle(x1, x2)
    assert ref.settled.all() and fast.settled.all()
    assert (ref.codes == fast.codes).mean() >= 0.995
    # settle times agree to within the check interval plus the integrators' differences
    assert np.median(np.abs(ref.time - fast.time)) < 1.0


def test_transposing_the_corner_inputs_transposes_the_pattern():
    rng = np.random.default_rng(5)
    n = 100
    x1 = np.zeros((n, 4, 4))
    x1[:, 0, 3] = rng.uniform(-1, 1, n)
    x1[:, 3, 0] = rng.uniform(-1, 1, n)
    x2 = rng.uniform(-0.005, 0.005, (n, 4, 4))
    a = settle(x1, x2)
    b = settle(x1.transpose(0, 2, 1), x2.transpose(0, 2, 1))
    agree = (a.y1.transpose(0, 2, 1) == b.y1).all(axis=(1, 2))
    assert agree.mean() >= 0.99
    # the map is not trivially symmetric: some patterns are not their own transpose
    assert (a.y1 != a.y1.transpose(0, 2, 1)).any()


def test_same_inputs_and_seed_give_same_codes():
    st = np.random.default_rng(1).uniform(-1, 1, (50, 6))
    c1 = settle(*initial_conditions(st, np.random.default_rng(9))).codes
    c2 = settle(*initial_conditions(st, np.random.default_rng(9))).codes
    c3 = settle(*initial_conditions(st, np.random.default_rng(10))).codes
    np.testing.assert_array_equal(c1, c2)
    assert c1.dtype == np.uint16
    # x2's random start matters for some inputs: another seed changes some codes
    assert (c1 != c3).any()


def test_batch_equals_single_and_parallel_equals_serial():
    rng = np.random.default_rng(3)
    x1, x2 = initial_conditions(rng.uniform(-1, 1, (80, 6)), rng)
    s = Settler()
    batch = s(x1, x2, parallel=True)
    serial = s(x1, x2, parallel=False)
    np.testing.assert_array_equal(batch.codes, serial.codes)
    np.testing.assert_array_equal(batch.time, serial.time)
    for k in (0, 17, 79):
        one = s(x1[k], x2[k])
        assert one.codes.shape == () and one.y1.shape == (4, 4)
        assert int(one.codes) == int(batch.codes[k])
    assert batch.y1.dtype == np.int8 and set(np.unique(batch.y1)) <= {-1, 1}


def test_inputs_are_not_modified():
    rng = np.random.default_rng(4)
    x1, x2 = initial_conditions(rng.uniform(-1, 1, (5, 6)), rng)
    c1, c2 = x1.copy(), x2.copy()
    settle(x1, x2)
    np.testing.assert_array_equal(x1, c1)
    np.testing.assert_array_equal(x2, c2)


def test_not_settled_when_t_max_is_too_short():
    rng = np.random.default_rng(6)
    x1, x2 = initial_conditions(rng.uniform(-1, 1, (10, 6)), rng)
    res = settle(x1, x2, RDCNNConfig(t_max=1.0))
    assert not res.settled.any()
    assert np.allclose(res.time, 1.0)
    assert set(np.unique(res.y1)) <= {-1, 1}


def test_initial_conditions_cell_table():
    rng = np.random.default_rng(0)
    x1, x2 = initial_conditions(np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6]), rng, x2_init=0.005)
    expect = np.zeros((4, 4))
    expect[0, 0], expect[0, 3], expect[3, 0], expect[3, 3] = 0.1, 0.2, 0.3, 0.4
    expect[1, 1], expect[2, 2] = 0.5, 0.6
    np.testing.assert_array_equal(x1, expect)
    assert np.abs(x2).max() <= 0.005 and np.abs(x2).max() > 0
    with pytest.raises(ValueError):
        initial_conditions(np.zeros(5), rng)


def test_bad_shapes_are_rejected():
    with pytest.raises(ValueError):
        settle(np.zeros((3, 4)), np.zeros((3, 4)))
    with pytest.raises(ValueError):
        settle(np.zeros((4, 4)), np.zeros((2, 4, 4)))
    with pytest.raises(ValueError):
        settle(np.full((4, 4), np.nan), np.zeros((4, 4)))


def test_basins_41_count_in_paper_range():
    bmap = basins_map(41, np.random.default_rng(0))
    n = len(bmap.patterns())
    assert 35 <= n <= 45
    assert bmap.settled.all()
    assert sum(c for _, c in bmap.patterns()) == 41 * 41


def test_etd_matrices_from_the_disk_cache_are_scipys(tmp_path, monkeypatch):
    """The exponentials kept on disk are those scipy computes, bit for bit; a damaged file is
    computed again and replaced; an unwritable directory only costs the computation."""
    from cnnav.model import rdcnn

    monkeypatch.setattr(rdcnn, "_etd_cache_dir", lambda: tmp_path / "cache")
    params = RDCNNConfig(dt=0.17)
    first = rdcnn.etd_matrices(params)  # computed, written
    (file,) = (tmp_path / "cache").glob("etd-*.npy")
    blocks = np.zeros((4, 4, 6, 6))
    blocks[..., 0:2, 0:2] = 0.17 * rdcnn.modal_operators(params)
    blocks[..., 0:2, 2:4] = blocks[..., 2:4, 4:6] = np.eye(2)
    assert np.load(file).tobytes() == rdcnn._expm_blocks(blocks).tobytes()
    calls = []
    monkeypatch.setattr(rdcnn, "_expm_blocks", lambda b: calls.append(1) or np.zeros_like(b))
    assert rdcnn.etd_matrices(params).tobytes() == first.tobytes() and not calls  # read back
    file.write_bytes(b"not an array")
    rdcnn.etd_matrices(params)
    assert calls == [1] and np.load(file).shape == (4, 4, 6, 6)  # computed again, rewritten
    monkeypatch.setattr(rdcnn, "_etd_cache_dir", lambda: tmp_path / "file" / "sub")
    (tmp_path / "file").write_text("")
    rdcnn.etd_matrices(params)
    assert calls == [1, 1] and not list(tmp_path.glob("file*/*"))
