import json

import numpy as np
import pytest

from cnnav.jobs.learn import LearnSummary
from cnnav.modelfile import ModelFile, PatternEntry, SensingState
from cnnav.recording.curves import Curves
from cnnav.recording.diagnostics import (
    Block,
    LearningDiagnostics,
    blocks,
    distribution,
    learning_diagnostics,
)


def hand_curves() -> Curves:
    """Seven actions: blocks of 3 are actions 0-2, 3-5 and 6."""
    n = 7
    return Curves(
        step=np.arange(10, 10 + n),
        code=np.array([1, 1, 2, 1, 3, 3, 1]),
        new_pattern=np.array([1, 0, 1, 0, 1, 0, 0], dtype=bool),
        k=np.zeros((n, 3)),
        rf=np.zeros(n),
        collided=np.array([1, 0, 1, 0, 0, 0, 1], dtype=bool),
        new_contact=np.array([1, 0, 1, 0, 0, 0, 0], dtype=bool),
        found=np.array([0, 1, 0, 2, 0, 1, 0]),
        sigma=np.array([1.0, 0.5, 0.3, 0.2, 0.4, 0.6, 0.1]),
    )


def hand_model() -> ModelFile:
    """Three patterns: k sums 0.6 (used 5 times), 1.5 (used 1 time), 2.4 (used 30 times)."""
    def p(code, k, count):
        return PatternEntry(code=code, k=k, sigma=0.5, count=count)

    return ModelFile(sensing=SensingState(theta=((0.0,) * 10,) * 6),
                     patterns=(p(1, (0.1, 0.2, 0.3), 5), p(2, (0.5, 0.5, 0.5), 1),
                               p(3, (0.8, 0.8, 0.8), 30)))


def test_blocks_by_hand():
    b = blocks(hand_curves(), 3)
    assert b == (
        Block(start=10, actions=3, targets=1, in_contact_actions=2, in_contact_rate=2 / 3,
              mean_sigma=pytest.approx(0.6), contact_events=2),
        Block(start=13, actions=3, targets=3, in_contact_actions=0, in_contact_rate=0.0,
              mean_sigma=pytest.approx(0.4), contact_events=0),
        Block(start=16, actions=1, targets=0, in_contact_actions=1, in_contact_rate=1.0,
              mean_sigma=pytest.approx(0.1), contact_events=0),
    )
    assert blocks(hand_curves(), 1000)[0].actions == 7
    with pytest.raises(ValueError):
        blocks(hand_curves(), 0)


def test_k_sums_are_weighted_by_use_and_use_counts_counted_by_pattern():
    d = learning_diagnostics(hand_curves(), hand_model(), block=3, rare=20)
    # 36 uses: 5 x 0.6, 1 x 1.5, 30 x 2.4; the median use is at 2.4
    assert d.k_sum.n == 36
    assert d.k_sum.mean == pytest.approx((5 * 0.6 + 1.5 + 30 * 2.4) / 36)
    assert d.k_sum.median == pytest.approx(2.4)
    assert d.k_sum.min == pytest.approx(0.6) and d.k_sum.max == pytest.approx(2.4)
    # histogram bins of 0.1: 0.6 in [0.6, 0.7), 1.5 in [1.5, 1.6), 2.4 in [2.4, 2.5)
    counts = dict(zip(d.k_sum.edges, d.k_sum.counts, strict=False))
    assert sum(d.k_sum.counts) == 36
    assert counts[0.6] == 5 and counts[1.5] == 1 and counts[2.4] == 30
    # use counts 5, 1, 30: two under 20; median 5
    assert (d.patterns, d.patterns_rare) == (3, 2)
    assert d.use_counts.n == 3 and d.use_counts.median == 5
    uc = dict(zip(d.use_counts.edges, d.use_counts.counts, strict=False))
    assert uc[1] == 1 and uc[5] == 1 and uc[20] == 1  # [1,2), [5,10), [20,50)
    assert (d.actions, d.targets) == (7, 4)
    assert d.last_in_contact_rate == 1.0 and d.final_mean_sigma == pytest.approx(0.1)
    line = d.digest()
    assert "4 targets" in line and "100.0 %" in line and "3 patterns (2 used < 20 times)" in line
    assert "median k sum 2.4" in line


def test_open_last_bin_and_empty_distribution():
    d = distribution([1, 3, 50_000], (1, 2, 10))
    assert d.counts == (1, 2)  # 3 and 50,000 both in the last (open) bin
    e = distribution([], (0, 1))
    assert e.n == 0 and e.median is None and e.counts == (0,)


def test_diagnostics_and_summary_round_trip_through_json():
    d = learning_diagnostics(hand_curves(), hand_model(), block=3)
    assert LearningDiagnostics.from_json(json.loads(json.dumps(d.to_json()))) == d
    s = LearnSummary(seed=0, actions=7, total_actions=7, targets_found=4,
                     total_targets_found=4, collisions=3, patterns=3, stop_reason="max_actions",
                     mean_sigma_last_window=0.3, per_1000_actions=(), wall_s=1.0,
                     actions_per_s=7.0, diagnostics=d)
    on_disk = json.loads(json.dumps(s.to_json()))
    assert on_disk == s.to_json()
    assert LearnSummary.from_json(on_disk) == s
    # a summary written before the diagnostics existed still reads
    del on_disk["diagnostics"]
    assert LearnSummary.from_json(on_disk).diagnostics is None
