import pytest

from cnnav.evaluation import PAPER_TABLE2, PAPER_TABLE3, improvement, stat


@pytest.mark.parametrize(
    "table, seq, expect",
    [
        (PAPER_TABLE2, "P0", {"random": 0.0, "fixed": 56.4, "learned": 75.1}),
        (PAPER_TABLE2, "P1", {"random": 0.0, "fixed": 33.4, "learned": 34.3}),
        (PAPER_TABLE2, "P2", {"random": 0.0, "fixed": 3.3, "learned": 22.2}),
        (PAPER_TABLE2, "P3", {"random": 0.0, "fixed": 8.7, "learned": 27.2}),
        (PAPER_TABLE3, "P0", {"random": 0.0, "fixed": 36.4, "learned": 63.6}),
        (PAPER_TABLE3, "P2", {"random": 4.3, "fixed": 0.0, "learned": 43.5}),
        (PAPER_TABLE3, "P3", {"random": 25.8, "fixed": 0.0, "learned": 51.7}),
    ],
)
def test_improvement_reproduces_the_papers_tables(table, seq, expect):
    # the paper prints one decimal, rounded except Table 2 P2 fixed: 100 * 10 / 297 = 3.37 is
    # printed 3.3 (truncated); 0.08 covers both
    got = improvement(table[seq])
    for k, v in expect.items():
        assert got[k] == pytest.approx(v, abs=0.08)


def test_paper_p1_collisions_as_printed():
    # the paper prints 30.1 for fixed P1 (65 vs 93): (93 - 65) / 93 = 30.1 %
    assert improvement(PAPER_TABLE3["P1"])["fixed"] == pytest.approx(30.1, abs=0.06)
    assert improvement(PAPER_TABLE3["P1"])["learned"] == pytest.approx(65.6, abs=0.06)


def test_stat_confidence_interval():
    s = stat([1.0, 2.0, 3.0, 4.0, 5.0])
    assert s.mean == 3.0 and s.n == 5
    assert s.std == pytest.approx(1.5811388)
    # t(0.975, 4) = 2.776445
    assert s.ci95 == pytest.approx(2.776445 * 1.5811388 / 5**0.5, rel=1e-5)
    assert stat([7.0]).ci95 is None and stat([7.0]).std is None and stat([7.0]).text() == "7.0"
    assert stat([7.0]).as_dict() == {"mean": 7.0, "std": None, "ci95": None, "n": 1}
    assert stat([]).as_dict() == {"mean": None, "std": None, "ci95": None, "n": 0}


def test_t_quantiles_are_scipys():
    from scipy.stats import t

    from cnnav.evaluation import _T975, t_quantile_975

    assert [t_quantile_975(d) for d in range(1, len(_T975) + 3)] == [
        float(t.ppf(0.975, d)) for d in range(1, len(_T975) + 3)]  # the table, then scipy


def test_gain_share_is_the_learned_share_of_the_bounds_gain_over_fixed():
    from cnnav.evaluation import gain_share

    g = gain_share([10, 12, 14], [6, 7, 8], [2, 2, 2])  # means 12, 7, 2
    assert g.value == pytest.approx(0.5) and g.n == 3
    assert g.lo <= g.value <= g.hi
    assert gain_share([10, 12, 14], [6, 7, 8], [2, 2, 2]) == g  # the same resamples
    assert gain_share([10, 10], [10, 10], [5, 5]).value == 0.0  # as fixed
    assert gain_share([10, 10], [12, 12], [5, 5]).value == pytest.approx(-0.4)  # worse
    assert gain_share([10, 10], [5, 5], [5, 5]).value == pytest.approx(1.0)
    none = gain_share([10, 10], [5, 5], [11, 12])  # the bound is no better than fixed
    assert none.value is None and "not better" in none.text()
    one = gain_share([10], [6], [2])
    assert one.value == pytest.approx(0.5) and one.lo is None and one.text() == "0.50"
    with pytest.raises(ValueError):
        gain_share([1, 2], [1], [1, 2])
